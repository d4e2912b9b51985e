"""Headless rendering of an asset: scene delegate -> render index -> moderngl delegate -> image."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..asset import open_asset
from ..errors import InputError
from .camera import Camera, frame_bounds
from .gl import ModernGLRenderDelegate, RenderOptions
from .index import RenderIndex
from .scene import UsdSceneDelegate

BACKGROUND = (0.045, 0.05, 0.06)       # scene-linear, behind the asset


def headless_context():
    """A standalone OpenGL 3.3 context over EGL (Mesa's llvmpipe where there is no GPU)."""
    import moderngl
    try:
        return moderngl.create_standalone_context(require=330, backend="egl")
    except Exception as e:  # noqa: BLE001 - many backends, many exception types
        raise InputError(None, f"no headless OpenGL (EGL) available: {e}. On Debian: apt-get install "
                           "libegl1 libegl-mesa0 libgl1-mesa-dri") from None


def read_rgba(fbo, copy: bool = True) -> np.ndarray:
    """The framebuffer's float RGBA, (H, W, 4) float32, picture order (row 0 = top); copy=False
    gives a read-only view for a caller that makes its own array from it."""
    w, h = fbo.size
    img = np.frombuffer(fbo.color_attachments[0].read(), np.float32).reshape(h, w, 4)[::-1]
    return img.copy() if copy else img


def over_background(img: np.ndarray, background) -> np.ndarray:
    """Premultiplied img over a scene-linear RGB background, in place; None leaves it as is."""
    if background is not None:
        img[..., :3] += np.asarray(background, np.float32) * (1.0 - img[..., 3:4])
    return img


class Renderer:
    """Everything needed to draw one asset: stage, scene delegate, render index, GL delegate."""

    def __init__(self, asset: str | Path, ctx=None, sources: dict | None = None):
        self.root, self.stage = open_asset(asset)
        self.scene = UsdSceneDelegate(self.stage)
        if not self.scene.fur_meshes():
            raise InputError(self.root, "no Mesh with FurAPI to draw")
        self.ctx = ctx or headless_context()
        self.delegate = ModernGLRenderDelegate(self.ctx, sources=sources)
        self.index = RenderIndex(self.scene, self.delegate)
        self.index.sync()
        self._fbo = {}

    @property
    def up_axis(self) -> str:
        from pxr import UsdGeom
        return str(UsdGeom.GetStageUpAxis(self.stage))

    def bounds(self, with_fur: bool = True) -> tuple[np.ndarray, np.ndarray]:
        los, his = [], []
        for p in self.index.prims.values():
            w = p.points @ p.transform[:3, :3].T + p.transform[:3, 3]
            pad = p.params.length if with_fur else 0.0
            los.append(w.min(axis=0) - pad)
            his.append(w.max(axis=0) + pad)
        return np.min(los, axis=0), np.max(his, axis=0)

    def default_camera(self, azimuth: float = 35.0, elevation: float = 15.0, distance: float = 1.0,
                       target=None, fov: float = 30.0) -> Camera:
        """The framing camera (see frame_bounds): target a point (3,) or a prim path."""
        lo, hi = self.bounds()
        if isinstance(target, str):
            target = self.prim_centre(target)
        return frame_bounds(lo, hi, self.up_axis, azimuth, elevation, fov_y=fov, distance=distance, target=target)

    def prim_centre(self, path: str) -> np.ndarray:
        """The world centre of a prim's bounds (InputError where there is no such prim)."""
        from pxr import Usd, UsdGeom
        prim = self.stage.GetPrimAtPath(path) if path.startswith("/") else None
        if not prim:
            raise InputError(self.root, f"--target {path}: no such prim (a prim path like /spot/mesh, or 'x y z')")
        box = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_]).ComputeWorldBound(prim)
        r = box.ComputeAlignedRange()
        if r.IsEmpty():
            raise InputError(self.root, f"--target {path}: the prim has no extent to look at")
        return (np.array(r.GetMin(), np.float64) + np.array(r.GetMax(), np.float64)) * 0.5

    def close_up(self, azimuth: float = 35.0, elevation: float = 15.0, tiles: float = 3.0) -> Camera:
        """A close-up where about `tiles` fur tiles fill the frame: looking from the default
        camera's direction at the surface point nearest that camera (so it faces the view)."""
        far = self.default_camera(azimuth, elevation)
        best, best_d, tile = None, np.inf, np.inf
        for p in self.index.prims.values():
            w = p.points @ p.transform[:3, :3].T + p.transform[:3, 3]
            d = np.linalg.norm(w - far.eye, axis=1)
            i = int(np.argmin(d))
            if d[i] < best_d:
                best, best_d = w[i], d[i]
            scale = float(np.linalg.norm(p.transform[:3, :3], axis=0).max())
            tile = min(tile, scale / max(p.params.tiling, 1e-12) if p.topo["has_fur_st"] else np.inf)
        if not np.isfinite(tile):       # v1: a tile per 1/tiling of st; its world size from the asset's record
            tile = self.tile_size()
        lo, hi = self.bounds()
        framing = np.linalg.norm(far.eye - far.target)
        want = tiles * tile / (2 * np.tan(np.radians(far.fov_y) / 2))
        return frame_bounds(lo, hi, self.up_axis, azimuth, elevation, fov_y=far.fov_y,
                            distance=float(np.clip(want / max(framing, 1e-12), 1e-4, 1.0)), target=best)

    def tile_size(self) -> float:
        """The fur tile's world size the asset records (furpipe convert), else 1/20 of the bounds."""
        import json
        data = json.loads(self.stage.GetRootLayer().customLayerData.get("furpipe", "{}") or "{}")
        lo, hi = self.bounds(with_fur=False)
        return float(data.get("tile_size") or np.linalg.norm(hi - lo) / 20)

    def framebuffer(self, size):
        """The float RGBA + depth framebuffer of this size (made once, kept for reuse)."""
        if size not in self._fbo:
            ctx = self.ctx
            self._fbo[size] = ctx.framebuffer(color_attachments=[ctx.texture(size, 4, dtype="f4")],
                                              depth_attachment=ctx.depth_texture(size))
        return self._fbo[size]

    def draw(self, camera: Camera, size=(512, 512), opts: RenderOptions = RenderOptions()) -> dict:
        """Draw a frame into this renderer's framebuffer and wait for it: what a frame costs,
        without reading it back. Returns {prim path: shells drawn}."""
        self.index.sync()
        fbo = self.framebuffer(tuple(size))
        fbo.use()
        self.ctx.viewport = (0, 0, *size)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self.last_drawn = self.delegate.render(camera, size, opts, self.scene.time_seconds())
        self.ctx.finish()
        return self.last_drawn

    def render(self, camera: Camera, size=(512, 512), opts: RenderOptions = RenderOptions(),
               background=BACKGROUND) -> np.ndarray:
        """(H, W, 4) float32 scene-linear premultiplied RGBA, picture order (row 0 = top).

        The background is composited in; alpha keeps the asset's coverage.
        """
        self.draw(camera, size, opts)
        return over_background(read_rgba(self.framebuffer(tuple(size))), background)

    def has_comb(self) -> bool:
        return any(np.abs(p.comb).max(initial=0.0) > 0 for p in self.index.prims.values())

    def comb_overlay(self, camera: Camera, size, rgb: np.ndarray | None = None, max_lines: int = 4000,
                     colour=(1.0, 0.8, 0.1)) -> np.ndarray:
        """The comb field drawn over a display image (H, W, 3) as short lines, one per point
        (evenly thinned to max_lines), each from the skin along its comb, hidden where the skin
        is in front (the bald skin's depth); rgb None: over that bald skin itself. Returns a new
        image."""
        from .gl import RenderOptions
        self.draw(camera, size, RenderOptions(fur=False))
        w, h = size
        fbo = self.framebuffer(tuple(size))
        if rgb is None:
            rgb = display_transform(over_background(read_rgba(fbo), BACKGROUND))
        depth = np.frombuffer(fbo.depth_attachment.read(), np.float32).reshape(h, w)[::-1]
        vp = camera.projection(w / h) @ camera.view_rotation()
        lo, hi = self.bounds(with_fur=False)
        reach = 0.04 * float(np.linalg.norm(hi - lo))
        out = np.array(rgb, np.float32, copy=True)
        t = np.linspace(0.0, 1.0, 12)
        for p in self.index.prims.values():
            lean = np.linalg.norm(p.comb, axis=1)
            sel = np.flatnonzero(lean > 0)[:: max(1, int(np.ceil((lean > 0).sum() / max_lines)))]
            if not len(sel):
                continue
            m3, tr = p.transform[:3, :3], p.transform[:3, 3]
            a = p.points[sel] @ m3.T + tr
            n = p.normals[sel] @ m3.T
            d = p.comb[sel] @ m3.T
            d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
            a = a + n * reach * 0.05
            pts = (a[:, None, :] + d[:, None, :] * (reach * t)[None, :, None]).reshape(-1, 3) - camera.eye
            clip = np.concatenate([pts, np.ones((len(pts), 1))], 1) @ vp.T
            ok = clip[:, 3] > 1e-9
            ndc = clip[:, :3] / np.where(ok, clip[:, 3], 1.0)[:, None]
            col = np.clip(((ndc[:, 0] + 1) * 0.5 * w).astype(np.int64), 0, w - 1)
            row = np.clip(((1 - ndc[:, 1]) * 0.5 * h).astype(np.int64), 0, h - 1)
            z = ndc[:, 2] * 0.5 + 0.5
            inside = ok & (np.abs(ndc[:, 0]) <= 1) & (np.abs(ndc[:, 1]) <= 1)
            seen = inside & (z <= depth[row, col] + 2e-4)
            out[row[seen], col[seen]] = colour
        return out

    def set_time(self, time_code: float) -> None:
        """Move the stage's time: animated points, tweened normals and motion follow."""
        self.scene.set_time(time_code)

    def gl_error(self) -> str:
        return self.ctx.error

    def release(self):
        for f in self._fbo.values():
            f.release()
        self.delegate.release()


def display_transform(img: np.ndarray, working: str = "ACEScg") -> np.ndarray:
    """Scene-linear RGB to sRGB display values in [0, 1] with OCIO's default sRGB view."""
    import PyOpenColorIO as OCIO

    from ..colour import config, resolve_space
    cfg = config()
    display = "sRGB - Display" if "sRGB - Display" in cfg.getDisplays() else cfg.getDefaultDisplay()
    t = OCIO.DisplayViewTransform(src=resolve_space(cfg, working), display=display,
                                  view=cfg.getDefaultView(display))
    proc = cfg.getProcessor(t).getDefaultCPUProcessor()
    rgb = np.ascontiguousarray(np.nan_to_num(img[..., :3], nan=0.0, posinf=0.0, neginf=0.0), np.float32).copy()
    flat = rgb.reshape(-1, 3)
    proc.apply(OCIO.PackedImageDesc(flat, flat.shape[0], 1, 3))
    return np.clip(rgb, 0.0, 1.0)


def write_png(path: Path, rgb01: np.ndarray) -> None:
    import OpenImageIO as oiio
    img = (np.clip(rgb01, 0, 1) * 255 + 0.5).astype(np.uint8)
    spec = oiio.ImageSpec(img.shape[1], img.shape[0], img.shape[2], oiio.UINT8)
    spec.attribute("DateTime", "")      # no timestamp: the same render gives the same file
    buf = oiio.ImageBuf(spec)
    buf.set_pixels(oiio.ROI(), np.ascontiguousarray(img))
    if not buf.write(str(path)):
        raise InputError(path, f"cannot write the image ({buf.geterror() or 'unknown format or no permission'})")


def write_gif(path: Path, frames: list[np.ndarray], fps: float = 12.0) -> bool:
    """Animated GIF through OIIO (one subimage per frame). False when OIIO cannot write GIFs."""
    import OpenImageIO as oiio
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.supports("multiimage"):
        return False
    specs = []
    for f in frames:
        s = oiio.ImageSpec(f.shape[1], f.shape[0], 3, oiio.UINT8)
        s.attribute("FramesPerSecond", oiio.TypeRational, [int(round(fps)), 1])
        s.attribute("oiio:LoopCount", 0)
        specs.append(s)
    if not out.open(str(path), specs):
        return False
    for i, f in enumerate(frames):
        if i:
            out.open(str(path), specs[i], "AppendSubimage")
        out.write_image((np.clip(f, 0, 1) * 255 + 0.5).astype(np.uint8))
    out.close()
    return True


def contact_sheet(images: list[np.ndarray], cols: int = 3) -> np.ndarray:
    """Tile display images (H, W, 3) in a grid (all the same size)."""
    h, w, c = images[0].shape
    rows = (len(images) + cols - 1) // cols
    sheet = np.zeros((rows * h, cols * w, c), np.float32)
    for i, im in enumerate(images):
        r, k = divmod(i, cols)
        sheet[r * h:(r + 1) * h, k * w:(k + 1) * w] = im
    return sheet
