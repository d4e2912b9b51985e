"""The preview renderer: real OpenGL (Mesa llvmpipe over EGL), golden images, properties, contract."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import furpipe_cli, grid, requires_gl

from furpipe.convert.run import ConvertOptions, convert
from furpipe.mesh.data import MeshData
from furpipe.fixtures.shapes import torus, write_obj

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "tests" / "ref"
SMALL = {"hairs": 4000, "resolution": 64, "shells": 8, "fin_width": 64, "fin_height": 16}


pytestmark = requires_gl


@pytest.fixture(scope="module")
def assets(tmp_path_factory):
    out = tmp_path_factory.mktemp("assets")
    t = torus(32, 16, name="torus")
    write_obj(t, out / "torus.obj")
    for suffix, coords in (("", "auto"), ("_v1", "st")):     # v1: the fur on the albedo st
        convert(out / "torus.obj", out, ConvertOptions(name="torus" + suffix, preset="long", set=SMALL,
                                                       fur_color=(0.7, 0.5, 0.3), fur_coords=coords))
        convert(ROOT / "samples" / "spot" / "spot_triangulated.obj", out,
                ConvertOptions(name="spot" + suffix, preset="long", set=dict(SMALL, resolution=128),
                               fur_coords=coords))
    return out


def renderer(ctx, asset):
    from furpipe.preview.render import Renderer
    return Renderer(asset, ctx=ctx)


def compare_ref(name: str, img: np.ndarray):
    """OIIO testsuite thresholds: fail if more than 2% of values differ by more than 0.004, or
    any by more than 0.012 (a one-level difference of 8-bit values is 0.0039)."""
    import OpenImageIO as oiio

    from furpipe.preview.render import write_png
    ref = REF / f"{name}.png"
    if os.environ.get("FURPIPE_UPDATE_REFS"):
        write_png(ref, img)
    assert ref.is_file(), f"missing {ref}: run once with FURPIPE_UPDATE_REFS=1 and commit it"
    want = oiio.ImageBuf(str(ref)).get_pixels(oiio.FLOAT)[..., :3]
    got = (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8) / 255.0
    d = np.abs(got - want)
    assert (d > 0.004).mean() <= 0.02, f"{name}: {(d > 0.004).mean():.2%} of values differ by > 0.004"
    assert d.max() <= 0.012 + 1e-6, f"{name}: a value differs by {d.max():.4f} (> 0.012)"


@pytest.mark.parametrize("name,az,ref", [("torus_v1", 20.0, "torus_az20"), ("spot_v1", 150.0, "spot_az150"),
                                         ("torus", 20.0, "torus_furst_az20"), ("spot", 150.0, "spot_furst_az150")])
def test_golden_images(ctx, assets, name, az, ref):
    """v1 assets (the fur on st) render exactly as before fur:st existed; assets with their own
    fur coordinates have references of their own."""
    from furpipe.preview.render import display_transform
    r = renderer(ctx, assets / name)
    img = r.render(r.default_camera(azimuth=az, elevation=20.0), (192, 192))
    compare_ref(ref, display_transform(img))


def test_properties_fur_beyond_skin_no_nan_fins_at_silhouettes(ctx, assets):
    from furpipe.preview.gl import RenderOptions
    r = renderer(ctx, assets / "spot")
    cam = r.default_camera(azimuth=90.0)
    full = r.render(cam, (200, 200), background=None)
    skin = r.render(cam, (200, 200), RenderOptions(fur=False), background=None)
    nofin = r.render(cam, (200, 200), RenderOptions(fins=False), background=None)
    assert np.isfinite(full).all() and ctx.error == "GL_NO_ERROR"
    outside = skin[..., 3] < 0.5
    assert (full[..., 3][outside] > 0.05).sum() > 100            # fur stands out of the silhouette
    gain = np.clip(full[..., 3] - nofin[..., 3], 0, None)[outside]
    assert gain.sum() > 1.0                                       # fins add coverage there
    inside = skin[..., 3] > 0.5
    assert np.abs(full[..., 3] - nofin[..., 3])[inside].mean() < 0.02  # fins fade out facing the viewer
    assert r.last_drawn and set(r.last_drawn.values()) == {8}


def test_each_hair_keeps_its_root_colour():
    """CPU mirror of the shell shader's lookup: albedo st = st + src / tiling is one point per hair."""
    from furpipe.furtex import HairParams, synthesize
    tex = synthesize(HairParams(hairs=1500, resolution=64, shells=8, slant=45.0, curl_radius=0.01, curl_turns=1.0))
    tiling = 3.0
    R = 64
    i, j = np.meshgrid(np.arange(R), np.arange(R), indexing="ij")
    tile_st = np.stack([(j + 0.5) / R, 1 - (i + 0.5) / R], -1)
    lookups = {}
    for k in range(8):
        lay = tex.raw_shells[k]
        cov = lay[..., 7] > 0
        st = tile_st[cov] / tiling                       # a surface point in the first tile
        alb = st + lay[..., 4:6][cov] / tiling           # the shader's albedo coordinate
        hair = np.rint((1 - lay[..., 6][cov]) * (1500 - 1)).astype(int)
        for h, a in zip(hair[:200], alb[:200]):          # a sample of hairs per layer
            lookups.setdefault(h, []).append(a)
    spread = [np.ptp(np.mod(np.array(v) * tiling + 0.5, 1.0), axis=0).max() for v in lookups.values() if len(v) > 1]
    assert len(spread) > 50 and max(spread) < 1.0 / R      # within a texel of the tile: one colour


@pytest.fixture(scope="module")
def plane(tmp_path_factory):
    import OpenImageIO as oiio
    out = tmp_path_factory.mktemp("plane")
    p, f, st = grid(24)
    write_obj(MeshData(p, f, st, f, name="plane", up_axis="Z"), out / "plane.obj")
    d = np.ones((64, 64, 1), np.float32)
    d[:, :32] = 0.0                                      # left half of the picture (s < 0.5) bald
    buf = oiio.ImageBuf(oiio.ImageSpec(64, 64, 1, oiio.FLOAT))
    buf.set_pixels(oiio.ROI(), d)
    buf.write(str(out / "density.exr"))
    convert(out / "plane.obj", out, ConvertOptions(set=dict(SMALL, hairs=3000, root_radius=0.006),
                                                  density_map=str(out / "density.exr"), up_axis="Z",
                                                  fur_color=(0.8, 0.8, 0.8), tile_size=0.25))
    return out / "plane"


def test_density_zero_is_bald_and_half_halves_the_hairs(ctx, plane):
    from furpipe.preview.camera import Camera
    from furpipe.preview.gl import RenderOptions
    r = renderer(ctx, plane)
    cam = Camera(np.array([0.5, 0.5, 2.0]), np.array([0.5, 0.5, 0.0]), np.array([0.0, 1.0, 0.0]), 30.0, 0.1, 10)
    one = RenderOptions(shells=1, fins=False)
    skin = r.render(cam, (128, 128), RenderOptions(fur=False), background=None)
    full = r.render(cam, (128, 128), one, background=None)
    fur = np.abs(full[..., :3] - skin[..., :3]).sum(-1) > 0.01
    left, right = fur[24:104, 24:60], fur[24:104, 68:104]
    assert left.mean() < 0.002 and right.mean() > 0.15
    prim = [p for p in r.stage.Traverse() if p.GetTypeName() == "Mesh" and "/FurFallback" not in str(p.GetPath())][0]
    prim.GetAttribute("fur:density").Set(0.5)             # a uniform: re-synced by its dirty bit
    half = r.render(cam, (128, 128), one, background=None)
    fur_h = np.abs(half[..., :3] - skin[..., :3]).sum(-1) > 0.01
    ratio = fur_h[24:104, 68:104].mean() / right.mean()
    assert 0.3 < ratio < 0.7, ratio


def test_zero_values_are_values_in_the_renderer(ctx, plane):
    """fur:density = 0 draws no fur; fur:windFrequency = 0 freezes the gusts (neither is taken
    for its fallback, 1)."""
    from pxr import Gf

    from furpipe import furapi as fa
    from furpipe.preview.camera import Camera
    from furpipe.preview.gl import RenderOptions
    r = renderer(ctx, plane)
    cam = Camera(np.array([0.5, 0.5, 2.0]), np.array([0.5, 0.5, 0.0]), np.array([0.0, 1.0, 0.0]), 30.0, 0.1, 10)
    opts = RenderOptions(shells=4)
    skin = r.render(cam, (96, 96), RenderOptions(fur=False), background=None)
    prim = [p for p in r.stage.Traverse() if p.GetTypeName() == "Mesh" and "/FurFallback" not in str(p.GetPath())][0]
    prim.GetAttribute(fa.WIND).Set(Gf.Vec3f(1.2, 0.0, 0.0))
    prim.GetAttribute(fa.WIND_GUSTINESS).Set(1.0)

    def at(tc):
        r.set_time(tc)
        return r.render(cam, (96, 96), opts, background=None)
    assert np.abs(at(0.0) - at(9.0)).max() > 0.05            # frequency 1: the gusts move the fur
    prim.GetAttribute(fa.WIND_FREQUENCY).Set(0.0)
    np.testing.assert_array_equal(at(0.0), at(9.0))           # frequency 0: still in time
    fur = lambda img: (np.abs(img[..., :3] - skin[..., :3]).sum(-1) > 0.01)[16:80, 52:80].mean()  # noqa: E731
    assert fur(at(0.0)) > 0.15                                # ... with fur drawn (right half: density 1)
    prim.GetAttribute(fa.DENSITY).Set(0.0)
    assert fur(at(0.0)) < 0.003                               # bald: only the last hair of a tile may pass
    assert r.index.prims[str(prim.GetPath())].params.density == 0.0


def test_far_from_origin_renders_like_near(ctx, tmp_path):
    from furpipe.preview.camera import frame_bounds
    t = torus(24, 12, name="t")
    write_obj(t, tmp_path / "near.obj")
    write_obj(t.with_(points=t.points + 1e6), tmp_path / "far.obj")
    imgs = []
    for nm, off in (("near", 0.0), ("far", 1e6)):
        convert(tmp_path / f"{nm}.obj", tmp_path, ConvertOptions(set=SMALL, fur_color=(0.6, 0.5, 0.4)))
        r = renderer(ctx, tmp_path / nm)
        lo, hi = t.points.min(0) + off, t.points.max(0) + off
        imgs.append(r.render(frame_bounds(lo, hi, "Z"), (96, 96)))
    assert np.abs(imgs[0] - imgs[1]).mean() < 0.01


def test_dirty_bits_contract_with_the_null_delegate(tmp_path):
    from pxr import Gf, Sdf, Usd

    from furpipe.preview.index import RenderIndex
    from furpipe.preview.null import NullRenderDelegate
    from furpipe.preview.scene import UsdSceneDelegate
    shutil.copytree(ROOT / "samples" / "good" / "torus", tmp_path / "torus")
    stage = Usd.Stage.Open(str(tmp_path / "torus" / "torus.usda"))
    scene = UsdSceneDelegate(stage)
    d = NullRenderDelegate()
    index = RenderIndex(scene, d)
    index.sync()
    first = {w for _, w, _ in d.log}
    assert {"upload_topology", "upload_points", "upload_fins", "upload_fin_points", "upload_textures",
            "set_params", "set_transform", "commit_resources"} <= first
    mesh = stage.GetPrimAtPath(scene.fur_meshes()[0])

    def step(change):
        d.log.clear()
        change()
        index.sync()
        return [w for _, w, _ in d.log if w != "commit_resources"]

    assert step(lambda: mesh.GetAttribute("fur:length").Set(0.5)) == ["set_params"]
    pts = mesh.GetAttribute("points").Get()
    moved = [Gf.Vec3f(p[0], p[1], p[2] * 1.1) for p in pts]
    assert step(lambda: mesh.GetAttribute("points").Set(moved)) == ["upload_points", "upload_fin_points", "upload_levels"]
    # the delegate reads the mesh once per sync and forgets it at a notice: the moved points, not the cached
    np.testing.assert_array_equal(next(iter(index.prims.values())).points, np.array(moved, np.float64))
    assert step(lambda: mesh.GetAttribute("xformOpOrder").Set(["xformOp:translate"]) or
                mesh.CreateAttribute("xformOp:translate", Sdf.ValueTypeNames.Double3).Set((1, 2, 3))) \
        .count("set_transform") >= 1
    assert step(lambda: None) == []                          # nothing changed: nothing synced
    assert "upload_textures" in step(lambda: mesh.GetAttribute("fur:albedoTexture").Set(Sdf.AssetPath("./textures/albedo.exr")))


def test_fur_length_is_a_uniform_in_the_gl_delegate(ctx, assets):
    r = renderer(ctx, assets / "torus")
    prim = next(iter(r.index.prims.values()))
    ids = {k: b.glo for k, b in prim.buf.items()}
    cam = r.default_camera()
    a = r.render(cam, (96, 96))
    stage_prim = r.stage.GetPrimAtPath(prim.path)
    stage_prim.GetAttribute("fur:length").Set(prim.params.length * 3)
    b = r.render(cam, (96, 96))
    assert {k: bb.glo for k, bb in prim.buf.items()} == ids        # no buffer replaced
    assert np.abs(a - b).mean() > 1e-3                              # and the fur grew


def test_fins_write_no_depth_shells_do_and_fins_show(ctx, assets):
    """Fins are blended with depth writes off, then the shells with depth writes on: the depth
    after a frame is the same with fins or without, nearer than the bald skin's where the shells
    drew, and the fins add coverage at the silhouette (a depth mask that did not take once hid
    every fin behind the shells: they added nothing)."""
    from furpipe.preview.gl import RenderOptions
    r = renderer(ctx, assets / "spot")
    cam, size = r.default_camera(150.0, 20.0), (128, 128)

    def depth(opts):
        r.draw(cam, size, opts)
        return np.frombuffer(r.framebuffer(size).depth_attachment.read(), np.float32).copy()
    fur, no_fins, bald = depth(RenderOptions()), depth(RenderOptions(fins=False)), depth(RenderOptions(fur=False))
    assert np.array_equal(fur, no_fins)
    assert (fur <= bald).all() and (fur < bald).mean() > 0.05
    full, bare = r.render(cam, size), r.render(cam, size, RenderOptions(fins=False))
    gain = full[..., 3] - bare[..., 3]
    assert gain.max() > 0.2 and (gain > 0.02).sum() > 50          # fins add coverage at the silhouette


def test_preview_cli_png_and_turntable(tmp_path, assets):
    r = furpipe_cli("preview", assets / "torus", "-o", tmp_path / "t.png", "--size", "64x48", "--shells", "4")
    assert r.returncode == 0, r.stderr
    import OpenImageIO as oiio
    spec = oiio.ImageInput.open(str(tmp_path / "t.png")).spec()
    assert (spec.width, spec.height) == (64, 48)
    r = furpipe_cli("preview", assets / "torus", "-o", tmp_path / "t.gif", "--size", "48x48", "--turntable", "3")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "t.gif").is_file() or len(list(tmp_path.glob("t_*.png"))) == 3
    bad = furpipe_cli("preview", assets / "torus", "-o", tmp_path / "x.png", "--size", "big")
    assert bad.returncode == 2 and "--size" in bad.stderr


def test_view_without_display_says_so(assets):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([sys.executable, "-m", "furpipe", "view", str(assets / "torus")], capture_output=True,
                       text=True, env=env)
    assert r.returncode == 2 and "display" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run not installed")
def test_view_in_a_real_window(assets):
    code = (f"from furpipe.preview.window import run_window; "
            f"print('frames', run_window({str(assets / 'torus')!r}, (160, 120), max_frames=3))")
    r = subprocess.run(["xvfb-run", "-a", sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "frames 3" in r.stdout


def test_validate_render_adds_checks_and_views(tmp_path, assets):
    import json
    r = subprocess.run([sys.executable, "-m", "furpipe", "validate", "--render", "--render-dir", str(tmp_path / "views"),
                        "--json", str(tmp_path / "r.json"), "--junit", str(tmp_path / "r.xml"), str(assets / "spot")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    data = json.loads((tmp_path / "r.json").read_text())["assets"][0]
    assert "furpipe:RenderFurBeyondSkin" in data["rules"] and data["findings"] == []
    assert all(Path(p).is_file() for p in data["images"]) and len(data["images"]) == 5     # 3 views, a close-up, the sheet
    assert "furpipe:RenderFinite" in (tmp_path / "r.xml").read_text()


def test_render_check_finds_missing_fur(tmp_path, assets, ctx):
    from furpipe.validate.run import validate_asset
    shutil.copytree(assets / "torus", tmp_path / "torus")
    from pxr import Sdf
    layer = Sdf.Layer.FindOrOpen(str(tmp_path / "torus" / "fur.usda"))
    prim = layer.rootPrims[0].nameChildren[0]
    Sdf.AttributeSpec(prim, "fur:density", Sdf.ValueTypeNames.Float).default = 0.0   # bald everywhere
    layer.Save()
    rep = validate_asset(tmp_path / "torus", render_dir=tmp_path / "v")
    assert "furpipe:RenderFurBeyondSkin" in {f.rule for f in rep.findings}


def test_unusable_fins_are_refused_in_one_line(tmp_path):
    """Fin arrays the renderer cannot draw (past the mesh, no finTiling, of the wrong length)."""
    for name, cause in (("fin_past_last_point", "finEdges"), ("missing_fin_tiling", "finTiling"), ("short_dudv", "entries")):
        r = subprocess.run([sys.executable, "-m", "furpipe", "preview", str(ROOT / "samples" / "bad" / name),
                            "-o", str(tmp_path / "x.png")], capture_output=True, text=True)
        assert r.returncode == 2 and cause in r.stderr and "Traceback" not in r.stderr, r.stderr
        assert not (tmp_path / "x.png").exists()


def test_the_window_uses_the_shared_controls():
    """furpipe view's handlers are furpipe.preview.controls (the page's are checked against the
    same functions in test_webview): drag up tips the model's top towards you, a notch away
    from you comes nearer, zoom stops short of the target, Up lengthens the fur."""
    import glfw

    from furpipe.preview.camera import frame_bounds
    from furpipe.preview.controls import CONTROLS, drag, zoom
    from furpipe.preview.window import Viewer
    first = frame_bounds(np.zeros(3) - 1, np.ones(3), "Y")
    v = Viewer.__new__(Viewer)                  # the handlers alone: no window is opened
    v.glfw, v.camera, v.first, v.length, v.drag = glfw, first, first, 0.02, (100.0, 100.0)
    v.on_move(None, 130.0, 80.0)
    np.testing.assert_array_equal(v.camera.eye, drag(first, 30, -20).eye)
    assert v.camera.eye[1] < first.eye[1]                       # dragged up: seen from lower down
    v.on_scroll(None, 0.0, 1.0)
    np.testing.assert_array_equal(v.camera.eye, zoom(drag(first, 30, -20), first, 1).eye)
    for _ in range(200):
        v.on_scroll(None, 0.0, 5.0)
    d, d0 = (np.linalg.norm(c.eye - c.target) for c in (v.camera, first))
    assert d == pytest.approx(CONTROLS.min_zoom * d0) and 0 < v.camera.near < first.near
    v.on_key(None, glfw.KEY_UP, 0, glfw.PRESS, 0)
    assert v.length == pytest.approx(0.02 * CONTROLS.length_step)


def test_programs_carry_only_what_the_asset_uses_and_draw_the_same(ctx, assets, tmp_path):
    """A torus of one colour: programs with no albedo fetch and no colour-sourcing offsets (their
    samplers compiled out), bending nothing; spot: the albedo map and the Jacobian. A comb and a
    length map add their features. A whole specular exponent (the schema's 40) is fixed in the
    program (no pow, no uniform); one that is not (37.5) is read as the uniform. Each draws
    what the general programs draw."""
    from furpipe.preview.gl import RenderOptions
    from furpipe.preview.programs import ALL
    spec = "FUR_SPEC_EXPONENT=40"
    cases = {"torus": [spec], "spot": ["FUR_ALBEDO_MAP", "FUR_ST_JACOBIAN", spec],
             "torus_v1": [spec], "spot_v1": ["FUR_ALBEDO_MAP", spec]}
    rep = convert(assets / "torus.obj", tmp_path, ConvertOptions(name="combed", set=SMALL, fur_color=(0.7, 0.5, 0.3),
                                                                comb=(0.0, 0.0, -1.0)))
    glossy = convert(assets / "torus.obj", tmp_path, ConvertOptions(name="glossy", set=SMALL, fur_color=(0.7, 0.5, 0.3),
                                                                   specular_exponent=37.5))
    for name, want in [*cases.items(), ("combed", ["FUR_BEND", spec]), ("glossy", [])]:
        r = renderer(ctx, {"combed": rep.asset, "glossy": glossy.asset}.get(name, assets / name / f"{name}.usda"))
        p = next(iter(r.index.prims.values()))
        assert sorted(p.features()) == sorted(want), name
        cam = r.default_camera(35.0)
        own = r.render(cam, (128, 128))
        general = r.render(cam, (128, 128), RenderOptions(specialize=False))
        assert np.abs(own - general).max() < 2e-5 and own[..., 3].mean() > 0.05, name
        shell = r.delegate.program("shell", p.features())
        assert ("u_albedo" in shell) == ("FUR_ALBEDO_MAP" in want), name
        assert ("u_shell_b" in shell) == ("FUR_ALBEDO_MAP" in want), name     # no sourcing, no thinning
        assert ("u_gravity" in shell) == ("FUR_BEND" in want), name
        assert ("u_spec_exp" in shell) == (spec not in want), name
        assert all(k in r.delegate.program("shell", ALL) for k in ("u_albedo", "u_shell_b", "u_gravity", "u_spec_exp"))
        r.release()


def test_value_features_are_checked():
    """A value feature names a known number within its range; anything else is refused."""
    from furpipe.preview.programs import program_key, program_sources, spec_exponent_feature
    assert [spec_exponent_feature(e) for e in (40, 40.0, 1, 255, 256, 0.5, 37.5, 0, -3, float("inf"), float("nan"))] \
        == ["FUR_SPEC_EXPONENT=40", "FUR_SPEC_EXPONENT=40", "FUR_SPEC_EXPONENT=1", "FUR_SPEC_EXPONENT=255"] + [None] * 7
    vs, fs = program_sources("shell.glsl", features=frozenset({"FUR_SPEC_EXPONENT=40"}))
    assert "#define FUR_SPEC_EXPONENT 40\n" in fs and "#define FUR_SPEC_EXPONENT 40\n" in vs
    assert program_key("shell", frozenset({"FUR_SPEC_EXPONENT=40"})) == "shell+FUR_SPEC_EXPONENT=40"
    for bad in ("FUR_SPEC_EXPONENT=0", "FUR_SPEC_EXPONENT=256", "FUR_SPEC_EXPONENT=4x", "FUR_SPEC_EXPONENT",
                "FUR_ALBEDO_MAP=1", "FUR_OTHER=3", "FUR_SPEC_EXPONENT=040"):
        with pytest.raises(ValueError, match="unknown shader features"):
            program_sources("shell.glsl", features=frozenset({bad}))


def test_fur_under_a_pixel_is_the_skin_with_the_furs_mean_look(ctx, assets):
    """With LOD, far enough that the fur projects under a pixel: no shell and no fin is drawn,
    and the picture is nearer the full fur's than the bald skin's."""
    from furpipe.preview.gl import RenderOptions
    r = renderer(ctx, assets / "spot" / "spot.usda")
    p = next(iter(r.index.prims.values()))
    cam = r.default_camera(150.0, distance=16.0)
    assert r.delegate.projected_fur_pixels(p, cam, (128, 128), RenderOptions(lod=True)) < 1.0
    full = r.render(cam, (128, 128))
    bald = r.render(cam, (128, 128), RenderOptions(fur=False))
    far = r.render(cam, (128, 128), RenderOptions(lod=True))
    assert p.subpixel and r.last_drawn[p.path] == 0 and p.fins_drawn == 0
    assert np.isfinite(far).all()
    d_far, d_bald = np.abs(far - full)[..., :3].mean(), np.abs(bald - full)[..., :3].mean()
    assert d_far < d_bald, (d_far, d_bald)
    near = r.render(r.default_camera(150.0), (128, 128), RenderOptions(lod=True))
    assert not p.subpixel and r.last_drawn[p.path] > 0 and near[..., 3].mean() > 0.05
    r.release()
