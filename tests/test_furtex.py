"""Fur texture synthesis: real properties of the generated tile."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from conftest import furpipe_cli

from furpipe.errors import InputError
from furpipe.furtex import FIN_CHANNELS, SHELL_CHANNELS, HairParams, preset, synthesize
from furpipe.bench.fill import fill_pushpull, mip_direction_error
from furpipe.furtex.fill import fill_holes, mip_chain
from furpipe.furtex.hairs import generate, wrap_delta
from furpipe.asset import read_image
from furpipe.furtex.io import write_fins, write_shells
from furpipe.furtex.raster import fin_texture, shell_layers

C = {c: i for i, c in enumerate(SHELL_CHANNELS)}
F = {c: i for i, c in enumerate(FIN_CHANNELS)}
SMALL = dict(hairs=3000, resolution=128, shells=8, fin_width=128, fin_height=32)


@pytest.fixture(scope="module")
def curly():
    return synthesize(preset("curly", dict(SMALL, slant=20.0)))


def hair_of(tex, thinning):
    n = tex.params.hairs
    return np.rint((1.0 - thinning) * (n - 1)).astype(np.int64)


def test_covered_area_falls_with_height(curly):
    cov = curly.raw_shells[..., C["coverage"]].mean(axis=(1, 2))
    assert cov[0] > 0.2 and (np.diff(cov) <= 1e-3).all() and cov[-1] < cov[0] / 2


def test_directions_are_unit_on_covered_pixels(curly):
    for img in (curly.raw_shells, curly.shells):
        cov = img[..., C["coverage"]] > 0
        d = img[..., :3][cov]
        np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, atol=1e-5)
    fc = curly.raw_fins[..., F["coverage"]] > 0
    np.testing.assert_allclose(np.linalg.norm(curly.raw_fins[..., :3][fc], axis=-1), 1.0, atol=1e-5)


def test_src_leads_to_the_root_of_the_same_hair(curly):
    R = curly.params.resolution
    i, j = np.meshgrid(np.arange(R), np.arange(R), indexing="ij")
    st = np.stack([(j + 0.5) / R, 1 - (i + 0.5) / R], -1)
    for k in range(curly.params.shells):
        lay = curly.raw_shells[k]
        cov = lay[..., C["coverage"]] > 0
        lands = np.mod(st[cov] + lay[..., 4:6][cov], 1.0)
        idx = hair_of(curly, lay[..., C["thinning"]][cov])
        err = np.abs(wrap_delta(lands - curly.hairs.root[idx]))
        assert err.max() < 0.5 / R
    # and in layer 0 a straight hair covers the pixel its root is in
    straight = synthesize(HairParams(**SMALL, slant_spread=0.0))
    lay = straight.raw_shells[0]
    root = straight.hairs.root
    rj = np.floor(root[:, 0] * R).astype(int)
    ri = np.floor((1 - root[:, 1]) * R).astype(int)
    own = hair_of(straight, lay[ri, rj, C["thinning"]]) == np.arange(len(root))
    covered = lay[ri, rj, C["coverage"]] > 0
    assert covered.all() and own.mean() > 0.8   # the rest are overlapped by a later hair


def test_thinning_orders_generation(curly):
    t = curly.hairs.thinning
    assert t[0] == 1.0 and t[-1] == 0.0 and (np.diff(t) < 0).all()
    lay = curly.raw_shells[0]
    cov = lay[..., C["coverage"]] > 0
    th = lay[..., C["thinning"]][cov]
    assert th.min() >= 0 and th.max() <= 1
    np.testing.assert_allclose(th, t[hair_of(curly, th)], atol=1e-6)


def test_overlap_rule_last_generated_wins():
    p = HairParams(hairs=2, resolution=32, shells=1, root_radius=0.05, slant_spread=0.0,
                   length_min=1.0, fin_width=32, fin_height=8)
    h = generate(p)
    h = dataclasses.replace(h, root=np.array([[0.5, 0.5], [0.52, 0.5]]))
    lay = shell_layers(h)[0]
    both = lay[16, 16]
    assert both[C["coverage"]] == 1 and both[C["thinning"]] == 0.0   # hair 1 (generated last)


def test_fin_density_agrees_with_shells():
    tex = synthesize(HairParams(hairs=6000, resolution=256, shells=8, fin_width=256, fin_height=64,
                                fin_slab=0.03, tip_taper=0.0, slant_spread=0.0))
    p = tex.params
    r_s = (p.root_radius * p.resolution + 0.5) / p.resolution      # footprint incl. the AA ramp
    r_f = (p.root_radius * p.fin_width + 0.5) / p.fin_width
    for k in (1, 3, 5):
        z = (k + 1) / p.shells
        c = tex.raw_shells[k, ..., C["coverage"]].mean()
        row = int(round((1 - z) * p.fin_height - 0.5))
        f = tex.raw_fins[row, :, F["coverage"]].mean()
        lam_shell = -np.log(1 - c) / (np.pi * r_s ** 2)        # hairs per tile area, Poisson
        lam_fin = -np.log(1 - f) / (p.fin_slab * 2 * r_f)
        assert abs(lam_fin / lam_shell - 1) < 0.25, (k, lam_shell, lam_fin)


def test_tile_is_seamless():
    """Moving every root by half a tile moves the picture by half a tile, edges included."""
    p = HairParams(**SMALL, slant=30.0, curl_radius=0.01, curl_turns=1.0)
    h = generate(p)
    shifted = dataclasses.replace(h, root=np.mod(h.root + 0.5, 1.0))
    a = shell_layers(h)
    b = shell_layers(shifted)
    R = p.resolution
    rolled = np.roll(a, (R // 2, R // 2), axis=(1, 2))
    same = np.isclose(rolled[..., C["coverage"]], b[..., C["coverage"]]).mean()
    assert same > 0.999
    both = (rolled[..., C["coverage"]] > 0) & (b[..., C["coverage"]] > 0)
    np.testing.assert_allclose(rolled[..., :4][both], b[..., :4][both], atol=1e-5)


def test_determinism():
    p = HairParams(**SMALL)
    a, b = synthesize(p), synthesize(p)
    assert np.array_equal(a.shells, b.shells) and np.array_equal(a.fins, b.fins)
    c = synthesize(dataclasses.replace(p, seed=2))
    assert not np.array_equal(a.raw_shells, c.raw_shells)


def test_hole_filling_leaves_no_nan_or_zero_direction(curly):
    for filled, raw, ch in ((curly.shells, curly.raw_shells, C), (curly.fins, curly.raw_fins, F)):
        assert np.isfinite(filled).all()
        n = np.linalg.norm(filled[..., :3], axis=-1)
        assert (n > 0.999).all()
        cov = raw[..., ch["coverage"]] > 0
        assert np.array_equal(filled[cov], raw[cov])                          # covered untouched
        assert np.array_equal(filled[..., ch["opacity"]], raw[..., ch["opacity"]])
        assert np.array_equal(filled[..., ch["coverage"]], raw[..., ch["coverage"]])


def test_fill_reaches_far_holes_and_empty_layers():
    img = np.zeros((3, 64, 64, len(SHELL_CHANNELS)), np.float32)
    img[0, 5, 5, :3] = [0, 1, 0]
    img[0, 5, 5, C["coverage"]] = 1
    img[0, 5, 5, C["opacity"]] = 1
    out = fill_holes(img, SHELL_CHANNELS)
    # a single covered pixel spreads over the whole layer, and to the empty layers above it
    np.testing.assert_allclose(out[..., :3], np.broadcast_to([0, 1, 0], out[..., :3].shape), atol=1e-6)
    none = fill_holes(np.zeros((1, 8, 8, len(SHELL_CHANNELS)), np.float32), SHELL_CHANNELS)
    assert (none[..., C["dir.z"]] == 1).all()


def test_slant_and_curl_change_direction_statistics():
    def stats(**kw):
        tex = synthesize(HairParams(**dict(SMALL, slant_spread=1.0, **kw)))
        lay = tex.raw_shells[2]
        d = lay[..., :3][lay[..., C["coverage"]] > 0]
        tilt = np.degrees(np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2]))
        az = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
        return tilt, az
    tilt, az = stats(slant=40.0, slant_azimuth=90.0)
    assert abs(np.median(tilt) - 40) < 2 and abs(np.median(az) - 90) < 3
    flat, _ = stats()
    assert np.median(flat) < 3
    mild, az_m = stats(curl_radius=0.004, curl_turns=1.0)
    strong, az_s = stats(curl_radius=0.02, curl_turns=1.0)
    assert np.median(strong) > np.median(mild) > np.median(flat)
    assert np.std(az_s) > 60          # curls point every way around the helix


def test_mip_direction_error_bounded_and_no_worse_than_pushpull():
    tex = synthesize(HairParams(hairs=8000, resolution=256, shells=8, root_radius=0.002, slant=25.0,
                                curl_radius=0.006, curl_turns=1.5))
    ours = mip_direction_error(tex.raw_shells, mip_chain(tex.shells), SHELL_CHANNELS)
    pp = mip_direction_error(tex.raw_shells, mip_chain(fill_pushpull(tex.raw_shells, SHELL_CHANNELS)),
                             SHELL_CHANNELS)
    for o, q in zip(ours, pp):
        assert o["p95"] < 15.0                   # the stated bound, every level
        assert o["mean"] <= q["mean"] * 1.05 + 0.05


def test_exr_round_trip_by_channel_name(tmp_path, curly):
    import OpenImageIO as oiio
    write_shells(tmp_path / "shells.exr", curly.shells)
    write_fins(tmp_path / "fins.exr", curly.fins)
    s = read_image(str(tmp_path / "shells.exr")).require().channels(SHELL_CHANNELS)
    f = read_image(str(tmp_path / "fins.exr")).require().channels(FIN_CHANNELS)[0]
    assert s.shape == curly.shells.shape and f.shape == curly.fins.shape
    np.testing.assert_allclose(s, curly.shells, atol=2e-3, rtol=1e-3)     # half floats
    inp = oiio.ImageInput.open(str(tmp_path / "shells.exr"))
    names = []
    while inp.seek_subimage(len(names), 0):
        names.append(inp.spec().getattribute("name"))
    inp.close()
    assert names == [f"shell.{k:02d}" for k in range(curly.params.shells)]


def test_presets_and_user_presets(tmp_path, monkeypatch):
    for name in ("short", "long", "curly", "wavy", "slanted"):
        assert isinstance(preset(name), HairParams)
    f = tmp_path / "mine.toml"
    f.write_text('[fluffy]\ninherits = "long"\nhairs = 500\n')
    monkeypatch.setenv("FURPIPE_PRESETS", str(f))
    p = preset("fluffy")
    assert p.hairs == 500 and p.height == preset("long").height
    with pytest.raises(InputError, match="unknown preset"):
        preset("nope")
    with pytest.raises(InputError, match="unknown hair parameter"):
        preset("short", {"hair": 3})


@pytest.mark.parametrize("args,msg", [
    (["--set", "hairs=-5"], "hairs"), (["--set", "resolution=0"], "resolution"),
    (["--set", "root_radius=0.7"], "root_radius"), (["--preset", "nope"], "unknown preset"),
    (["--set", "colour=3"], "unknown hair parameter"), (["--set", "hairs=many"], "number"),
])
def test_bad_parameters_exit_2_and_write_nothing(tmp_path, args, msg):
    out = tmp_path / "tex"
    r = furpipe_cli("furtex", "-o", out, *args)
    assert r.returncode == 2 and msg in r.stderr and "Traceback" not in r.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_cli_writes_textures_and_contact_sheet(tmp_path):
    out = tmp_path / "tex"
    r = furpipe_cli("furtex", "--preset", "short", "-o", out, "--set", "hairs=2000", "--set", "resolution=64",
                    "--set", "shells=4")
    assert r.returncode == 0, r.stderr
    assert {p.name for p in out.iterdir()} == {"shells.exr", "fins.exr", "contact_sheet.png", "hair_params.json"}
    assert json.loads((out / "hair_params.json").read_text())["hairs"] == 2000
    assert read_image(str(out / "shells.exr")).require().channels(SHELL_CHANNELS).shape == (4, 64, 64, 8)


def test_fin_texture_roots_at_the_bottom():
    tex = synthesize(HairParams(**SMALL))
    cov = tex.raw_fins[..., F["coverage"]].mean(axis=1)
    assert cov[-1] > cov[0]                     # bottom row (roots) denser than the top (tips)
    assert fin_texture(tex.hairs).shape == (SMALL["fin_height"], SMALL["fin_width"], 7)


def test_area_radius_is_the_area_weighted_mean_radius_of_a_tapered_hair():
    from furpipe.furtex import HairParams
    for taper in (0.0, 0.5, 0.9, 1.0):
        p = HairParams(root_radius=0.004, tip_taper=taper)
        s = (np.arange(100_000) + 0.5) / 100_000                 # midpoint rule along the hair
        r = p.root_radius * (1 - taper * s)
        assert abs(p.area_radius - (r * r).mean() / r.mean()) < 1e-9
    assert HairParams(root_radius=0.004, tip_taper=0.0).area_radius == pytest.approx(0.004)
