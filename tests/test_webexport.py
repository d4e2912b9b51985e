"""The browser viewer's exporter without a browser: one shader body for both targets, the 8-bit
packing, refusals, and no NaN or Inf in any page it writes."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def run(*args):
    return subprocess.run([sys.executable, "-m", "furpipe", *map(str, args)], capture_output=True, text=True)


@pytest.fixture(scope="module")
def spot(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("web")
    r = run("convert", ROOT / "samples" / "spot" / "spot_triangulated.obj", "-o", tmp, "--name", "spot",
            "--set", "resolution=64", "--set", "shells=4")
    assert r.returncode == 0, r.stderr
    return tmp / "spot"


BAD = sorted(p.name for p in (ROOT / "samples" / "bad").iterdir() if p.is_dir())


def test_one_shader_body_for_both_targets():
    from furpipe.preview.programs import program_body, program_sources
    for name in ("skin", "shell", "fin", "strand"):
        gl, es = program_sources(f"{name}.glsl", "gl330"), program_sources(f"{name}.glsl", "es300")
        body = program_body(f"{name}.glsl")
        for src in (*gl, *es):
            assert src.endswith(body) and "#include" not in src
        assert gl[0].startswith("#version 330 core\n") and es[0].startswith("#version 300 es\n")
    with pytest.raises(ValueError, match="target"):
        program_sources("shell.glsl", "gles2")


def test_textures_pack_within_a_step_and_keep_their_range():
    from furpipe.preview.web import pack_textures
    rng = np.random.default_rng(3)
    shells = rng.uniform(-1, 1, (2, 8, 8, 8)).astype(np.float32)
    shells[..., 3] = np.abs(shells[..., 3])
    shells[..., 4:6] *= 0.3
    shells[..., 6:8] = np.abs(shells[..., 6:8])
    fins = np.abs(rng.uniform(0, 1, (4, 8, 7))).astype(np.float32)
    fins[..., 4] = -0.4
    albedo = rng.uniform(0, 1, (4, 4, 4)).astype(np.float32)
    albedo[0, 0, :3] = np.nan                            # never a NaN texel: it packs as 0
    out, src_range = pack_textures({"shells": shells, "fins": fins, "albedo": albedo})
    assert src_range == pytest.approx(0.4)
    dec = lambda a: a.astype(np.float64) / 255 * 2 - 1  # noqa: E731
    sa, sb = out["shell_a"][:, ::-1], out["shell_b"][:, ::-1]   # back to picture order
    assert np.abs(dec(sa[..., :3]) - shells[..., :3]).max() <= 1 / 255 + 1e-6
    assert np.abs(dec(sb[..., :2]) * src_range - shells[..., 4:6]).max() <= src_range / 255 + 1e-6
    assert np.abs(out["fin_b"][::-1][..., 0] / 255 * 2 - 1 - (-1.0)).max() <= 1 / 255
    assert (out["albedo"][::-1][0, 0, :3] == 0).all()
    srgb = out["albedo"][::-1][..., :3].astype(np.float64) / 255
    lin = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    assert np.abs(lin[1:] - albedo[1:, :, :3]).max() < 0.01


def test_web_refuses_bad_input_and_keeps_other_files(tmp_path, spot):
    r = run("view", tmp_path / "nothing.usda", "--web", tmp_path / "w")
    assert r.returncode == 2 and "Traceback" not in r.stderr and "nothing.usda" in r.stderr
    assert not (tmp_path / "w").exists()
    (tmp_path / "file").write_text("x")
    r = run("view", spot, "--web", tmp_path / "file")
    assert r.returncode == 2 and "not a folder" in r.stderr
    (tmp_path / "w").mkdir()
    (tmp_path / "w" / "notes.txt").write_text("mine")
    r = run("view", spot, "--web", tmp_path / "w")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "w" / "notes.txt").read_text() == "mine"
    meta = json.loads(re.search(r"window.FURPIPE_ASSET = (.*?);\n", (tmp_path / "w" / "asset.js").read_text()).group(1))
    # the general programs, and each prim's own (only the features it uses: spot has a texture,
    # and the schema's whole specular exponent)
    own = meta["prims"][0]["programs"]
    assert set(meta["programs"]) == {"skin", "shell", "fin", "display", *own.values()}
    assert own["shell"] == "shell+FUR_ALBEDO_MAP+FUR_SPEC_EXPONENT=40+FUR_ST_JACOBIAN" and \
        meta["prims"][0]["features"] == ["FUR_ALBEDO_MAP", "FUR_SPEC_EXPONENT=40", "FUR_ST_JACOBIAN"]
    assert "http" not in (tmp_path / "w" / "index.html").read_text().replace("http-equiv", "")


@pytest.mark.parametrize("name", BAD)
def test_every_bad_sample_is_drawn_finite_or_refused_in_one_line(name, tmp_path):
    """No NaN or Inf leaves the exporter (a flagged value draws as its fallback), and what the
    renderers cannot draw (fins past the mesh, no finTiling, NaN fin st) is one InputError."""
    from furpipe.errors import InputError
    from furpipe.preview.web import write_web_viewer
    try:
        page = write_web_viewer(ROOT / "samples" / "bad" / name, tmp_path / "w")
    except InputError as e:
        assert str(e) and "\n" not in str(e)
        assert not (tmp_path / "w").exists()
        return
    text = (page.parent / "asset.js").read_text().split("\n")[0]
    assert text.startswith("window.FURPIPE_ASSET = ")
    json.loads(text[len("window.FURPIPE_ASSET = "):-1], parse_constant=lambda c: pytest.fail(f"{name}: {c} in the page"))


def test_an_asset_too_big_for_a_page_is_refused_before_anything_is_written(spot, tmp_path):
    from furpipe.errors import InputError
    from furpipe.preview.web import WebParams, write_web_viewer
    with pytest.raises(InputError, match="too big for the browser viewer"):
        write_web_viewer(spot, tmp_path / "w", params=WebParams(max_bytes=1 << 20))
    assert not (tmp_path / "w").exists()
    assert write_web_viewer(spot, tmp_path / "w").is_file()
