"""The browser viewer: an asset packed for WebGL2 (`furpipe view ASSET --web DIR`).

DIR gets `index.html` (the page), `viewer.js` (the renderer, shipped as it is) and `asset.js`
(this asset: the same vertex arrays the moderngl delegate uploads, recorded by a render
delegate of the same render index, the programs compiled from the same shader bodies for the
es300 target, 8-bit textures, the display view baked into a 3D LUT). It opens from file:// with
no network request: data loaded as a <script>, inflated in the page (DecompressionStream).
"""
from __future__ import annotations

import base64
import gzip
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .. import encode
from ..errors import InputError
from ..fsutil import check_output_dir, staged_dir
from .controls import CONTROLS
from .gl import ATTRIBUTES, INDEX_BUFFER, LIGHTING, PER_POINT, SAMPLERS, ModernGLRenderDelegate, RenderOptions
from .index import FurMeshPrim
from .programs import ALL, program_key, program_sources
from .render import BACKGROUND, display_processor
from .sceneview import SceneView

PROGRAMS = ("skin", "shell", "fin", "display")
FUR_PROGRAMS = ("skin", "shell", "fin")          # compiled per feature set
FILES = ("index.html", "viewer.js", "asset.js")


@dataclass(frozen=True)
class WebParams:
    lut_size: int = 33                 # display LUT edge: mean 0.26/255, max 1.3/255 from OCIO on spot's preview
    lut_log2: tuple = (-10.0, 6.0)     # its shaper: scene-linear 2^-10 .. 64 on a log2 axis
    max_bytes: int = 192 << 20         # arrays and textures one page carries, raw (a browser holds it twice
    #                                    while inflating; spot: 13 MB, a 100k-face mesh about 80 MB)
    animation_bytes: int = 48 << 20    # time samples carried, at most (raw; frames evenly thinned to fit)
    max_frames: int = 240


class WebPrim(FurMeshPrim):
    """Records what the render index hands a render delegate, as arrays."""

    def __init__(self, path):
        super().__init__(path)
        self.arrays: dict[str, np.ndarray] = {}
        self.textures = None

    def _keep(self, **arrays):
        # the GPU's types: float32 attributes (the moderngl delegate's "3f" formats), uint32 indices
        self.arrays.update({k: np.ascontiguousarray(v, np.uint32 if k.endswith("index") else np.float32)
                            for k, v in arrays.items()})

    def upload_topology(self, st, fur_st, jacobian, tris):
        self._keep(st=st, fur_st=fur_st, jacobian=jacobian, index=tris)

    def upload_points(self, positions, normals, tangents, per_point):
        self._keep(position=positions, normal=normals, tangent=tangents, **{k: per_point[k] for k in PER_POINT})

    def upload_fins(self, static):
        self._keep(fin_fin_uv=static["fin_uv"], fin_albedo_st=static["albedo_st"], fin_dudv=static["dudv"],
                   fin_index=static["index"])

    def upload_fin_points(self, arrays):
        self._keep(**{"fin_" + k: arrays[k] for k in ("position", "normal", "edge_normal", "edge_dir", *PER_POINT)})

    def upload_textures(self, textures):
        self.textures = textures

    def upload_levels(self, levels):
        pass                          # read from self.levels when packing

    def set_params(self, params):
        pass                          # read from self.params when packing

    def set_transform(self, m):
        pass                          # read from self.transform when packing


class WebDelegate:
    def __init__(self):
        self.prims: list[WebPrim] = []

    def create_rprim(self, path):
        p = WebPrim(path)
        self.prims.append(p)
        return p

    def commit_resources(self):
        pass


# -- packing -------------------------------------------------------------------------------
def unorm8(x: np.ndarray) -> np.ndarray:
    return np.clip(np.round(np.nan_to_num(x) * 255.0), 0, 255).astype(np.uint8)


def srgb_encode(x: np.ndarray) -> np.ndarray:
    """The sRGB transfer curve: texture storage only (the GPU decodes SRGB8_ALPHA8 on sampling)."""
    x = np.clip(np.nan_to_num(x), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def srgb_decode(u8: np.ndarray) -> np.ndarray:
    """What sampling an SRGB8_ALPHA8 texel gives: the sRGB curve's inverse of value / 255."""
    x = np.asarray(u8, np.float64) / 255.0
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def albedo_value(p, packed_albedo: np.ndarray) -> list:
    """u_albedo_value for the page: the constant albedo as its 8-bit texture holds it (zeros where
    the albedo varies: the programs then fetch it), as gl.py's albedo_uniform does for half floats."""
    if p.albedo_value is None:
        return [0.0, 0.0, 0.0, 0.0]
    t = packed_albedo.reshape(-1, 4)[0]
    return [*map(float, srgb_decode(t[:3])), float(t[3]) / 255.0]


def pack_textures(t: dict) -> tuple[dict, float]:
    """8-bit textures in GL row order (row 0 = t 0) and the colour-sourcing offsets' range.

    Returns ({name: (..., 4) uint8}, src_range): albedo sRGB-encoded rgb with linear density;
    dir and offsets signed (x * 0.5 + 0.5, offsets over +-src_range), as target_es300.glsl decodes.
    """
    sh = np.asarray(t["shells"], np.float32)[:, ::-1]
    fn = np.asarray(t["fins"], np.float32)[::-1]
    src_range = float(max(np.abs(np.nan_to_num(sh[..., 4:6])).max(initial=0.0),
                          np.abs(np.nan_to_num(fn[..., 4])).max(initial=0.0), 1e-6))
    signed = lambda x: unorm8(x * 0.5 + 0.5)  # noqa: E731
    alb = np.asarray(t["albedo"], np.float32)[::-1]
    out = {
        "albedo": np.concatenate([unorm8(srgb_encode(alb[..., :3])), unorm8(alb[..., 3:4])], -1),
        "shell_a": np.concatenate([signed(sh[..., 0:3]), unorm8(sh[..., 3:4])], -1),
        "shell_b": np.concatenate([signed(sh[..., 4:6] / src_range), unorm8(sh[..., 6:8])], -1),
        "fin_a": np.concatenate([signed(fn[..., 0:3]), unorm8(fn[..., 3:4])], -1),
        "fin_b": np.concatenate([signed(fn[..., 4:5] / src_range), unorm8(fn[..., 5:7]),
                                 np.zeros_like(fn[..., :1], np.uint8)], -1),
    }
    return out, src_range


def display_lut(params: WebParams = WebParams()) -> np.ndarray:
    """(n, n, n, 3) float16, [b][g][r] (a 3D texture's order): the preview's OCIO display view
    at the log2 shaper's grid."""
    import PyOpenColorIO as OCIO
    n, (lo, hi) = params.lut_size, params.lut_log2
    x = (2.0 ** (lo + np.linspace(0.0, 1.0, n) * (hi - lo)) - 2.0 ** lo).astype(np.float32)
    b, g, r = np.meshgrid(x, x, x, indexing="ij")
    rgb = np.ascontiguousarray(np.stack([r, g, b], -1).reshape(-1, 3))
    display_processor().apply(OCIO.PackedImageDesc(rgb, rgb.shape[0], 1, 3))
    return np.clip(rgb, 0.0, 1.0).reshape(n, n, n, 3).astype(np.float16)


class Blob:
    """Arrays laid end to end (4-byte aligned) in one byte string; `meta` says where each is."""

    def __init__(self):
        self.parts, self.size, self.meta = [], 0, {}

    def add(self, name: str, a: np.ndarray) -> str:
        a = np.ascontiguousarray(a)
        kind = {"float32": "f4", "uint32": "u4", "uint8": "u1", "float16": "f2"}[a.dtype.name]
        self.meta[name] = {"offset": self.size, "bytes": a.nbytes, "type": kind, "shape": list(a.shape)}
        pad = (-a.nbytes) % 4
        self.parts += [a.tobytes(), b"\0" * pad]
        self.size += a.nbytes + pad
        return name

    def gzip_base64(self) -> str:
        return base64.b64encode(gzip.compress(b"".join(self.parts), 9, mtime=0)).decode("ascii")


def _camera(cam) -> dict:
    return {"eye": cam.eye.tolist(), "target": cam.target.tolist(), "up": np.asarray(cam.up, float).tolist(),
            "fov_y": float(cam.fov_y), "near": float(cam.near), "far": float(cam.far)}


def _animation(view: SceneView, prims: list[WebPrim], blob: Blob, params: WebParams) -> dict | None:
    """The buffers that change over the stage's time codes, per frame, within the byte budget."""
    start, end, tps = view.scene.time_range()
    if not end > start:
        return None
    first = {p.path: (dict(p.arrays), _motion(p)) for p in prims}
    probe = np.linspace(start, end, min(params.max_frames, int(end - start) + 1))
    view.set_time(float(probe[min(1, len(probe) - 1)]))
    view.index.sync()
    moving = {p.path: [k for k, a in p.arrays.items() if k not in ("index", "fin_index")
                       and not np.array_equal(a, first[p.path][0][k])] for p in prims}
    per_frame = sum(p.arrays[k].nbytes for p in prims for k in moving[p.path])
    if per_frame == 0 and all(_motion(p) == first[p.path][1] for p in prims):
        return None                   # nothing moves: no frames (wind gusts still play from u_time)
    n = int(np.clip(params.animation_bytes // max(per_frame, 1), 2, len(probe)))
    codes = np.linspace(start, end, n)
    frames = []
    for i, tc in enumerate(codes):
        view.set_time(float(tc))
        view.index.sync()
        frames.append({"time_code": float(tc), "prims": [
            {"buffers": {k: blob.add(f"{j}/{k}@{i}", p.arrays[k]) for k in moving[p.path]},
             "motion": _motion(p)} for j, p in enumerate(prims)]})
    return {"start": float(start), "end": float(end), "tps": float(tps), "frames": frames,
            "of": int(end - start) + 1}


def _level(lv, j: int, k: int, blob) -> dict:
    """A level of detail as the page draws it: its index list, its fins' arrays and what its fin
    cull reads (the same names as the mesh's own)."""
    f32 = lambda a: np.ascontiguousarray(a, np.float32)  # noqa: E731
    arrays = {"index": np.ascontiguousarray(lv.tris, np.uint32).reshape(-1),
              "fin_index": np.ascontiguousarray(lv.fin_static["index"], np.uint32),
              **{"fin_" + key: f32(lv.fin_static[key]) for key in ("fin_uv", "albedo_st", "dudv")},
              **{"fin_" + key: f32(lv.fin_points[key]) for key in ("position", "normal", "edge_normal", "edge_dir",
                                                                   *PER_POINT)}}
    return {"error": float(lv.error),
            "buffers": {key: blob.add(f"{j}/lod{k}/{key}", a) for key, a in arrays.items()},
            "fin_select": ({key: blob.add(f"{j}/lod{k}/sel/{key}", f32(getattr(lv, key)))
                            for key in ("fin_centre", "fin_normal", "fin_half")} if arrays["fin_index"].size else None),
            "counts": {"index": int(arrays["index"].size), "fin_index": int(arrays["fin_index"].size)}}


def _clusters(p, j: int, blob) -> dict:
    cl = p.clusters
    return {"tri_cluster": blob.add(f"{j}/cl/tri_cluster", cl.tri_cluster.astype(np.uint32)),
            **{k: blob.add(f"{j}/cl/{k}", np.asarray(getattr(cl, k), np.float32))
               for k in ("centre", "radius", "axis", "half_angle")},
            "count": len(cl), "length": cl.length}


def _motion(p) -> dict:
    m = ModernGLRenderDelegate.motion_uniforms(p, 0.0)
    m.pop("u_time")
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in m.items()}


def pack(view: SceneView, camera, params: WebParams = WebParams()) -> tuple[dict, str]:
    """(meta, data): what the page needs, meta as JSON-able dict, the arrays as gzip + base64."""
    blob = Blob()
    prims = view.delegate.prims
    raw = sum(a.nbytes for p in prims for a in p.arrays.values()) + sum(
        np.asarray(p.textures[k]).size for p in prims for k in ("shells", "fins", "albedo"))
    if raw > params.max_bytes:
        faces = sum(p.arrays["index"].size // 3 for p in prims)
        fins = sum(p.arrays.get("fin_index", np.zeros(0)).size // 6 for p in prims)
        raise InputError(view.root, f"too big for the browser viewer: {raw / 2**20:.0f} MB of arrays and textures "
                                    f"({faces} triangles, {fins} fins; the page takes up to {params.max_bytes / 2**20:.0f} MB); "
                                    "furpipe preview and furpipe view draw it")
    out, programs = [], {}
    for j, p in enumerate(prims):
        tex, src_range = pack_textures(p.textures)
        q = p.params
        features = p.features()
        for f in (features, ALL):            # its own programs, and the general ones (specialize off)
            for name in FUR_PROGRAMS:
                programs[program_key(name, f)] = dict(zip(("vertex", "fragment"),
                                                          program_sources(f"{name}.glsl", "es300", f)))
        out.append({
            "path": p.path,
            "features": sorted(features),
            "programs": {name: program_key(name, features) for name in FUR_PROGRAMS},
            "albedo_value": albedo_value(p, tex["albedo"]),
            "buffers": {k: blob.add(f"{j}/{k}", a) for k, a in p.arrays.items()},
            "textures": {k: blob.add(f"{j}/tex/{k}", a) for k, a in tex.items()},
            # what the page's fin cull reads (gl.py's silhouette_fins), object space
            # what the page's shell cull reads (preview.clusters), float32 as built
            "clusters": _clusters(p, j, blob),
            "levels": [_level(lv, j, k, blob) for k, lv in enumerate(p.levels, 1)],
            "fin_select": ({k: blob.add(f"{j}/sel/{k}", np.asarray(getattr(p, k), np.float32))
                            for k in ("fin_centre", "fin_normal", "fin_half")} if p.arrays.get("fin_index") is not None
                           and p.arrays["fin_index"].size else None),
            "src_range": src_range,
            "transform": p.transform.tolist(),
            "centre": np.asarray(p.centre, float).tolist(),
            "wind_scale": float(p.wind_scale),
            "layers": int(p.textures["shells"].shape[0]),
            "fur": {"length": float(q.length), "shell_count": int(q.shell_count), "tiling": float(q.tiling),
                    "density": float(q.density), "specular_exponent": float(q.specular_exponent),
                    "hair_radius": float(q.hair_radius), "coverage": float(p.coverage)},
            "motion": _motion(p),
            "counts": {"index": int(p.arrays["index"].size), "fin_index": int(p.arrays.get("fin_index", np.zeros(0)).size)},
        })
    opts = RenderOptions()
    meta = {
        "format": "furpipe-web 1",
        "asset": str(view.root),
        "programs": {**programs, "display": dict(zip(("vertex", "fragment"), program_sources("display.glsl", "es300")))},
        "attributes": {k: [list(a) for a in v] for k, v in ATTRIBUTES.items()},
        "index_buffer": INDEX_BUFFER,
        "samplers": {k: [n, int(u)] for k, (n, u) in SAMPLERS.items()},
        "options": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(opts).items()},
        "lighting": {k: list(v) for k, v in asdict(LIGHTING).items()},
        "background": list(BACKGROUND),
        "lut": {"size": params.lut_size, "log2": list(params.lut_log2), "data": blob.add("lut", display_lut(params))},
        "camera": _camera(camera),
        "controls": asdict(CONTROLS),
        "time": float(view.scene.time_seconds()),
        "prims": out,
    }
    meta["animation"] = _animation(view, prims, blob, params)
    meta["blob"] = blob.meta
    return meta, blob.gzip_base64()


def viewer_file(name: str) -> str:
    return resources.files("furpipe.preview").joinpath("webview", name).read_text()


def write_web_viewer(asset, out_dir: Path, camera=None, params: WebParams = WebParams()) -> Path:
    """Write the viewer of `asset` into out_dir (other files there are kept); returns index.html.

    camera : a callable SceneView -> Camera for the first frame (default: the preview's default view).
    """
    out_dir = check_output_dir(Path(out_dir))
    view = SceneView(asset, WebDelegate)
    cam = camera(view) if camera else view.default_camera()
    meta, data = pack(view, cam, params)
    title = Path(str(view.root)).stem
    html = viewer_file("index.html").replace("{{title}}", encode.html(title))
    # data only, each string JSON-encoded: no name reaches the script as code or in a comment
    script = ("window.FURPIPE_ASSET = " + encode.json_script(meta, separators=(",", ":")) + ";\n"
              "window.FURPIPE_DATA = " + encode.json_script(data) + ";\n")
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    with staged_dir(out_dir) as tmp:
        (tmp / "index.html").write_text(html)
        (tmp / "viewer.js").write_text(viewer_file("viewer.js"))
        (tmp / "asset.js").write_text(script)
    return out_dir / "index.html"


