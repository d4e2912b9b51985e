"""A small glTF 2.0 / GLB reader: triangle primitives, UVs, normals, base-colour texture.

Why our own: pymeshlab reads the geometry but not the skin, and keeps the embedded texture only
as an in-memory image; we need the texture bytes, the node transforms and (for animation) the
skin. The format is JSON plus typed buffers, so numpy reads it directly.
"""
from __future__ import annotations

from dataclasses import dataclass

import base64
import json
import struct
from pathlib import Path

import numpy as np

from ..errors import InputError

_COMP = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def _load(path: Path) -> tuple[dict, list[bytes]]:
    raw = path.read_bytes()
    if not raw:
        raise InputError(path, "file is empty")
    bin_chunk = None
    if raw[:4] == b"glTF":
        if len(raw) < 20:
            raise InputError(path, "truncated GLB header")
        _, _, total = struct.unpack_from("<III", raw, 0)
        if total > len(raw):
            raise InputError(path, f"truncated GLB: header says {total} bytes, file has {len(raw)}")
        off, doc = 12, None
        while off + 8 <= total:
            clen, ctype = struct.unpack_from("<II", raw, off)
            chunk = raw[off + 8: off + 8 + clen]
            if len(chunk) != clen:
                raise InputError(path, "truncated GLB chunk")
            if ctype == 0x4E4F534A:
                doc = chunk
            elif ctype == 0x004E4942:
                bin_chunk = chunk
            off += 8 + clen
        if doc is None:
            raise InputError(path, "GLB has no JSON chunk")
    else:
        doc = raw
    try:
        gltf = json.loads(doc.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(path, f"not valid glTF JSON ({e})") from None
    if not isinstance(gltf, dict) or "asset" not in gltf:
        raise InputError(path, "not a glTF file (no 'asset')")
    buffers = []
    for i, b in enumerate(gltf.get("buffers", [])):
        uri = b.get("uri")
        if uri is None:
            if bin_chunk is None:
                raise InputError(path, f"buffer {i} has no uri and there is no GLB binary chunk")
            buffers.append(bin_chunk)
        elif uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            f = (path.parent / uri)
            if not f.is_file():
                raise InputError(path, f"buffer file not found: {uri}")
            buffers.append(f.read_bytes())
    return gltf, buffers


def _accessor(gltf, buffers, idx, path) -> np.ndarray:
    try:
        acc = gltf["accessors"][idx]
        dtype = _COMP[acc["componentType"]]
        ncomp = _NCOMP[acc["type"]]
        count = int(acc["count"])
        if "bufferView" not in acc:
            return np.zeros((count, ncomp), dtype)
        view = gltf["bufferViews"][acc["bufferView"]]
        buf = buffers[view["buffer"]]
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        itemsize = np.dtype(dtype).itemsize * ncomp
        stride = view.get("byteStride", itemsize)
        need = start + stride * (count - 1) + itemsize if count else start
        if need > len(buf) or need > view.get("byteOffset", 0) + view["byteLength"]:
            raise InputError(path, f"accessor {idx} reads past the end of its buffer")
        arr = np.ndarray((count, ncomp), dtype=dtype, buffer=buf, offset=start,
                         strides=(stride, np.dtype(dtype).itemsize)).copy()
    except (KeyError, IndexError, TypeError) as e:
        raise InputError(path, f"accessor {idx} is malformed ({e})") from None
    if acc.get("normalized") and dtype != np.float32:
        arr = arr.astype(np.float64) / np.iinfo(dtype).max
    return arr


def _node_matrix(node) -> np.ndarray:
    if "matrix" in node:
        return np.array(node["matrix"], np.float64).reshape(4, 4).T  # column-major
    t = np.array(node.get("translation", [0, 0, 0]), np.float64)
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    s = np.array(node.get("scale", [1, 1, 1]), np.float64)
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = r * s[None, :]
    m[:3, 3] = t
    return m


def _quat_slerp(q0, q1, t):
    """Spherical interpolation of unit quaternions (x, y, z, w), shortest way."""
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + t * (q1 - q0)
    else:
        th = np.arccos(np.clip(d, -1.0, 1.0))
        q = (np.sin((1 - t) * th) * q0 + np.sin(t * th) * q1) / np.sin(th)
    n = np.linalg.norm(q)
    return q / n if n > 0 else np.array([0, 0, 0, 1.0])


def _sample(times, values, t, path, interp):
    """Value of one animation channel at time t (LINEAR/STEP; CUBICSPLINE uses its value points)."""
    if interp == "CUBICSPLINE":
        values = values.reshape(len(times), 3, -1)[:, 1]
    if t <= times[0]:
        return values[0]
    if t >= times[-1]:
        return values[-1]
    i = int(np.searchsorted(times, t, side="right") - 1)
    if interp == "STEP":
        return values[i]
    u = (t - times[i]) / max(times[i + 1] - times[i], 1e-12)
    if path == "rotation":
        return _quat_slerp(values[i], values[i + 1], u)
    return values[i] * (1 - u) + values[i + 1] * u


def _bake_skin(gltf, buffers, path, node_index, prim, pts_bind, fps: float, animation: int):
    """Skinned positions over one animation: (times (T,) seconds, points (T, n, 3) world)."""
    nodes = gltf["nodes"]
    skin = gltf["skins"][nodes[node_index]["skin"]]
    anims = gltf.get("animations", [])
    if not anims or "JOINTS_0" not in prim["attributes"] or "WEIGHTS_0" not in prim["attributes"]:
        return None
    anim = anims[min(animation, len(anims) - 1)]
    joints = skin["joints"]
    ibm = (_accessor(gltf, buffers, skin["inverseBindMatrices"], path).reshape(-1, 4, 4).transpose(0, 2, 1)
           if "inverseBindMatrices" in skin else np.repeat(np.eye(4)[None], len(joints), 0))
    jidx = _accessor(gltf, buffers, prim["attributes"]["JOINTS_0"], path).astype(np.int64)
    w = _accessor(gltf, buffers, prim["attributes"]["WEIGHTS_0"], path).astype(np.float64)
    w = w / np.maximum(w.sum(axis=1, keepdims=True), 1e-12)
    if jidx.max() >= len(joints):
        raise InputError(path, "skin joint index out of range")
    parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}
    chans = []
    for ch in anim["channels"]:
        smp = anim["samplers"][ch["sampler"]]
        tgt = ch["target"]
        if "node" not in tgt or tgt["path"] not in ("translation", "rotation", "scale"):
            continue
        tin = _accessor(gltf, buffers, smp["input"], path).reshape(-1).astype(np.float64)
        vout = _accessor(gltf, buffers, smp["output"], path).astype(np.float64)
        chans.append((tgt["node"], tgt["path"], tin, vout.reshape(len(tin) * (3 if smp.get("interpolation") == "CUBICSPLINE" else 1), -1),
                      smp.get("interpolation", "LINEAR")))
    if not chans:
        return None
    t0 = min(c[2][0] for c in chans)
    t1 = max(c[2][-1] for c in chans)
    times = np.arange(t0, t1 + 0.5 / fps, 1.0 / fps)
    out = np.empty((len(times), len(pts_bind), 3))
    ph = np.concatenate([pts_bind, np.ones((len(pts_bind), 1))], 1)
    for ti, t in enumerate(times):   # per frame (tens), each vectorized over joints and vertices
        trs = {}
        for node, pth, tin, vout, interp in chans:
            trs.setdefault(node, {})[pth] = _sample(tin, vout, t, pth, interp)
        cache = {}

        def world(i):
            if i in cache:
                return cache[i]
            nd = dict(nodes[i])
            for k, v in trs.get(i, {}).items():
                nd[k] = list(v)
                nd.pop("matrix", None)
            m = _node_matrix(nd)
            if i in parent:
                m = world(parent[i]) @ m
            cache[i] = m
            return m
        J = np.stack([world(j) for j in joints]) @ ibm                  # (nj, 4, 4)
        M = np.einsum("vk,vkij->vij", w, J[jidx])                       # (n, 4, 4)
        out[ti] = np.einsum("vij,vj->vi", M, ph)[:, :3]
    return times - times[0], out


@dataclass(frozen=True)
class GltfTexture:
    """A base-colour image: a file (uri, resolved) or embedded bytes with their MIME type."""

    uri: str | None = None
    data: bytes | None = None
    mime: str | None = None


@dataclass(frozen=True)
class GltfMesh:
    """One triangle primitive in world space: points (n, 3) float64, faces (m, 3) int64, st
    (n, 2) float64 or None (flipped to USD's t-up convention), normals (n, 3) float64 or None,
    samples (times (t,), points (t, n, 3)) of a skin's animation or None, its texture or None."""

    name: str
    points: np.ndarray
    faces: np.ndarray
    st: np.ndarray | None
    normals: np.ndarray | None
    samples: tuple | None
    texture: GltfTexture | None


def read_gltf(path: Path, fps: float = 24.0, animation: int = 0) -> list[GltfMesh]:
    """See _read_gltf; a file whose structure breaks the format's rules is bad input."""
    try:
        return _read_gltf(path, fps, animation)
    except InputError:
        raise
    except (KeyError, IndexError, TypeError, ValueError, AttributeError, OverflowError, struct.error) as e:
        raise InputError(path, f"malformed glTF ({type(e).__name__}: {str(e)[:120]})") from None


def _read_gltf(path: Path, fps: float = 24.0, animation: int = 0) -> list[GltfMesh]:
    """Each triangle primitive of each mesh node, in world space.

    Returns a GltfMesh per primitive.
    """
    gltf, buffers = _load(path)
    nodes = gltf.get("nodes", [])
    if not isinstance(nodes, list):
        raise InputError(path, "'nodes' must be a list")
    scene = gltf.get("scenes", [{}])[gltf.get("scene", 0)] if gltf.get("scenes") else {"nodes": list(range(len(nodes)))}
    out: list[GltfMesh] = []
    stack = [(i, np.eye(4)) for i in scene.get("nodes", [])]
    seen = set()
    while stack:  # walks the node tree (a handful of nodes), not geometry
        ni, parent = stack.pop()
        if ni in seen or ni >= len(nodes):
            continue
        seen.add(ni)
        node = nodes[ni]
        world = parent @ _node_matrix(node)
        stack.extend((c, world) for c in node.get("children", []))
        if "mesh" not in node:
            continue
        mesh = gltf["meshes"][node["mesh"]]
        for pi, prim in enumerate(mesh.get("primitives", [])):
            if prim.get("mode", 4) != 4:
                continue
            attrs = prim.get("attributes", {})
            if "POSITION" not in attrs:
                continue
            pts = _accessor(gltf, buffers, attrs["POSITION"], path).astype(np.float64)
            if "indices" in prim:
                idx = _accessor(gltf, buffers, prim["indices"], path).astype(np.int64).reshape(-1)
            else:
                idx = np.arange(len(pts), dtype=np.int64)
            if idx.size % 3:
                raise InputError(path, f"mesh {node['mesh']} primitive {pi}: index count {idx.size} is not a multiple of 3")
            faces = idx.reshape(-1, 3)
            samples = None
            if "skin" in node:
                # skinned: glTF ignores the mesh node's transform; the skin places the vertices
                samples = _bake_skin(gltf, buffers, path, ni, prim, pts, fps, animation)
                if samples is not None:
                    pts = samples[1][0].copy()       # the first frame is the rest pose
            else:
                pts = pts @ world[:3, :3].T + world[:3, 3]
                if np.linalg.det(world[:3, :3]) < 0:
                    faces = faces[:, ::-1].copy()
            st = None
            if "TEXCOORD_0" in attrs:
                uv = _accessor(gltf, buffers, attrs["TEXCOORD_0"], path).astype(np.float64)
                st = np.stack([uv[:, 0], 1.0 - uv[:, 1]], axis=1)  # glTF v=0 is the top
            normals = None
            if "NORMAL" in attrs:
                normals = _accessor(gltf, buffers, attrs["NORMAL"], path).astype(np.float64)
            out.append(GltfMesh(mesh.get("name") or node.get("name") or f"mesh{node['mesh']}", pts, faces, st,
                                normals, samples, _base_colour(gltf, buffers, prim, path)))
    return out


def _base_colour(gltf, buffers, prim, path):
    try:
        mat = gltf["materials"][prim["material"]]
        tex = gltf["textures"][mat["pbrMetallicRoughness"]["baseColorTexture"]["index"]]
        img = gltf["images"][tex["source"]]
    except (KeyError, IndexError, TypeError):
        return None
    if "uri" in img:
        uri = img["uri"]
        if uri.startswith("data:"):
            head, payload = uri.split(",", 1)
            return GltfTexture(data=base64.b64decode(payload), mime=head[5:].split(";")[0])
        return GltfTexture(uri=str((path.parent / uri).resolve()))
    view = gltf["bufferViews"][img["bufferView"]]
    b = buffers[view["buffer"]]
    o = view.get("byteOffset", 0)
    return GltfTexture(data=bytes(b[o:o + view["byteLength"]]), mime=img.get("mimeType", "image/png"))
