"""Driving the browser viewer in headless Chromium (Playwright): for the tests and the bench.

WebGL2 comes from SwiftShader (ANGLE on Vulkan, on the CPU) where there is no GPU; with a GPU,
`gpu=True` lets Chromium use it.
"""
from __future__ import annotations

import base64
import shutil
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..errors import InputError

SWIFTSHADER = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
QUIET = ["--no-sandbox", "--ignore-gpu-blocklist", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", "--no-first-run", "--disable-quic"]


def chromium() -> str | None:
    """Debian's chromium (or Google Chrome) on PATH, else None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


@contextmanager
def launch(gpu: bool = False):
    """A headless Chromium browser (InputError where Playwright or Chromium is missing)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise InputError(None, "the browser viewer's checks need Playwright (pip install playwright)") from None
    exe = chromium()
    if exe is None:
        raise InputError(None, "no Chromium here (Debian: apt-get install chromium)")
    args = QUIET + ([] if gpu else SWIFTSHADER) + (["--enable-gpu", "--use-angle=vulkan"] if gpu else [])
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=args)
        try:
            yield b
        finally:
            b.close()


class Page:
    """One page, offline, at a size (CSS pixels, device scale 1; `context` options such as
    color_scheme or viewport pass to the browser context). It records console errors, page
    errors and every request that is not a file://, data: or blob: URL (then refused). viewer:
    wait until the furpipe viewer has drawn (or failed); else until the page has loaded."""

    def __init__(self, browser, index_html: Path, size=(512, 512), timeout_s: float = 60.0, query: str = "",
                 viewer: bool = True, **context):
        context.setdefault("viewport", {"width": size[0], "height": size[1]})
        context.setdefault("device_scale_factor", 1)
        self.context = browser.new_context(offline=True, **context)
        self.page = self.context.new_page()
        self.errors, self.remote, self.dialogs = [], [], []
        # a dialog (alert, confirm, prompt) is script the page did not mean to run: recorded, dismissed
        self.page.on("dialog", lambda d: (self.dialogs.append(d.message), d.dismiss()))
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.route("**/*", lambda route: (self.remote.append(route.request.url), route.abort())
                        if not route.request.url.startswith(("file:", "data:", "blob:")) else route.continue_())
        self.page.goto(Path(index_html).resolve().as_uri() + (f"?{query}" if query else ""))
        if not viewer:
            self.page.wait_for_load_state("load")
            return
        self.page.wait_for_function("() => window.furpipeViewer && (window.furpipeViewer.ready || window.furpipeViewer.error)",
                                    timeout=timeout_s * 1000)
        err = self.page.evaluate("window.furpipeViewer.error")
        if err:
            self.errors.append(err)

    def evaluate(self, js: str, arg=None):
        return self.page.evaluate(js, arg)

    def set(self, **opts) -> None:
        """Change what the viewer draws (fur, fins, lod, shells, fur_length, camera) and draw it."""
        self.page.evaluate("(o) => { furpipeViewer.set(o); furpipeViewer.benchmark(1); }", opts)

    def capture(self) -> np.ndarray:
        """The displayed frame, (H, W, 3) uint8, rows top first."""
        c = self.page.evaluate("furpipeViewer.capture()")
        return np.frombuffer(base64.b64decode(c["rgba"]), np.uint8).reshape(c["height"], c["width"], 4)[..., :3].copy()

    def close(self):
        self.context.close()
