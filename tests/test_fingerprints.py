"""Refactors change no output: asset bytes, validator findings and rendered pixels, exactly.

tests/data/fingerprints.json was recorded on main at 39417c1, before the package was regrouped
into stage folders (issue 29), with `FURPIPE_RECORD_FINGERPRINTS=1 python -m pytest
tests/test_fingerprints.py`. Its `assets` section was recorded again (`-k asset_bytes`) when the
fin arrays moved into fins.usdc and again when levels of detail joined them (issue 30): the bytes
change by design there, while the findings and the pixels, still those of 39417c1, show that
nothing else did. Bytes depend on the writers' versions (usd-core, OIIO, numpy) and on numpy's
SIMD target, pixels on the GL renderer, so each check skips, saying why, where they differ from
every recording. The assets were first recorded on an AVX-512 machine (its target, X86_V4, is
inferred: the key came later, when an AVX2 machine wrote three comb samples' bytes differently
at a63c179) and again on that AVX2 machine (X86_V3) at 84cd7c0, whose OBJ reader reads the same
arrays as a63c179's: the two recordings differ in those three files alone. numpy held to
X86_V2 here (NPY_DISABLE_CPU_FEATURES=X86_V3) writes this machine's bytes, so the difference
lies past AVX2, where numpy's float64 transcendentals switch to SVML. One file of both
recordings changed by design when the sample builder took the contract's du/dv formula from
furapi (samples/bad/degenerate_normals/fur.usda: a product by the reciprocal, where it divided);
it was the same on both machines before, and the formula has no transcendental. The levels of
detail changed by design when the simplifier took its vertices in Morton order (every fins.usdc,
the usdz, lod_past_the_end's fur.usda): recorded on the AVX2 machine and copied to the AVX-512
recording, which equalled it in all of those files before; the order's arithmetic is exact and
meshoptimizer is the same compiled code on both.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest
from conftest import requires_gl

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "fingerprints.json"
RECORD = bool(os.environ.get("FURPIPE_RECORD_FINGERPRINTS"))
# issue 30's options that skip work, off: the general programs, no culling, no coarser level
EVERYTHING = {"specialize": False, "cull": False, "lod_error_pixels": -1.0, "lod_subpixel": 0.0,
              "lod_pixels_per_shell": 3.0, "lod_min_shells": 2, "lod_fin_pixels": 4.0, "lod_even": False}  # 39417c1's LOD
ADDED_SAMPLES = {"samples/bad/lod_past_the_end"}      # samples of rules added since the recording
SMALL = {"hairs": 4000, "resolution": 64, "shells": 8, "fin_width": 64, "fin_height": 16}

pytestmark = pytest.mark.slow


def _versions() -> dict:
    import OpenImageIO as oiio
    import PyOpenColorIO as ocio
    from pxr import Usd
    return {"usd": ".".join(map(str, Usd.GetVersion())), "oiio": oiio.__version__,
            "ocio": ocio.__version__, "numpy": np.__version__}


def _renderer_name() -> str:
    from furpipe.preview.render import headless_context
    c = headless_context()
    try:
        return c.info["GL_RENDERER"]
    finally:
        c.release()


def _file_hash(p: Path) -> str:
    """sha256 of the bytes; of a usdz, of its members' names and bytes (the zip's headers carry
    the time it was written)."""
    if p.suffix != ".usdz":
        return hashlib.sha256(p.read_bytes()).hexdigest()
    import zipfile
    h = hashlib.sha256()
    with zipfile.ZipFile(p) as z:
        for i in z.infolist():
            h.update(i.filename.encode() + b"\0" + z.read(i) + b"\0")
    return h.hexdigest()


def _tree_hashes(root: Path) -> dict:
    return {p.relative_to(root).as_posix(): _file_hash(p) for p in sorted(root.rglob("*")) if p.is_file()}


def _simd() -> str:
    """numpy's best SIMD target on this CPU: its float64 transcendentals (arctan2 in the vertex
    normals, hence a sample's comb) differ in the last bit between AVX2 and AVX-512."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    found = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    return found[-1] if found else "baseline"


def _check(section: str, got, env: dict):
    """Record `got` under `section` for this env, or compare it with the recording made in the
    same env (a section holds one recording per env)."""
    data = json.loads(DATA.read_text()) if DATA.is_file() else {}
    recs = data.get(section, [])
    recs = [recs] if isinstance(recs, dict) else recs
    if RECORD:
        data[section] = [r for r in recs if r["env"] != env] + [{"env": env, "value": got}]
        DATA.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        return
    assert recs, f"no fingerprint for {section}: record with FURPIPE_RECORD_FINGERPRINTS=1"
    match = [r for r in recs if r["env"] == env]
    if not match:
        pytest.skip(f"{section} recorded with {[r['env'] for r in recs]}, this environment is {env}")
    want = match[0]["value"]
    if isinstance(want, dict):
        changed = sorted(k for k in set(want) | set(got) if want.get(k) != got.get(k))
        assert not changed, f"{section}: {len(changed)} entries changed, e.g. {changed[:5]}"
    assert got == want


def test_asset_bytes_are_unchanged(tmp_path):
    """spot at the default preset, and every validator sample as the sample builder makes it."""
    from furpipe.convert.run import ConvertOptions, convert
    from furpipe.fixtures.samples import build
    # recorded before the fallback for other viewers existed (fallback.usdc and its textures): without it
    convert(ROOT / "samples" / "spot" / "spot_triangulated.obj", tmp_path / "spot",
            ConvertOptions(name="spot", fallback_shells=0))
    build(tmp_path / "samples")
    got = {"spot/" + k: v for k, v in _tree_hashes(tmp_path / "spot").items()}
    got.update({"samples/" + k: v for k, v in _tree_hashes(tmp_path / "samples").items()})
    _check("assets", got, dict(_versions(), simd=_simd()))


def test_validator_findings_are_unchanged():
    from furpipe.validate.run import validate_asset
    samples = sorted([*(ROOT / "samples" / "bad").iterdir(), *(ROOT / "samples" / "good").iterdir()])
    got = {}
    for p in samples:
        if not (p.is_dir() or p.suffix == ".usdz"):     # EXPECTED.json, a texture an escaping path names
            continue
        rep = validate_asset(p)
        got[p.relative_to(ROOT).as_posix()] = sorted(
            [f.rule, f.severity, f.site.replace(str(ROOT), "<ROOT>"), f.message.replace(str(ROOT), "<ROOT>")]
            for f in rep.findings)          # paths relative to the checkout, wherever it is
    assert ADDED_SAMPLES <= set(got)
    _check("findings", {k: v for k, v in got.items() if k not in ADDED_SAMPLES}, _versions())


@requires_gl
def test_rendered_pixels_are_unchanged(tmp_path):
    """The golden views (tests/ref) at full precision, and spot's default asset at two azimuths,
    with and without --lod. Drawn with the general programs and nothing culled, which draw what
    39417c1 drew, bit for bit; test_preview holds the specialized programs and the culling to
    these (issue 30)."""
    from furpipe.convert.run import ConvertOptions, convert
    from furpipe.preview.gl import RenderOptions
    from furpipe.preview.render import Renderer, display_transform, headless_context
    from furpipe.fixtures.shapes import torus, write_obj
    write_obj(torus(32, 16, name="torus"), tmp_path / "torus.obj")
    for suffix, coords in (("", "auto"), ("_v1", "st")):
        convert(tmp_path / "torus.obj", tmp_path, ConvertOptions(name="torus" + suffix, preset="long", set=SMALL,
                                                                 fur_color=(0.7, 0.5, 0.3), fur_coords=coords))
        convert(ROOT / "samples" / "spot" / "spot_triangulated.obj", tmp_path,
                ConvertOptions(name="spot" + suffix, preset="long", set=dict(SMALL, resolution=128),
                               fur_coords=coords))
    convert(ROOT / "samples" / "spot" / "spot_triangulated.obj", tmp_path, ConvertOptions(name="spot_default"))
    views = [("torus_v1", 20.0, {}), ("spot_v1", 150.0, {}), ("torus", 20.0, {}), ("spot", 150.0, {}),
             ("spot_default", 35.0, {}), ("spot_default", 150.0, {}), ("spot_default", 35.0, {"lod": True})]
    got = {}
    ctx = headless_context()
    try:
        for name, az, opts in views:
            r = Renderer(tmp_path / name, ctx=ctx)
            img = r.render(r.default_camera(azimuth=az, elevation=20.0), (192, 192),
                           RenderOptions(**opts, **EVERYTHING))
            q = (np.clip(display_transform(img), 0, 1) * 65535 + 0.5).astype(np.uint16)
            got[f"{name}@{az:g}{'+lod' if opts else ''}"] = hashlib.sha256(q.tobytes()).hexdigest()
            r.release()
    finally:
        ctx.release()
    _check("pixels", got, dict(_versions(), renderer=_renderer_name()))
