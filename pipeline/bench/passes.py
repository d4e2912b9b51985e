"""Which pass writes depth, and in which order fins and shells are drawn, against the strands.

    python -m furpipe.bench.passes [--size 320]

The same asset, views and strand reference as the report's headline (spot's default asset,
three views, 8x8 samples), drawn with the delegate's own passes in other orders: the product's
(fins without depth writes, then shells writing depth), the architecture sketch's (shells, then
fins, neither writing depth), and the variants between. Error: mean over views of RMSE
(scene-linear) and DSSIM (display) to the strands; time: draw time of the three views.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

# (label, fins first, shells write depth, fins drawn)
ORDERS = (("fins, then shells writing depth (the product)", True, True, True),
          ("shells, then fins, no depth writes (the sketch)", False, False, True),
          ("shells writing depth, then fins", False, True, True),
          ("shells writing depth, no fins", False, True, False),
          ("shells, no depth writes, no fins", False, False, False))


def draw(r, camera, size, fins_first: bool, shell_depth: bool, fins: bool) -> None:
    """One frame into r's framebuffer with the delegate's skin, fin and shell passes in this order."""
    from ..preview.gl import Frame, RenderOptions, depth_writes
    d, ctx = r.delegate, r.ctx
    fbo = r.framebuffer(tuple(size))
    fbo.use()
    ctx.viewport = (0, 0, *size)
    fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
    vp = camera.projection(size[0] / size[1]) @ camera.view_rotation()
    frame = Frame(camera, tuple(size), RenderOptions(fins=fins), r.scene.time_seconds(),
                  {"u_view_proj": vp.T, "u_eye": np.zeros(3, np.float32), **d.lights(camera)})
    d.skin_pass(frame)
    ctx.enable(ctx.BLEND)
    ctx.blend_func = ctx.ONE, ctx.ONE_MINUS_SRC_ALPHA
    if fins and fins_first:
        depth_writes(ctx, False)
        d.fin_pass(frame)
    depth_writes(ctx, shell_depth)
    d.shell_pass(frame)
    if fins and not fins_first:
        depth_writes(ctx, False)
        d.fin_pass(frame)
    depth_writes(ctx, True)
    ctx.disable(ctx.BLEND)
    ctx.finish()


def measure(size: int = 320, runs: int = 5) -> list[dict]:
    from ..preview.render import BACKGROUND, Renderer, display_transform, headless_context, over_background, read_rgba
    from .strands import StrandRenderer
    from .metrics import dssim, median_time, rmse_linear
    from .report import HAIRS, SUPERSAMPLE, _asset
    ctx = headless_context()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        r = Renderer(_asset(Path(tmp), "spot_default", 256, 16, HAIRS), ctx=ctx)
        cams = [r.default_camera(azimuth=a).dolly(0.75) for a in (150.0, 60.0, 270.0)]
        sr = StrandRenderer(Renderer(_asset(Path(tmp), "spot_ref", 256, 128, HAIRS), ctx=ctx))
        strands = [sr.render(c, (size, size), SUPERSAMPLE, BACKGROUND) for c in cams]
        sdisp = [display_transform(s) for s in strands]
        for label, *order in ORDERS:
            t, _ = median_time(lambda: [draw(r, c, (size, size), *order) for c in cams], runs)  # noqa: B023
            imgs = []
            for c in cams:
                draw(r, c, (size, size), *order)
                imgs.append(over_background(read_rgba(r.framebuffer((size, size))), BACKGROUND))
            rows.append({"order": label, "ms": 1000 * t / len(cams),
                         "rmse": float(np.mean([rmse_linear(a, b) for a, b in zip(imgs, strands)])),
                         "dssim": float(np.mean([dssim(display_transform(a), b) for a, b in zip(imgs, sdisp)]))})
    ctx.release()
    return rows


def table(rows) -> list[str]:
    out = ["| passes | RMSE to strands | DSSIM to strands | ms per frame |", "|---|---|---|---|"]
    out += [f"| {x['order']} | {x['rmse']:.4f} | {x['dssim']:.4f} | {x['ms']:.1f} |" for x in rows]
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", type=int, default=320)
    a = ap.parse_args(argv)
    print("\n".join(table(measure(a.size))))


if __name__ == "__main__":
    main()
