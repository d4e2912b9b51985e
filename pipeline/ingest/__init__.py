"""Ingest: mesh files and USD stages into `MeshData`.

OBJ has our strict reader (objreader.py), glTF/GLB our small reader (gltf.py), PLY/STL/OFF go
through pymeshlab, USD through pxr. Every path out of here is either a list of valid
`MeshData` or an `InputError` naming the file and the cause.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fsutil import require_nameable
from ..mesh.data import MeshData

MESH_EXTS = {".obj", ".ply", ".stl", ".off", ".gltf", ".glb"}
USD_EXTS = {".usd", ".usda", ".usdc", ".usdz"}
_TEX_HINTS = ("albedo", "diffuse", "basecolor", "base_color", "texture", "color", "col")
# the image files a mesh may name or sit beside as its albedo (what OIIO reads here)
TEXTURE_EXTS = (".png", ".jpg", ".jpeg", ".exr", ".tif", ".tiff", ".tga")


def safe_name(name: str) -> str:
    """A valid USD prim name made from any string."""
    n = re.sub(r"[^A-Za-z0-9_]", "_", name) or "mesh"
    return "_" + n if n[0].isdigit() else n


def load(path: str | Path, prims: str | None = None) -> list[MeshData]:
    """Read every mesh in a file.

    Parameters
    ----------
    path : mesh file (OBJ, PLY, STL, OFF, glTF, GLB) or USD layer.
    prims : for USD, a regular expression on prim paths selecting meshes; None selects all.
    """
    p = Path(path)
    if not p.exists():
        raise InputError(p, "no such file")
    require_nameable(p)           # its textures and companions open through OpenImageIO and USD
    if not p.is_file():
        raise InputError(p, "not a file")
    if p.is_symlink() and not p.resolve().is_file():
        raise InputError(p, "is a link to something that is not a file")
    ext = p.suffix.lower()
    from ..limits import check_mesh_file, check_usdz
    if ext in MESH_EXTS:
        check_mesh_file(p)
    if ext == ".usdz":
        check_usdz(p)
    if ext == ".obj":
        meshes = [_from_obj(p)]
    elif ext in (".gltf", ".glb"):
        meshes = _from_gltf(p)
    elif ext in (".ply", ".stl", ".off"):
        meshes = [_from_meshlab(p)]
    elif ext in USD_EXTS:
        from .usd import read_usd_meshes
        meshes = read_usd_meshes(p, prims)
    else:
        raise InputError(p, f"unknown file type '{ext or p.name}' (expected one of "
                            f"{', '.join(sorted(MESH_EXTS | USD_EXTS))})")
    if not meshes:
        raise InputError(p, "contains no triangle mesh")
    from ..limits import Limits
    lim = Limits.from_env()
    for m in meshes:   # USD and formats without a header count are checked here, once read
        if m.n_faces > lim.max_faces or m.n_points > lim.max_points:
            raise InputError(p, f"{m.n_faces:,} faces / {m.n_points:,} points is over the limits of "
                                f"{lim.max_faces:,} / {lim.max_points:,} (raise them with FURPIPE_MAX_FACES, "
                                "FURPIPE_MAX_POINTS)")
    return meshes


def corners_to_indexed(wedge: np.ndarray, n_faces: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-corner values (3m, 2) to unique values (k, 2) and per-corner indices (m, 3)."""
    w = np.ascontiguousarray(wedge, dtype=np.float64)
    keys = w.view(np.complex128).reshape(-1)
    uniq, inv = np.unique(keys, return_inverse=True)
    st = np.stack([uniq.real, uniq.imag], axis=1)
    return st, inv.reshape(n_faces, 3).astype(np.int64)


def _pair_texture(p: Path) -> str | None:
    """An albedo next to a mesh that names none: same stem, or stem's first word + a hint."""
    stem = p.stem.lower()
    first = re.split(r"[_\-. ]", stem)[0]
    cands = sorted(x for x in p.parent.iterdir() if x.suffix.lower() in TEXTURE_EXTS)
    for x in cands:
        if x.stem.lower() == stem:
            return str(x.resolve())
    for x in cands:
        s = x.stem.lower()
        if s.startswith(first) and any(h in s for h in _TEX_HINTS):
            return str(x.resolve())
    return None


def _from_obj(p: Path) -> MeshData:
    from .obj import read_mtl_albedo, read_obj
    d = read_obj(p)
    albedo = None
    for lib in d.mtllib:
        albedo = read_mtl_albedo(p.parent / lib)
        if albedo:
            break
    if albedo is None and d.st is not None:
        albedo = _pair_texture(p)
    if albedo is not None and not Path(albedo).is_file():
        d.notes.append(f"albedo texture {albedo} not found: ignored")
        albedo = None
    return MeshData(points=d.points, faces=d.faces, st=d.st, st_indices=d.st_indices,
                    albedo=albedo, name=safe_name(p.stem), source=str(p), up_axis="Y",
                    meters_per_unit=0.01, notes=tuple(d.notes))


def _from_gltf(p: Path) -> list[MeshData]:
    from .gltf import read_gltf
    out = []
    for d in read_gltf(p):
        st = d.st
        albedo = data = None
        tex = d.texture
        if tex and tex.uri is not None:
            albedo = tex.uri if Path(tex.uri).is_file() else None
        elif tex:
            data = tex.data
        out.append(MeshData(points=d.points, faces=d.faces.astype(np.int64),
                            st=st, st_indices=None if st is None else d.faces.astype(np.int64),
                            normals=d.normals, albedo=albedo, name=safe_name(d.name),
                            source=f"{p}:{d.name}", up_axis="Y", meters_per_unit=1.0, albedo_data=data,
                            points_samples=d.samples))
    return out


def _header_counts(p: Path) -> tuple[int | None, int | None]:
    """Vertex and face counts a PLY/OFF/STL header declares (None where it declares none)."""
    ext = p.suffix.lower()
    head = p.open("rb").read(1 << 16)
    if ext == ".ply":
        v = re.search(rb"element\s+vertex\s+(\d+)", head)
        f = re.search(rb"element\s+face\s+(\d+)", head)
        return (int(v.group(1)) if v else None, int(f.group(1)) if f else None)
    if ext == ".off":
        toks = re.sub(rb"#[^\n]*", b"", head).split()
        if toks and toks[0].endswith(b"OFF"):
            toks = toks[1:]
        try:
            return int(toks[0]), int(toks[1])
        except (IndexError, ValueError):
            raise InputError(p, "OFF header has no vertex and face counts") from None
    if ext == ".stl" and not head.lstrip().startswith(b"solid") and len(head) >= 84:
        return None, int(np.frombuffer(head[80:84], "<u4")[0])
    return None, None


_MESHLAB_CHILD = """
import sys, numpy as np, pymeshlab
ms = pymeshlab.MeshSet()
try:
    ms.load_new_mesh(sys.argv[1])
except pymeshlab.PyMeshLabException as e:
    sys.stderr.write("PYMESHLAB: " + " ".join(str(e).split()))
    sys.exit(3)
m = ms.current_mesh()
d = dict(v=m.vertex_matrix(), f=m.face_matrix())
if m.has_wedge_tex_coord():
    d["w"] = m.wedge_tex_coord_matrix()
elif m.has_vertex_tex_coord():
    d["t"] = m.vertex_tex_coord_matrix()
np.savez(sys.argv[2], **d)
"""
MESHLAB_TIMEOUT = 300      # seconds one PLY/STL/OFF read may take before it counts as a hang


def _meshlab_arrays(p: Path) -> dict:
    """pymeshlab's reader, in a child process: a malformed file can crash or hang pymeshlab
    (found by fuzzing), and that must become a clear error here, not a dead furpipe."""
    import subprocess
    import sys
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "mesh.npz"
        try:
            r = subprocess.run([sys.executable, "-c", _MESHLAB_CHILD, str(p), str(out)], capture_output=True,
                               text=True, errors="replace", timeout=MESHLAB_TIMEOUT)
        except subprocess.TimeoutExpired:
            raise InputError(p, f"could not be read: the reader ran over {MESHLAB_TIMEOUT} s") from None
        if r.returncode == 3 and "PYMESHLAB:" in r.stderr:
            raise InputError(p, "could not be read: " + r.stderr.split("PYMESHLAB:", 1)[1].strip()[:300])
        if r.returncode != 0 or not out.is_file():
            raise InputError(p, f"could not be read: the mesh reader crashed on it (exit {r.returncode}); "
                                "the file is malformed")
        with np.load(out) as z:
            return {k: z[k] for k in z.files}


def _check_stl(p: Path) -> None:
    """A binary STL's size is fixed by its triangle count; refuse one that disagrees."""
    size = p.stat().st_size
    with p.open("rb") as f:
        head = f.read(84)
    if head[:5].lower() == b"solid" and b"facet" in p.open("rb").read(4096):
        return                                    # ASCII
    if len(head) < 84:
        raise InputError(p, "truncated STL (shorter than its 84-byte header)")
    n = int(np.frombuffer(head[80:84], "<u4")[0])
    if size != 84 + 50 * n:
        raise InputError(p, f"not a valid binary STL: header says {n} triangles ({84 + 50 * n} bytes), "
                            f"file has {size} bytes")


def _from_meshlab(p: Path) -> MeshData:
    if p.stat().st_size == 0:
        raise InputError(p, "file is empty")
    if p.suffix.lower() == ".stl":
        _check_stl(p)
    nv_decl, nf_decl = _header_counts(p)
    d = _meshlab_arrays(p)
    pts = np.ascontiguousarray(d["v"], dtype=np.float64).reshape(-1, 3)
    faces = np.ascontiguousarray(d["f"], dtype=np.int64).reshape(-1, 3)
    # pymeshlab drops bad records without a word: compare with what the header promised.
    if nv_decl is not None and p.suffix.lower() != ".stl" and len(pts) < nv_decl:
        raise InputError(p, f"{nv_decl - len(pts)} of {nv_decl} vertices could not be read "
                            "(NaN/Inf or malformed records)")
    if nf_decl is not None and faces.shape[0] < nf_decl:
        raise InputError(p, f"{nf_decl - faces.shape[0]} of {nf_decl} faces could not be read "
                            "(index out of range or malformed records)")
    st = st_idx = None
    if "w" in d:
        st, st_idx = corners_to_indexed(d["w"], faces.shape[0])
    elif "t" in d:
        st, st_idx = np.asarray(d["t"], np.float64), faces.copy()
    albedo = _pair_texture(p) if st is not None else None
    return MeshData(points=pts, faces=faces, st=st, st_indices=st_idx, albedo=albedo,
                    name=safe_name(p.stem), source=str(p), up_axis="Y", meters_per_unit=0.01)
