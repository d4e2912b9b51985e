"""Headless rendering of an asset: scene delegate -> render index -> moderngl delegate -> image."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..mesh.vectors import unit_rows
from .camera import Camera
from .gl import ModernGLRenderDelegate, RenderOptions
from .sceneview import SceneView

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


class Renderer(SceneView):
    """Everything needed to draw one asset: a SceneView over the moderngl delegate."""

    def __init__(self, asset: str | Path, ctx=None, sources: dict | None = None):
        def delegate():          # asked for once the asset opened: a bad asset says so first
            self.ctx = ctx or headless_context()
            return ModernGLRenderDelegate(self.ctx, sources=sources)
        super().__init__(asset, delegate)
        self._fbo = {}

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
                     colour=(1.0, 0.8, 0.1), singular_colour=(1.0, 0.25, 0.85)) -> np.ndarray:
        """The comb field drawn over a display image (H, W, 3) as short lines, one per point
        (evenly thinned to max_lines), each from the skin along its comb, and a small ring on each
        of the field's singular points (mesh.tangent.singular_faces: where the groom whorls or parts),
        hidden where the skin is in front (the bald skin's depth); rgb None: over that bald skin
        itself. Returns a new image."""
        from ..mesh.tangent import singular_faces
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

        def pixels(world: np.ndarray):
            """(row, col, seen) of world points (k, 3): in the frame and not behind the skin."""
            clip = np.concatenate([world - camera.eye, np.ones((len(world), 1))], 1) @ vp.T
            ok = clip[:, 3] > 1e-9
            ndc = clip[:, :3] / np.where(ok, clip[:, 3], 1.0)[:, None]
            col = np.clip(((ndc[:, 0] + 1) * 0.5 * w).astype(np.int64), 0, w - 1)
            row = np.clip(((1 - ndc[:, 1]) * 0.5 * h).astype(np.int64), 0, h - 1)
            inside = ok & (np.abs(ndc[:, 0]) <= 1) & (np.abs(ndc[:, 1]) <= 1)
            return row, col, inside & (ndc[:, 2] * 0.5 + 0.5 <= depth[row, col] + 2e-4)

        t = np.linspace(0.0, 1.0, 12)
        ring = 4.0 * np.stack([np.cos(np.linspace(0, 2 * np.pi, 32)), np.sin(np.linspace(0, 2 * np.pi, 32))], 1)
        for p in self.index.prims.values():
            lean = np.linalg.norm(p.comb, axis=1)
            sel = np.flatnonzero(lean > 0)[:: max(1, int(np.ceil((lean > 0).sum() / max_lines)))]
            if not len(sel):
                continue
            m3, tr = p.transform[:3, :3], p.transform[:3, 3]
            a = p.points[sel] @ m3.T + tr
            n = p.normals[sel] @ m3.T
            d = p.comb[sel] @ m3.T
            d = unit_rows(d)[0]
            a = a + n * reach * 0.05
            row, col, seen = pixels((a[:, None, :] + d[:, None, :] * (reach * t)[None, :, None]).reshape(-1, 3))
            out[row[seen], col[seen]] = colour
            faces = p.topo.faces
            sing = singular_faces(faces, p.normals, p.comb)
            if len(sing):
                c = p.points[faces[sing]].mean(axis=1) + p.normals[faces[sing]].mean(axis=1) * reach * 0.05
                row, col, seen = pixels(c @ m3.T + tr)
                rr = np.clip(np.rint(row[seen, None] + ring[None, :, 1]).astype(np.int64), 0, h - 1)
                cc = np.clip(np.rint(col[seen, None] + ring[None, :, 0]).astype(np.int64), 0, w - 1)
                out[rr.reshape(-1), cc.reshape(-1)] = singular_colour
        return out

    def gl_error(self) -> str:
        return self.ctx.error

    def release(self):
        if self._fbo and self.ctx.fbo in self._fbo.values():
            # moderngl rebinds the context's last framebuffer after making the next one: a
            # released one there is a GL_INVALID_OPERATION for the next renderer on this context
            (self.ctx.screen or self.ctx.detect_framebuffer(0)).use()
        for f in self._fbo.values():
            f.release()
        self._fbo = {}
        self.delegate.release()


def display_processor(working: str = "ACEScg"):
    """OCIO's CPU processor from the working space to the default sRGB view (the preview's
    display; the browser viewer bakes it into a 3D LUT)."""
    import PyOpenColorIO as OCIO

    from ..colour import config, resolve_space
    cfg = config()
    display = "sRGB - Display" if "sRGB - Display" in cfg.getDisplays() else cfg.getDefaultDisplay()
    t = OCIO.DisplayViewTransform(src=resolve_space(cfg, working), display=display,
                                  view=cfg.getDefaultView(display))
    return cfg.getProcessor(t).getDefaultCPUProcessor()


def display_transform(img: np.ndarray, working: str = "ACEScg") -> np.ndarray:
    """Scene-linear RGB to sRGB display values in [0, 1] with OCIO's default sRGB view."""
    import PyOpenColorIO as OCIO
    rgb = np.ascontiguousarray(np.nan_to_num(img[..., :3], nan=0.0, posinf=0.0, neginf=0.0), np.float32).copy()
    flat = rgb.reshape(-1, 3)
    display_processor(working).apply(OCIO.PackedImageDesc(flat, flat.shape[0], 1, 3))
    return np.clip(rgb, 0.0, 1.0)


def write_png(path: Path, rgb01: np.ndarray) -> None:
    import OpenImageIO as oiio

    from ..fsutil import require_nameable
    require_nameable(path)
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
