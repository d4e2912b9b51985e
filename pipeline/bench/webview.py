"""The browser viewer's frame time against the desktop preview's, same asset, view and size.

    python -m furpipe.bench.webview [--size 512] [--runs 7] [--gpu]

The page (WebGL2 in headless Chromium: SwiftShader on the CPU, or the GPU with --gpu) draws
with `furpipeViewer.benchmark(n)`: n frames, each waited for with a 1-pixel read; the preview
(moderngl: llvmpipe here, or the GPU's driver) with Renderer.draw, which waits with finish().
Both are medians of n frames after a warm-up; the page also shows how far its frame is from
the preview's (mean absolute sRGB difference, /255).
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from .fillfloor import VIEWS, default_assets
from .metrics import median_time


def measure(assets: dict, size: int = 512, runs: int = 7, gpu: bool = False, views=VIEWS) -> list[dict]:
    from . import browser
    from ..preview.render import Renderer, display_transform
    from ..preview.web import _camera, write_web_viewer
    rows = []
    with tempfile.TemporaryDirectory() as tmp, browser.launch(gpu=gpu) as chrome:
        for label, asset in assets.items():
            page_path = write_web_viewer(asset, Path(tmp) / label)
            r = Renderer(asset)
            page = browser.Page(chrome, page_path, (size, size))
            for az in views:
                cam = r.default_camera(azimuth=az, elevation=20.0)
                page.set(camera=_camera(cam))
                page.evaluate("(n) => furpipeViewer.benchmark(n)", 2)          # warm-up
                web = page.evaluate("(n) => furpipeViewer.benchmark(n)", runs)
                desk, _ = median_time(lambda: r.draw(cam, (size, size)), runs)  # noqa: B023
                ref = (np.clip(display_transform(r.render(cam, (size, size))), 0, 1) * 255 + 0.5).astype(np.uint8)
                mad = float(np.abs(page.capture().astype(int) - ref.astype(int)).mean())
                rows.append({"asset": label, "azimuth": az, "page_ms": web["median_ms"], "preview_ms": 1000 * desk,
                             "mad": mad, "page_renderer": web["renderer"], "preview_renderer": r.ctx.info["GL_RENDERER"],
                             "page_errors": list(page.errors)})
            page.close()
            r.release()
    return rows


def table(rows, size: int) -> list[str]:
    out = ["| asset | view | page ms | preview ms | page / preview | page vs preview (mean abs, /255) |",
           "|---|---|---|---|---|---|"]
    for x in rows:
        out.append(f"| {x['asset']} | {x['azimuth']:g} | {x['page_ms']:.1f} | {x['preview_ms']:.1f} | "
                   f"{x['page_ms'] / max(x['preview_ms'], 1e-9):.2f}x | {x['mad']:.2f} |")
    if rows:
        out += ["", f"{size}x{size}. Page: {rows[0]['page_renderer']}. Preview: {rows[0]['preview_renderer']}."]
        errors = sorted({e for x in rows for e in x["page_errors"]})
        out.append("Console errors in the page: " + ("; ".join(errors) if errors else "none") + ".")
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--gpu", action="store_true", help="let Chromium use the GPU (else SwiftShader)")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        print("\n".join(table(measure(default_assets(Path(tmp)), a.size, a.runs, a.gpu), a.size)))


if __name__ == "__main__":
    main()
