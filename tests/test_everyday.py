"""First run and everyday use: the demo walks the whole path, every refusal is one line with
exit 2, close-ups, texture roots, render views only where asked, welded st."""
from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import furpipe_cli, grid, requires_gl

from furpipe.convert.run import ConvertOptions, convert
from furpipe.fixtures.shapes import torus, write_obj

ROOT = Path(__file__).resolve().parents[1]
TINY = {"hairs": 400, "resolution": 32, "shells": 4, "fin_width": 32, "fin_height": 8}


def run(*args, cwd=None):
    return furpipe_cli(*args, cwd=cwd)


def one_clear_line(r, *words):
    """exit 2, one line on stderr naming the cause, no traceback, no 'internal error'."""
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert r.returncode == 2, r.stdout + r.stderr
    assert len(lines) == 1 and "Traceback" not in r.stderr and "internal error" not in r.stderr, r.stderr
    for w in words:
        assert w.lower() in lines[0].lower(), (w, lines[0])


@pytest.fixture(scope="module")
def ring(tmp_path_factory):
    d = tmp_path_factory.mktemp("ring")
    write_obj(torus(24, 12, name="ring"), d / "ring.obj")
    rep = convert(d / "ring.obj", d / "out", ConvertOptions(set=TINY, fur_color=(0.7, 0.5, 0.3)))
    return d, rep.asset


@pytest.mark.slow
@requires_gl
def test_demo_walks_the_whole_path(tmp_path):
    r = run("demo", "-o", tmp_path / "D")
    assert r.returncode == 0, r.stderr
    d = tmp_path / "D"
    assert (d / "spot" / "spot.usda").is_file() and (d / "spot_preview.png").stat().st_size > 10_000
    page = (d / "review.html").read_text()
    assert "furpipe validate" in page and "data:image/png;base64," in page and "closeup" in page
    assert "passes" in r.stdout and str(d / "review.html") in r.stdout
    viewer = d / "review_web" / "spot" / "index.html"
    assert 'href="review_web/spot/index.html"' in page and viewer.is_file() and str(viewer) in r.stdout
    assert run("validate", d / "spot").returncode == 0
    # the first look reads as fur: the demo's picture grows well past the bald skin's silhouette
    from furpipe.bench.metrics import silhouette_growth
    from furpipe.fixtures.demo import DEMO
    from furpipe.preview.gl import RenderOptions
    from furpipe.preview.render import Renderer
    rd = Renderer(d / "spot" / "spot.usda")
    shown = oiio_rgb(d / "spot_preview.png")
    assert np.abs(shown - DEMO.picture(rd)).max() <= 1.5 / 255      # the picture is the demo's look
    assert silhouette_growth(shown, DEMO.picture(rd, RenderOptions(fur=False))) >= 0.4
    rd.release()


def oiio_rgb(path: Path) -> np.ndarray:
    import OpenImageIO as oiio
    return oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)[..., :3]


def test_every_picture_in_docs_has_a_caption_saying_what_it_shows():
    pics = sorted(p.name for p in (ROOT / "docs" / "images").glob("*.png"))
    text = (ROOT / "docs" / "images" / "README.md").read_text()
    assert pics
    for name in pics:
        caption = [ln for ln in text.splitlines() if ln.startswith(f"**{name}**:")]
        assert len(caption) == 1, name
        assert ("Before" in caption[0] or "After" in caption[0]) and re.search(r"presets?\b[^`]*`\w+`", caption[0]), caption
    readme = (ROOT / "README.md").read_text()
    shown = [ln for ln in readme.splitlines() if ln.startswith("![")]
    assert shown and all("docs/images/" in ln for ln in shown)
    for ln in shown:
        assert (ROOT / ln.split("(", 1)[1].split(")", 1)[0]).is_file(), ln


@requires_gl
@pytest.mark.parametrize("name,cause", [("frames", "ending in"), ("out.bmpx", "ending in"), ("nodir/out.png", "does not exist")])
def test_preview_refuses_bad_output_names(tmp_path, ring, name, cause):
    one_clear_line(run("preview", ring[1], "-o", tmp_path / name), cause)
    assert list(tmp_path.iterdir()) == []


@requires_gl
def test_preview_time_range_of_one_frame_says_so(tmp_path, ring):
    one_clear_line(run("preview", ring[1], "-o", tmp_path / "a.gif", "--time", "0:0.5"), "single frame", "time codes")


@requires_gl
def test_distance_renders_a_nearer_view(tmp_path, ring, ctx):
    from furpipe.preview.render import Renderer
    r = Renderer(ring[1], ctx=ctx)
    far, near = r.default_camera(), r.default_camera(distance=0.5)
    np.testing.assert_allclose(np.linalg.norm(near.eye - near.target), 0.5 * np.linalg.norm(far.eye - far.target))
    cover = [float((r.render(c, (64, 64), background=None)[..., 3] > 0.5).mean()) for c in (far, near)]
    assert cover[1] > 2.5 * cover[0]                   # twice as near: about four times the area
    t = r.default_camera(target=str(next(iter(r.index.prims))), fov=20.0)
    assert t.fov_y == 20.0
    c = r.close_up()                                   # a few tiles fill the frame
    assert np.linalg.norm(c.eye - c.target) < 0.3 * np.linalg.norm(far.eye - far.target)
    assert (r.render(c, (64, 64), background=None)[..., 3] > 0.5).mean() > 0.9
    out = tmp_path / "near.png"
    assert run("preview", ring[1], "-o", out, "--distance", "0.5", "--target", "0 0 0", "--fov", "40",
               "--size", "64x64").returncode == 0 and out.is_file()
    one_clear_line(run("preview", ring[1], "-o", out, "--target", "/nothing/here"), "no such prim")
    one_clear_line(run("preview", ring[1], "-o", out, "--distance", "0"), "--distance")


@requires_gl
def test_validate_render_writes_views_only_where_asked(tmp_path, ring):
    r = run("validate", "--render", ring[1], cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert list(tmp_path.iterdir()) == []                             # nothing left in the current folder
    r = run("validate", "--render", ring[1], "--json", tmp_path / "r.json", cwd=tmp_path)
    images = json.loads((tmp_path / "r.json").read_text())["assets"][0]["images"]
    assert images and all(Path(p).is_file() and Path(p).parent.parent == tmp_path / "r_render" for p in images)
    assert any("closeup" in p for p in images)


def test_texture_root_refuses_textures_outside(tmp_path):
    import OpenImageIO as oiio
    d = tmp_path / "in"
    d.mkdir()
    write_obj(torus(12, 6), d / "t.obj")
    oiio.ImageBuf(oiio.ImageSpec(8, 8, 3, oiio.UINT8)).write(str(tmp_path / "x.png"))
    (d / "t.obj").write_text("mtllib t.mtl\nusemtl m\n" + (d / "t.obj").read_text())
    (d / "t.mtl").write_text("newmtl m\nmap_Kd ../x.png\n")
    one_clear_line(run("convert", d / "t.obj", "-o", tmp_path / "out", "--texture-root", d, "--set", "hairs=300"),
                   "x.png", "texture-root")
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []
    assert run("convert", d / "t.obj", "-o", tmp_path / "out", "--set", "hairs=300", "--set",
               "resolution=16").returncode == 0                       # local use: read from anywhere


def test_inspect_warns_that_convert_will_refuse_points_without_faces(tmp_path):
    (tmp_path / "p.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    r = run("inspect", tmp_path / "p.obj")
    assert r.returncode == 0 and "convert will refuse" in r.stderr
    info = json.loads(run("inspect", tmp_path / "p.obj", "--json").stdout)[0]
    assert info["faces"] == 0 and any("convert will refuse" in w for w in info["warnings"])
    one_clear_line(run("convert", tmp_path / "p.obj", "-o", tmp_path / "out"), "no faces")


def test_fur_length_is_one_rule(tmp_path, ring):
    for verb in (("convert", ring[0] / "ring.obj", "-o", tmp_path / "o"), ("preview", ring[1], "-o", tmp_path / "a.png")):
        for bad in ("0", "-1", "inf"):
            one_clear_line(run(*verb, "--fur-length", bad), "--fur-length", "> 0")


@pytest.mark.slow
def test_no_verb_reports_an_internal_error_on_bad_input(tmp_path, ring):
    """Every verb, given input that is wrong in the user's way, answers with one line and exit 2."""
    junk = tmp_path / "junk.usda"
    junk.write_text("#usda 1.0\n(\n  what is this\n")
    nofur = tmp_path / "plain.usda"
    nofur.write_text('#usda 1.0\ndef Mesh "m" { point3f[] points = [(0,0,0),(1,0,0),(0,1,0)]\n'
                     ' int[] faceVertexCounts = [3]\n int[] faceVertexIndices = [0,1,2] }\n')
    (tmp_path / "m.toml").write_text('[[asset]]\ninput = "x.obj"\ncolour = "red"\n')
    cases = [
        ("inspect", tmp_path / "missing.obj"),
        ("convert", junk, "-o", tmp_path / "o"),
        ("convert", ring[0] / "ring.obj", "-o", tmp_path / "o", "--gravity", "1 2"),
        ("convert", ring[0] / "ring.obj", "-o", tmp_path / "o", "--wind", "nan 0 0"),
        ("convert", ring[0] / "ring.obj", "-o", tmp_path / "o", "--fur-coords", "magic"),
        ("convert", ring[0] / "ring.obj", "-o", tmp_path / "o", "--density-map", tmp_path / "none.png"),
        ("furtex", "-o", tmp_path / "t", "--preset", "nope"),
        ("validate", tmp_path / "missing"),
        ("preview", junk, "-o", tmp_path / "a.png"),
        ("preview", nofur, "-o", tmp_path / "a.png"),
        ("preview", ring[1], "-o", tmp_path / "a.png", "--size", "4x4"),
        ("preview", ring[1], "-o", tmp_path / "a.png", "--time", "x"),
        ("view", tmp_path / "missing"),
        ("batch", "convert", tmp_path / "m.toml", "-o", tmp_path / "b"),
        ("batch", "validate", tmp_path / "missing", "-o", tmp_path / "b"),
    ]
    for c in cases:
        one_clear_line(run(*c))


def test_blender_style_face_varying_st_without_indices_is_welded(tmp_path):
    """Blender's USD export writes one st per face corner, no indices: a single island must still
    count as one chart, with no seam inside it."""
    from pxr import Usd, UsdGeom, Vt
    p, f, st = grid(6)
    stage = Usd.Stage.CreateNew(str(tmp_path / "b.usda"))
    UsdGeom.SetStageUpAxis(stage, "Z")
    m = UsdGeom.Mesh.Define(stage, "/b")
    m.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(p.astype(np.float32)))
    m.CreateFaceVertexCountsAttr([3] * len(f))
    m.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(f.reshape(-1).astype(np.int32)))
    pv = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", __import__("pxr").Sdf.ValueTypeNames.TexCoord2fArray, "faceVarying")
    pv.Set(Vt.Vec2fArray.FromNumpy(st[f.reshape(-1)].astype(np.float32)))       # per corner, unindexed
    stage.Save()
    info = json.loads(run("inspect", tmp_path / "b.usda", "--json").stdout)[0]
    assert info["uv"]["charts"] == 1 and info["uv"]["mirrored_charts"] == 0
    rep = convert(tmp_path / "b.usda", tmp_path / "out", ConvertOptions(set=TINY))
    uv = rep.meshes[0]["uv"]
    assert uv["charts"] == 1
    from furpipe.convert.furcoords import seams
    from furpipe.ingest import load
    from furpipe.convert.clean import clean
    c, _ = clean(load(tmp_path / "b.usda")[0])
    assert len(c.st) == len(p) and seams(c.points, c.faces, c.st_indices)[0] == 0
