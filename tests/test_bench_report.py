"""`furpipe bench` end to end on the smallest plan: every section, plot and default is written,
the numbers are finite, and the tables agree with what the report claims of them."""
from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import requires_gl

pytest.importorskip("matplotlib")


@pytest.mark.slow
@requires_gl
def test_report_has_every_section_and_finite_numbers(tmp_path):
    out = tmp_path / "bench"
    out.mkdir()
    (out / "keep.txt").write_text("a user's file")                 # nothing a user had is lost
    # its own process: the renders' memory stays out of this one (children of a big process
    # inherit its peak RSS on Linux, which other tests' limits would see)
    r = subprocess.run([sys.executable, "-c", "import sys; from pathlib import Path; from furpipe.bench.report "
                        "import TINY, run; run(Path(sys.argv[1]), quick=True, plan=TINY)", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    text = (out / "README.md").read_text()
    lines = text.splitlines()
    assert lines[0] == "# furpipe: speed against error" and lines[2].startswith("**Headline.**")
    for h in ("## Render", "## Level of detail", "## Hole filling", "## Geometry", "## xatlas options",
              "## Fur coordinates", "## Synthesis", "## Defaults"):
        assert h in text, h
    for png in ("render", "lod", "fill", "geometry", "xatlas", "furcoords", "synthesis", "strands", "default"):
        assert (out / f"{png}.png").stat().st_size > 1000, png
    assert (out / "keep.txt").read_text() == "a user's file"
    assert not re.search(r"\b(nan|inf)\b", text.lower())
    # the render table: 2 counts x fins on/off, plus the oblique-off rows at fins on
    rows = [ln for ln in lines if re.match(r"\| 256 \| \d+ \| (on|off) \| (on|off) \|", ln)]
    assert len(rows) == 2 * 2 + 2
    # errors against the strands are positive and below what an empty frame would score
    rmse = np.array([float(r.split("|")[6]) for r in rows])
    assert (rmse > 0).all() and (rmse < 1.0).all()
    # the LOD table has one row per camera step, and shells never exceed the asset's 16; a step
    # whose fur is under a pixel draws none (the skin takes its look), the others at least one
    lod = [ln for ln in lines if re.match(r"\| [0-2] \| [0-9.]+ \| 16 \| \d+ \|", ln)]
    assert len(lod) == 3
    for r in lod:
        px, n = float(r.split("|")[2]), int(r.split("|")[4])
        assert (n == 0) if px < 1.0 else (1 <= n <= 16), r
    # the fur coordinates table: both sizes for furpipe, the first for xatlas, evenness within bounds
    fur = [ln for ln in lines if ln.startswith("| fur coordinates |")]
    assert len(fur) == 2 and [ln for ln in lines if ln.startswith("| xatlas (whole mesh) |")]
    assert all(float(r.split("|")[9]) <= 1.5 for r in fur)
    defaults = text[text.index("## Defaults"):]
    for knob in ("- Shell count:", "- Tile resolution:", "- Fill radius:", "- LOD:"):
        assert knob in defaults, knob


@requires_gl
def test_fill_floor_ablations_compile_and_each_changes_only_its_term(tmp_path):
    """The bench's cost-share programs are built from the shipped ones: each pattern matches,
    each compiles, and each changes the frame (colour sourcing and specular are drawn)."""
    from furpipe.bench.fillfloor import ABLATIONS, ablated_sources, floor_sources
    from furpipe.convert.run import ConvertOptions, bundled_sample, convert
    from furpipe.preview.render import Renderer, headless_context
    # spot: a textured albedo, so where a hair takes its colour from shows
    rep = convert(bundled_sample(), tmp_path, ConvertOptions(name="t", set={"resolution": 64, "shells": 4}))
    ctx = headless_context()
    real = Renderer(rep.asset, ctx=ctx)
    cam = real.default_camera()
    ref = real.render(cam, (64, 64))
    for name in (*ABLATIONS, "floor"):
        r = Renderer(rep.asset, ctx=ctx, sources=floor_sources() if name == "floor" else ablated_sources(name))
        img = r.render(cam, (64, 64))
        assert np.isfinite(img).all() and np.abs(img - ref).max() > 1e-3, name
        r.release()
    real.release()


@requires_gl
def test_pass_order_bench_draws_the_product_order_as_the_renderer_does(tmp_path):
    from furpipe.bench.passes import ORDERS, draw
    from furpipe.convert.run import ConvertOptions, bundled_sample, convert
    from furpipe.preview.render import Renderer, over_background, read_rgba
    rep = convert(bundled_sample(), tmp_path, ConvertOptions(name="p", set={"resolution": 64, "shells": 4}))
    r = Renderer(rep.asset)
    cam, size = r.default_camera(150.0), (64, 64)
    want = r.render(cam, size)
    label, *product = ORDERS[0]
    assert "product" in label
    frames = {}
    for label, *order in ORDERS:
        draw(r, cam, size, *order)
        frames[label] = over_background(read_rgba(r.framebuffer(size)), (0.045, 0.05, 0.06))
    assert np.array_equal(frames[ORDERS[0][0]], want)
    assert np.abs(frames[ORDERS[1][0]] - want).max() > 1e-3       # the sketch's order draws another picture
    r.release()


def test_groom_table_compares_means_and_gives_the_per_seed_range():
    from furpipe.bench.groom import table
    rows = [{"case": "uncombed", "strands": [10, 12], "rmse": [0.10, 0.20], "dssim": [0.01, 0.02]},
            {"case": "combed", "strands": [10, 12], "rmse": [0.105, 0.24], "dssim": [0.01, 0.02]}]
    line = table(rows)[-1]
    assert "| combed | 11 | 0.1725 |" in line
    assert "+15.0% (+5.0 .. +20.0)" in line and "+0.0% (+0.0 .. +0.0)" in line   # (0.1725 / 0.15) - 1; per seed 5% and 20%


def test_groom_field_table_labels_each_variant_and_sums_its_rings():
    from furpipe.bench.groom import field_table
    rows = [{"rounds": None, "sets": 26, "singular": 171, "rings": np.array([1073, 269, 93]), "seconds": 6.1},
            {"rounds": 4, "sets": 26, "singular": 171, "rings": np.array([780, 27, 21]), "seconds": 8.7}]
    out = field_table(rows)
    assert out[0].startswith("Guide sets: 26;")
    assert out[-2] == "| flow and taper, no spread | 171 | 1073 | 269 | 93 | 6.1 |"
    assert out[-1] == "| spread, 4 reweighting rounds (the default) | 171 | 780 | 27 | 21 | 8.7 |"


def test_convert_bench_alternates_each_convert_with_its_load(monkeypatch):
    """bench.furcoords times a convert against its load in rounds that alternate, the order
    flipped each round; its table gives the median of the rounds' ratios, not the ratio of
    the medians."""
    from furpipe.bench import furcoords
    calls = []
    times = {"--convert": iter([6.0, 5.0, 9.0, 4.0, 5.5]), "--load": iter([2.0, 1.0, 3.0, 2.0, 1.1])}
    monkeypatch.setattr(furcoords, "child", lambda *a: calls.append(a[0]) or {"s": next(times[a[0]]), "peak_mb": 1.0})
    a, b, ratio = furcoords._paired_runs(("--convert", "m.obj"), ("--load", "m.obj"))
    assert calls == ["--convert", "--load", "--load", "--convert", "--convert", "--load", "--load", "--convert",
                     "--convert", "--load"]
    assert (a["s"], b["s"]) == (5.5, 2.0)              # the median convert, the median load
    assert ratio == 3.0                                 # 3, 5, 3, 2, 5: their median; 5.5 / 2.0 would say 2.75
    row = {"what": "torus: convert / load", "a": a["s"], "b": b["s"], "ratio": ratio, "peak_mb": 1.0, "target": "<= 3"}
    table = "\n".join(furcoords.tables({"rows": [], "slopes": {}}, [], [], [row]))
    assert "| torus: convert / load | 5.5 s | 2.0 s | 3.00 | 1 | <= 3 |" in table


def test_frame_bench_alternates_the_furpipes_and_divides_round_by_round(monkeypatch):
    """bench.frame alternates this furpipe and the baseline with the order flipped each round
    (bench.metrics.alternated), and its ratio is the median of the rounds' ratios per view."""
    from furpipe.bench import frame
    calls = []
    this = iter([{"35": 60.0, "150": 80.0}, {"35": 90.0, "150": 70.0}, {"35": 100.0, "150": 99.0}])
    base = iter([{"35": 100.0, "150": 100.0}, {"35": 40.0, "150": 50.0}, {"35": 50.0, "150": 90.0}])
    monkeypatch.setattr(frame, "_child", lambda frames, path: calls.append(path) or next(base if path else this))
    xs, ys = frame.rounds(7, 3, "/base")
    assert calls == [None, "/base", "/base", None, None, "/base"]
    out = frame.table(xs, ys)
    assert out[2] == "| this furpipe | 90.0 | 80.0 |" and out[3] == "| baseline | 50.0 | 90.0 |"
    # azimuth 35: 0.6, 2.25, 2.0 -> 2.00 (the medians' ratio would say 1.80); 150: 0.8, 1.4, 1.1 -> 1.10 (0.89)
    assert out[-1] == "this / baseline, the median of the rounds' ratios: azimuth 35 2.00x, azimuth 150 1.10x"
    calls.clear()
    this = iter([{"35": 1.0, "150": 2.0}] * 2)
    assert frame.table(*frame.rounds(7, 2, None)) == [
        "| furpipe | azimuth 35, ms | azimuth 150, ms |", "|---|---|---|", "| this furpipe | 1.0 | 2.0 |"]
    assert calls == [None, None]
