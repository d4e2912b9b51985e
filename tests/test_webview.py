"""The browser viewer (furpipe view ASSET --web DIR) in headless Chromium, WebGL2 on SwiftShader:
offline, no console error, and its first frame is the preview's."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import shared

pytest.importorskip("playwright.sync_api")
from furpipe.bench import browser  # noqa: E402

pytestmark = [pytest.mark.slow,     # a real browser: seconds per page
              pytest.mark.skipif(browser.chromium() is None, reason="no chromium here (.ci/run installs it)")]
ROOT = Path(__file__).resolve().parents[1]
SIZE = (320, 256)


def run(*args):
    return subprocess.run([sys.executable, "-m", "furpipe", *map(str, args)], capture_output=True, text=True)


def read_png(path: Path) -> np.ndarray:
    import OpenImageIO as oiio
    return oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8)[..., :3]


def silhouette(img: np.ndarray, background: np.ndarray) -> np.ndarray:
    """Pixels that are not the background (by more than 4/255 in any channel)."""
    return np.abs(img.astype(int) - background.astype(int)).max(-1) > 4


def background_display() -> np.ndarray:
    from furpipe.preview.render import BACKGROUND, display_transform
    return (display_transform(np.array([[[*BACKGROUND, 0.0]]], np.float32))[0, 0] * 255 + 0.5).astype(np.uint8)


@pytest.fixture(scope="module")
def chrome():
    with browser.launch() as b:
        yield b


@pytest.fixture(scope="module")
def spot(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("web")
    r = run("convert", ROOT / "samples" / "spot" / "spot_triangulated.obj", "-o", tmp, "--name", "spot")
    assert r.returncode == 0, r.stderr
    return tmp / "spot"


def web_and_preview(asset: Path, tmp: Path, *view):
    r = run("view", asset, "--web", tmp / "web", *view)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "index.html" in r.stdout
    p = run("preview", asset, "-o", tmp / "preview.png", "--size", f"{SIZE[0]}x{SIZE[1]}", *view)
    assert p.returncode == 0, p.stderr
    return tmp / "web" / "index.html", read_png(tmp / "preview.png")


def agreement(chrome, page_path: Path, ref: np.ndarray, query: str = ""):
    page = browser.Page(chrome, page_path, SIZE, query=query)
    try:
        assert page.errors == [] and page.remote == []
        assert page.evaluate("furpipeViewer.framesDrawn") >= 1
        img = page.capture()
        bald = (page.set(fur=False), page.capture())[1]
    finally:
        page.close()
    bg = background_display()
    a, b = silhouette(img, bg), silhouette(ref, bg)
    iou = (a & b).sum() / max((a | b).sum(), 1)
    mad = np.abs(img.astype(int) - ref.astype(int)).mean()
    return img, bald, iou, mad


def on_and_off(page, option: str):
    """The page's frame with an option that skips work on (as it opened) and then off: both
    captures, checking that neither drew with an error."""
    on = page.capture()
    page.set(**{option: False})
    off = page.capture()
    assert page.errors == []
    return on, off


def test_first_frame_is_the_preview_on_the_sample(chrome, spot, tmp_path):
    page, ref = web_and_preview(spot, tmp_path)
    size = sum(f.stat().st_size for f in page.parent.iterdir())
    assert size <= 15e6, f"spot's page is {size / 1e6:.1f} MB"
    img, bald, iou, mad = agreement(chrome, page, ref)
    assert img.shape == ref.shape
    assert iou >= 0.9 and mad <= 10, (iou, mad)
    # like the preview's own check: fur reaches beyond the bald skin's silhouette
    bg = background_display()
    beyond = silhouette(img, bg) & ~silhouette(bald, bg)
    assert beyond.sum() > 0.02 * silhouette(bald, bg).sum()
    # the 8-bit sRGB frame, for browsers without half-float render targets: still the preview
    img8, _, iou8, mad8 = agreement(chrome, page, ref, query="frame=srgb8")
    assert iou8 >= 0.9 and mad8 <= 10, (iou8, mad8)


def test_first_frame_is_the_preview_on_an_unseen_mesh(chrome, tmp_path):
    # capsule: a textured mesh no other render test draws; a view other than the default
    r = run("convert", shared("capsule.obj"), "-o", tmp_path)
    assert r.returncode == 0, r.stderr
    page, ref = web_and_preview(tmp_path / "capsule", tmp_path, "--azimuth", "120", "--elevation", "30",
                                "--distance", "0.7")
    img, bald, iou, mad = agreement(chrome, page, ref)
    assert iou >= 0.9 and mad <= 10, (iou, mad)


def test_frame_uniforms_are_the_desktop_delegates(chrome, spot, tmp_path):
    """The page computes each frame's uniforms itself (orbit, zoom, LOD): they must be gl.py's."""
    from furpipe.preview.gl import Frame, RenderOptions
    from furpipe.preview.render import Renderer
    r = run("view", spot, "--web", tmp_path / "web", "--azimuth", "200", "--fov", "40")
    assert r.returncode == 0, r.stderr
    page = browser.Page(chrome, tmp_path / "web" / "index.html", SIZE)
    try:
        page.set(lod=True, fur_length=0.05)
        js = page.evaluate("furpipeViewer.uniforms()")[0]
    finally:
        page.close()
    page = browser.Page(chrome, tmp_path / "web" / "index.html", SIZE)
    try:
        fins_js = page.evaluate("furpipeViewer.finsDrawn()")[0]          # the default frame's fin cull
    finally:
        page.close()
    ren = Renderer(spot)
    cam = ren.default_camera(200.0, 15.0, fov=40.0)
    ren.draw(cam, SIZE)
    assert fins_js == ren.delegate.prims[0].fins_drawn and 0 < fins_js < len(ren.delegate.prims[0].fin_centre)
    d, p = ren.delegate, ren.delegate.prims[0]
    opts = RenderOptions(lod=True, fur_length=0.05)
    vp = cam.projection(SIZE[0] / SIZE[1]) @ cam.view_rotation()
    frame = Frame(cam, SIZE, opts, ren.scene.time_seconds(), {"u_view_proj": vp.T, "u_eye": np.zeros(3), **d.lights(cam)})
    n = d.shells_for(p, cam, SIZE, opts)
    want = {"shell": {**d.fur_uniforms(p, frame), "u_shells": n, "u_layers": p.layers, "u_tiling": p.params.tiling,
                      "u_slab": d.slab_ratio(p, n, opts)},
            "fin": {**d.fur_uniforms(p, frame), "u_fade": opts.fin_fade}}
    assert 1 <= n < p.layers            # LOD drew fewer shells than the texture holds
    for prog, values in want.items():
        for k, v in values.items():
            np.testing.assert_allclose(np.ravel(js[prog][k]), np.ravel(v), rtol=1e-5, atol=1e-6, err_msg=f"{prog} {k}")
    ren.release()


def test_review_pages_link_the_viewer(chrome, tmp_path):
    # validate --html --web: a viewer for the asset it can draw, a reason for the one it cannot
    good, bad = ROOT / "samples" / "good" / "torus", ROOT / "samples" / "bad" / "nan_st"
    r = run("validate", good, bad, "--html", tmp_path / "v" / "r.html", "--web")
    assert r.returncode == 1, r.stdout + r.stderr
    html = (tmp_path / "v" / "r.html").read_text()
    links = re.findall(r'class="viewer" href="([^"]+)"', html)
    assert links == ["r_web/torus/index.html"] and "No browser viewer" in html
    page = browser.Page(chrome, tmp_path / "v" / links[0], (96, 96))
    assert page.errors == [] and page.evaluate("furpipeViewer.framesDrawn") >= 1
    page.close()
    assert run("validate", good, "--web").returncode == 2         # --web needs the page it sits beside
    # batch validate of a folder given relative to the current one (a usdz among them)
    b = subprocess.run([sys.executable, "-m", "furpipe", "batch", "validate", "samples/good", "-o", str(tmp_path / "b"),
                        "--html", str(tmp_path / "b.html"), "--web"], capture_output=True, text=True, cwd=ROOT)
    assert b.returncode == 0, b.stdout + b.stderr
    links = re.findall(r'class="viewer" href="([^"]+)"', (tmp_path / "b.html").read_text())
    assert sorted(links) == ["b_web/torus/index.html", "b_web/torus_usdz/index.html"]
    page = browser.Page(chrome, tmp_path / links[1], (96, 96))
    assert page.errors == [] and page.evaluate("furpipeViewer.framesDrawn") >= 1
    page.close()


def test_animation_time_samples_play_in_the_page(chrome, tmp_path):
    from conftest import breathing_torus
    src = breathing_torus(tmp_path / "breath.usda")
    r = run("convert", src, "-o", tmp_path, "--name", "breath", "--set", "resolution=64", "--set", "shells=8")
    assert r.returncode == 0, r.stderr
    asset = tmp_path / "breath"
    assert run("view", asset, "--web", tmp_path / "web").returncode == 0
    assert run("preview", asset, "-o", tmp_path / "t3.png", "--size", f"{SIZE[0]}x{SIZE[1]}", "--time", "3").returncode == 0
    page = browser.Page(chrome, tmp_path / "web" / "index.html", SIZE)
    try:
        assert page.evaluate("FURPIPE_ASSET.animation.frames.length") == 12
        first = page.capture()
        page.set(time=3 / 24)                   # seconds: time code 3 at 24 per second
        img = page.capture()
        assert page.errors == []
    finally:
        page.close()
    ref = read_png(tmp_path / "t3.png")
    bg = background_display()
    a, b = silhouette(img, bg), silhouette(ref, bg)
    assert (a & b).sum() / max((a | b).sum(), 1) >= 0.9 and np.abs(img.astype(int) - ref.astype(int)).mean() <= 10
    assert np.abs(first.astype(int) - img.astype(int)).mean() > 0.5      # the points moved


def test_the_controls_orbit_zoom_and_toggle_without_an_error(chrome, spot, tmp_path):
    assert run("view", spot, "--web", tmp_path / "web").returncode == 0
    page = browser.Page(chrome, tmp_path / "web" / "index.html", SIZE)
    try:
        pg = page.page
        first, drawn = page.capture(), page.evaluate("furpipeViewer.framesDrawn")
        pg.mouse.move(160, 128)
        pg.mouse.down()
        pg.mouse.move(220, 100, steps=4)                       # orbit
        pg.mouse.up()
        pg.wait_for_function(f"() => furpipeViewer.framesDrawn > {drawn}")
        page.evaluate("furpipeViewer.benchmark(1)")
        orbited = page.capture()
        d0 = np.linalg.norm(np.subtract(*page.evaluate("[furpipeViewer.state.camera.eye, furpipeViewer.state.camera.target]")))
        for _ in range(40):                                    # far past the zoom limit, in
            pg.mouse.wheel(0, -800)
        for key in ("f", "l", "ArrowUp", "+"):
            pg.keyboard.press(key)
        page.evaluate("furpipeViewer.benchmark(1)")
        cam = page.evaluate("furpipeViewer.state.camera")
        opts = page.evaluate("furpipeViewer.state.opts")
        assert page.errors == []
        assert np.abs(orbited.astype(int) - first.astype(int)).mean() > 1
        d = np.linalg.norm(np.subtract(cam["eye"], cam["target"]))
        assert np.isfinite(cam["eye"]).all() and 0 < d < 0.01 * d0 and cam["near"] > 0   # clamped, never onto the target
        assert opts["fins"] is False and opts["lod"] is True
    finally:
        page.close()


def test_the_page_and_the_window_share_their_controls(chrome, spot, tmp_path):
    """A drag, a wheel notch and Up do in the page what furpipe.preview.controls does for the
    window (the window's own handlers are checked against it in test_preview)."""
    from furpipe.preview.camera import Camera
    from furpipe.preview.controls import CONTROLS, drag, zoom
    assert run("view", spot, "--web", tmp_path / "web").returncode == 0
    page = browser.Page(chrome, tmp_path / "web" / "index.html", SIZE)
    try:
        pg = page.page
        a = page.evaluate("FURPIPE_ASSET.camera")
        first = Camera(np.array(a["eye"]), np.array(a["target"]), np.array(a["up"]), a["fov_y"], a["near"], a["far"])
        assert page.evaluate("FURPIPE_ASSET.controls")["length_step"] == CONTROLS.length_step
        pg.mouse.move(160, 128)
        pg.mouse.down()
        pg.mouse.move(190, 108)                           # one move: dx 30, dy -20 (up)
        pg.mouse.up()
        got = page.evaluate("furpipeViewer.state.camera")
        want = drag(first, 30, -20)
        np.testing.assert_allclose(got["eye"], want.eye, rtol=1e-9, atol=1e-9 * np.abs(want.eye).max())
        pg.mouse.wheel(0, 100)                            # one notch towards the user: farther
        pg.wait_for_function("() => true")
        got = page.evaluate("furpipeViewer.state.camera")
        want = zoom(want, first, -1)
        np.testing.assert_allclose(got["eye"], want.eye, rtol=1e-9, atol=1e-9 * np.abs(want.eye).max())
        np.testing.assert_allclose([got["near"], got["far"]], [want.near, want.far], rtol=1e-9)
        pg.keyboard.press("ArrowUp")
        assert page.evaluate("furpipeViewer.state.lengthScale") == pytest.approx(CONTROLS.length_step)
        assert page.errors == []
    finally:
        page.close()


def test_the_page_compiles_the_features_the_preview_does_and_draws_the_same(chrome, tmp_path):
    """One colour, no comb: the page's programs carry the features the preview's do (only the
    schema's whole specular exponent, fixed in them), and drawing with the general programs
    changes no pixel."""
    from furpipe.convert.run import ConvertOptions, convert
    from furpipe.fixtures.shapes import torus, write_obj
    from furpipe.preview.render import Renderer
    write_obj(torus(32, 16, name="ring"), tmp_path / "ring.obj")
    rep = convert(tmp_path / "ring.obj", tmp_path, ConvertOptions(set={"hairs": 2000, "resolution": 64, "shells": 8},
                                                                 fur_color=(0.7, 0.5, 0.3)))
    assert run("view", rep.asset, "--web", tmp_path / "web").returncode == 0
    ren = Renderer(rep.asset)
    want = sorted(ren.delegate.prims[0].features())
    ren.release()
    page = browser.Page(chrome, tmp_path / "web" / "index.html", SIZE)
    try:
        assert page.errors == []
        got = page.evaluate("window.FURPIPE_ASSET.prims[0].features")
        own, general = on_and_off(page, "specialize")
    finally:
        page.close()
    assert got == want == ["FUR_SPEC_EXPONENT=40"]
    assert np.abs(own.astype(int) - general.astype(int)).max() <= 1
    assert silhouette(own, background_display()).mean() > 0.05


def test_the_page_culls_the_clusters_the_preview_does(chrome, spot, tmp_path):
    """At a close-up and a view from above, the page keeps exactly the clusters gl.py keeps; a
    close-up culls some (off screen), and culling changes no pixel of the page's frame."""
    from furpipe.preview.render import Renderer
    views = [("--azimuth", "150", "--distance", "0.3"), ("--azimuth", "270", "--elevation", "60")]
    culled_any = False
    for k, view in enumerate(views):
        d = tmp_path / f"w{k}"
        assert run("view", spot, "--web", d, *view).returncode == 0
        page = browser.Page(chrome, d / "index.html", SIZE)
        try:
            kept = page.evaluate("furpipeViewer.clustersDrawn()")[0]
            cam = page.evaluate("furpipeViewer.state.camera")
            on, off = on_and_off(page, "cull")
        finally:
            page.close()
        ren = Renderer(spot)
        from furpipe.preview.camera import Camera
        c = Camera(np.array(cam["eye"]), np.array(cam["target"]), np.array(cam["up"]), cam["fov_y"], cam["near"], cam["far"])
        ren.draw(c, SIZE)
        p = ren.delegate.prims[0]
        assert kept == p.clusters_drawn, (view, kept, p.clusters_drawn)
        culled_any |= kept < len(p.clusters)
        ren.release()
        assert np.array_equal(on, off), view
    assert culled_any


def test_the_page_draws_the_levels_the_preview_does(chrome, spot, tmp_path):
    """With LOD, near to far: the page draws the level of detail, shell count and fin count the
    preview's delegate draws at each view, coarser levels as the camera backs away."""
    from furpipe.preview.camera import Camera
    from furpipe.preview.gl import RenderOptions
    from furpipe.preview.render import Renderer
    assert run("view", spot, "--web", tmp_path / "web").returncode == 0
    ren = Renderer(spot)
    p = ren.delegate.prims[0]
    assert len(p.levels) >= 1
    got, want = [], []
    page = browser.Page(chrome, tmp_path / "web" / "index.html", SIZE)
    try:
        for even in (True, False):          # shell counts that divide the layers, and any count
            for d in (0.5, 1.0, 2.0, 4.5, 16.0):   # 4.5: level 1 at 0.21 px, the fur 1.1 px
                cam = ren.default_camera(150.0, 15.0, distance=d)
                page.set(lod=True, lod_even=even, camera={"eye": cam.eye.tolist(), "target": cam.target.tolist(),
                                                          "near": cam.near, "far": cam.far})
                u = page.evaluate("furpipeViewer.uniforms()")[0]
                got.append((page.evaluate("furpipeViewer.levelsDrawn()")[0], page.evaluate("furpipeViewer.finsDrawn()")[0],
                            0 if u["subpixel"] else u["shell"]["u_shells"], u["subpixel"]))
                c = Camera(cam.eye, cam.target, cam.up, cam.fov_y, cam.near, cam.far)
                drawn = ren.draw(c, SIZE, RenderOptions(lod=True, lod_even=even))
                want.append((p.level_drawn, p.fins_drawn, drawn[p.path], p.subpixel))
        assert page.errors == []
    finally:
        page.close()
        ren.release()
    assert got == want, (got, want)
    assert [w[2] for w in want[:5]] != [w[2] for w in want[5:]]     # the page's lod_even switch took
    want = want[:5]
    assert want[0][0] == 0 and want[-2][0] >= 1          # the near view draws the mesh, the far one a level
    assert want[-1][3] and not want[-2][3]               # and the farthest, fur under a pixel, the skin alone
