"""USD fur assets: schema, writer, colour, furpipe convert."""
from __future__ import annotations

import filecmp
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from conftest import furpipe_cli, SHARED_MESHES, shared

import furpipe
from furpipe.convert.run import ConvertOptions, convert
from furpipe.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
FAST = ConvertOptions(set={"hairs": 1500, "resolution": 64, "shells": 6, "fin_width": 64, "fin_height": 16})


def py(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True)


def test_schema_regeneration_gives_no_diff(tmp_path):
    from furpipe.schema import regenerate
    regenerate(tmp_path)
    for name in ("generatedSchema.usda", "plugInfo.json"):
        assert (tmp_path / name).read_text() == (ROOT / "schemas" / name).read_text(), name


def test_schema_registered_on_import_with_fallbacks():
    from pxr import Tf

    from furpipe import furapi as fa
    from furpipe.schema import TYPE_NAME
    assert Tf.Type.FindByName(TYPE_NAME)
    fb = fa.FurParams.defaults()                  # read from the registered schema, not copied
    assert fb.length == pytest.approx(0.02) and fb.shell_count == 16 and fb.fin_tiling is None
    assert fb.tiling == 8 and fb.density == 1 and fb.specular_exponent == 40
    assert fb.gravity == (0, 0, 0) and fb.wind_frequency == 1 and fb.hair_radius == 0


def test_late_registration_is_a_clear_error():
    r = py("""
        from pxr import Usd
        Usd.SchemaRegistry()          # the registry is built before furpipe registers FurAPI
        import furpipe.schema as s
        try:
            s.require_schema()
        except RuntimeError as e:
            print("ERR", e)
    """)
    assert "ERR FurAPI schema is not registered" in r.stdout and "import furpipe before" in r.stdout


@pytest.fixture(scope="module")
def spot_asset(tmp_path_factory):
    out = tmp_path_factory.mktemp("assets")
    rep = convert(shared("spot_triangulated.obj"), out, FAST)
    return rep


VALIDATE = """
    import sys, json
    {imp}
    from pxr import Usd, UsdValidation
    stage = Usd.Stage.Open(sys.argv[1])
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    errs = [(str(e.GetName()), e.GetMessage()) for e in ctx.Validate(stage)
            if e.GetType() == UsdValidation.ValidationErrorType.Error]
    mesh = [p for p in stage.Traverse() if p.GetTypeName() == "Mesh" and "/FurFallback" not in str(p.GetPath())][0]
    print(json.dumps(dict(errors=errs, api=list(mesh.GetMetadata("apiSchemas").GetAddedOrExplicitItems()),
                          has=mesh.HasAPI("FurAPI") if {imported} else None)))
"""


@pytest.mark.parametrize("imported", [False, True])
def test_asset_passes_usd_validators_with_and_without_furpipe(spot_asset, imported):
    code = VALIDATE.format(imp="import furpipe" if imported else "", imported=imported)
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code), str(spot_asset.root_layer)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout.strip().splitlines()[-1])
    assert res["errors"] == []
    assert "FurAPI" in res["api"]
    if imported:
        assert res["has"] is True


def test_fallbacks_come_from_the_schema(spot_asset):
    from pxr import Usd
    stage = Usd.Stage.Open(str(spot_asset.root_layer))
    mesh = [p for p in stage.Traverse() if p.GetTypeName() == "Mesh" and "/FurFallback" not in str(p.GetPath())][0]
    assert mesh.HasAPI("FurAPI")
    dens = mesh.GetAttribute("fur:density")
    assert not dens.HasAuthoredValue() and dens.Get() == 1.0          # not written: equals fallback
    assert mesh.GetAttribute("fur:shellCount").Get() == 6             # written: differs
    # fur:hairRadius (an addition): the hair model's area-weighted radius in stage units
    from furpipe.furtex import HairParams
    made = json.loads(stage.GetRootLayer().customLayerData["furpipe"])
    want = HairParams(**made["hair"]).area_radius * made["tile_size"]
    assert mesh.GetAttribute("fur:hairRadius").Get() == pytest.approx(want, rel=1e-6) and want > 0


def _even(mesh, name: str) -> bool:
    """The fur coordinates' bounds (issue: density off 2x on at most 1%, p95/p5 at most 1.5,
    mean angle distortion at most 3 degrees), measured on the asset as written."""
    from pxr import UsdGeom

    from furpipe.mesh.quality import coordinate_quality
    from furpipe.mesh.topology import triangulate_polygons
    pv = UsdGeom.PrimvarsAPI(mesh).GetPrimvar(name)
    counts = np.array(mesh.GetAttribute("faceVertexCounts").Get())
    idx = np.array(mesh.GetAttribute("faceVertexIndices").Get())
    corners, _ = triangulate_polygons(counts, idx)
    q = coordinate_quality(np.array(mesh.GetAttribute("points").Get(), np.float64), idx[corners],
                           np.array(pv.Get(), np.float64), np.array(pv.GetIndices())[corners])
    return q.off_2x <= 0.01 and q.spread <= 1.5 and q.angle_deg <= 3.0


def check_asset(root_layer: Path):
    """Every referenced texture exists inside the asset, shells.exr has shellCount parts,
    fin arrays have the contract's lengths."""
    import OpenImageIO as oiio
    from pxr import Usd, UsdGeom
    stage = Usd.Stage.Open(str(root_layer))
    assert stage.GetDefaultPrim() and UsdGeom.GetStageUpAxis(stage) in ("Y", "Z")
    assert Usd.ModelAPI(stage.GetDefaultPrim()).GetKind() == "component"
    folder = root_layer.parent.resolve()
    meshes = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    fallback = [p for p in meshes if "/FurFallback/" in str(p.GetPath())]    # for viewers without FurAPI
    meshes = [p for p in meshes if p not in fallback]
    assert meshes and not any(p.HasAPI("FurAPI") for p in fallback)
    for m in meshes:
        assert m.HasAPI("FurAPI")
        for a in ("fur:shellTexture", "fur:finTexture", "fur:albedoTexture"):
            path = Path(m.GetAttribute(a).Get().resolvedPath)
            assert path.is_file() and folder in path.resolve().parents, a
        shells = Path(m.GetAttribute("fur:shellTexture").Get().resolvedPath)
        inp = oiio.ImageInput.open(str(shells))
        parts = 0
        while inp.seek_subimage(parts, 0):
            parts += 1
        inp.close()
        assert parts == m.GetAttribute("fur:shellCount").Get()
        e = len(m.GetAttribute("fur:finEdges").Get())
        assert len(m.GetAttribute("fur:finFaces").Get()) == e
        assert len(m.GetAttribute("fur:finSt").Get()) == 2 * e
        assert len(m.GetAttribute("fur:finAlbedoDuDv").Get()) == e
        pts = np.array(m.GetAttribute("points").Get())
        assert np.isfinite(pts).all()
        api = UsdGeom.PrimvarsAPI(m)
        coords = [n for n in ("st", "fur:st") if api.GetPrimvar(n) and api.GetPrimvar(n).HasValue()]
        assert coords and coords != ["st"] or _even(m, "st"), coords     # the fur has even coordinates
        for n in coords:
            pv = api.GetPrimvar(n)
            assert pv.GetInterpolation() == "faceVarying" and np.isfinite(np.array(pv.Get())).all()
        if "fur:st" in coords:
            assert _even(m, "fur:st")
    for layer in stage.GetUsedLayers():
        for dep in layer.GetCompositionAssetDependencies():
            assert not Path(dep).is_absolute() and ".." not in Path(dep).parts


@pytest.mark.parametrize("name", SHARED_MESHES or ["<none>"])
def test_convert_every_shared_mesh(tmp_path, name):
    from furpipe.validate.run import validate_asset
    rep = convert(shared(name), tmp_path, FAST)
    check_asset(rep.root_layer)
    found = validate_asset(rep.asset).findings
    assert found == [], found
    assert {"ingest", "clean", "parameterize", "fins", "fur textures", "colour", "usd"} <= set(rep.timings)


def test_usdz_opens_and_passes_validators(tmp_path):
    rep = convert(shared("Fox.glb"), tmp_path, ConvertOptions(set=FAST.set, usdz=True))
    assert rep.usdz.is_file()
    code = VALIDATE.format(imp="import furpipe", imported=True)
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code), str(rep.usdz)], capture_output=True, text=True)
    res = json.loads(r.stdout.strip().splitlines()[-1])
    assert res["errors"] == [] and res["has"] is True
    from pxr import Usd
    assert Usd.Stage.Open(str(rep.usdz)).GetDefaultPrim().GetName() == "Fox"


def test_same_input_gives_same_bytes(tmp_path):
    import dataclasses
    import time
    src = shared("hand_lowres.obj")
    opts = dataclasses.replace(FAST, usdz=True)     # the usdz too: a zip records its members' times
    a = convert(src, tmp_path / "a", opts)
    time.sleep(2.1)                     # a timestamp anywhere in a file would now differ (zip: 2 s steps)
    b = convert(src, tmp_path / "b", opts)
    assert a.files == b.files
    for f in a.files:
        assert filecmp.cmp(a.asset / f, b.asset / f, shallow=False), f


def test_failure_in_usd_stage_leaves_no_partial_asset(tmp_path, monkeypatch):
    import furpipe.convert.run as conv
    src = shared("hand_lowres.obj")
    good = convert(src, tmp_path, FAST)
    before = {f: (good.asset / f).read_bytes() for f in good.files}
    real = conv.write_asset

    def broken(folder, *a, **k):
        real(folder, *a, **k)              # everything written ...
        raise RuntimeError("injected failure in the USD stage")   # ... then the stage dies
    monkeypatch.setattr(conv, "write_asset", broken)
    with pytest.raises(RuntimeError, match="injected"):
        convert(src, tmp_path, ConvertOptions(set=dict(FAST.set, seed=9)))
    assert {f: (good.asset / f).read_bytes() for f in good.files} == before     # old asset intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hand_lowres"]        # no temp left


@pytest.mark.slow
def test_killed_convert_leaves_no_asset_and_next_run_cleans_up(tmp_path):
    import signal
    import time
    src = shared("skull.obj")
    p = subprocess.Popen([sys.executable, "-m", "furpipe", "convert", str(src), "-o", str(tmp_path)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()      # killed while the asset is being written into its staging folder
    while not list(tmp_path.glob(".skull.tmp-*")) and p.poll() is None and time.time() - t0 < 120:
        time.sleep(0.002)
    assert p.poll() is None, "the convert finished before it could be killed mid-write"
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert not (tmp_path / "skull").exists()
    from furpipe.fsutil import remove_stale
    remove_stale(tmp_path / "skull")
    assert list(tmp_path.iterdir()) == []


def test_far_from_origin_mesh_gets_a_double_translate(tmp_path):
    from pxr import Usd, UsdGeom

    from furpipe.fixtures.shapes import torus, write_obj
    t = torus(24, 12)
    far = t.with_(points=t.points + 1e6)
    write_obj(far, tmp_path / "far.obj")
    rep = convert(tmp_path / "far.obj", tmp_path / "out", FAST)
    stage = Usd.Stage.Open(str(rep.root_layer))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/far/far"))
    pts = np.array(mesh.GetPointsAttr().Get())
    assert np.abs(pts).max() < 10
    ops = mesh.GetOrderedXformOps()
    assert ops and ops[0].GetPrecision() == UsdGeom.XformOp.PrecisionDouble
    world = np.array(mesh.ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
    np.testing.assert_allclose(world[3, :3], 1e6, rtol=0, atol=1e-6)


def test_usd_input_selected_prims(tmp_path):
    from pxr import Usd, UsdGeom

    from furpipe.fixtures.shapes import torus
    stage = Usd.Stage.CreateNew(str(tmp_path / "scene.usda"))
    UsdGeom.SetStageUpAxis(stage, "Z")
    root = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(root.GetPrim())
    for i, nm in enumerate(("Cat", "Rock")):
        t = torus(16, 8)
        m = UsdGeom.Mesh.Define(stage, f"/World/{nm}")
        m.CreatePointsAttr(t.points.astype(np.float32) + i * 3)
        m.CreateFaceVertexCountsAttr([3] * t.n_faces)
        m.CreateFaceVertexIndicesAttr(t.faces.reshape(-1).tolist())
        pv = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", __import__("pxr").Sdf.ValueTypeNames.TexCoord2fArray, "faceVarying")
        pv.Set(t.st.astype(np.float32))
        pv.SetIndices(t.st_indices.reshape(-1).tolist())
    stage.Save()
    rep = convert(tmp_path / "scene.usda", tmp_path / "out", ConvertOptions(set=FAST.set, prims="Cat$"))
    assert [m["name"] for m in rep.meshes] == ["Cat"]
    assert rep.meshes[0]["uv"]["source"] == "input"
    check_asset(rep.root_layer)
    out = Usd.Stage.Open(str(rep.root_layer))
    assert UsdGeom.GetStageUpAxis(out) == "Z"


@pytest.mark.parametrize("args,msg", [
    (["missing.obj"], "no such file"), (["x.obj", "--tile-size", "-1"], "--tile-size"),
    (["x.obj", "--fur-length", "0"], "fur-length"), (["x.obj", "--albedo-colorspace", "bogus"], "colour space"),
    (["x.obj", "--fur-color", "1 2"], "three numbers"), (["x.obj", "--up-axis", "W"], "Y or Z"),
    (["x.obj", "--set", "hairs=0"], "hairs"),
])
def test_convert_bad_input(tmp_path, args, msg):
    (tmp_path / "x.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    out = tmp_path / "out"
    r = furpipe_cli("convert", *args, "-o", out, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert msg in r.stderr and "Traceback" not in r.stderr
    assert not out.exists() or list(out.iterdir()) == []


def test_colour_srgb_to_acescg():
    from furpipe.colour import convert as cc
    grey = cc(np.array([[0.5, 0.5, 0.5]], np.float32), "srgb", "acescg")
    # sRGB 0.5 is 0.214 linear; ACEScg keeps neutrals neutral
    np.testing.assert_allclose(grey, 0.21404, atol=2e-4)
    red = cc(np.array([[1.0, 0.0, 0.0]], np.float32), "linear", "acescg")
    np.testing.assert_allclose(red, [[0.6131, 0.0702, 0.0206]], atol=2e-3)


def test_density_map_and_constant_colour(tmp_path):
    import OpenImageIO as oiio

    from furpipe.colour import load_albedo
    d = np.zeros((8, 8, 1), np.float32)
    d[:, 4:] = 1
    buf = oiio.ImageBuf(oiio.ImageSpec(8, 8, 1, oiio.FLOAT))
    buf.set_pixels(oiio.ROI(), d)
    buf.write(str(tmp_path / "dens.exr"))
    a = load_albedo(None, density_map=tmp_path / "dens.exr", constant=(1.0, 1.0, 1.0))
    assert a.rgba.shape == (8, 8, 4)          # the finer of albedo (4x4 constant) and density (8x8)
    assert (a.rgba[:, :4, 3] == 0).all() and (a.rgba[:, 4:, 3] == 1).all()
    np.testing.assert_allclose(a.rgba[..., :3], 1.0, atol=1e-3)
    with pytest.raises(InputError, match="fur-color"):
        load_albedo(None, constant=(2.0, 0.0, 0.0))


@pytest.mark.slow
def test_demo_command(tmp_path):
    r = subprocess.run([sys.executable, "-m", "furpipe", "demo", "-o", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    check_asset(tmp_path / "spot" / "spot.usda")
    assert str(tmp_path / "spot" / "spot.usda") in r.stdout and (tmp_path / "review.html").is_file()


def test_cli_offers_the_specular_exponent(tmp_path):
    """Every fur value a manifest takes, the CLI offers too (in-process, through typer's runner)."""
    from typer.testing import CliRunner

    from furpipe.asset import fur_prims, open_asset
    from furpipe.cli import app
    from furpipe.fixtures.shapes import torus, write_obj
    from furpipe.furapi import FurParams
    write_obj(torus(12, 6, name="t"), tmp_path / "t.obj")
    r = CliRunner().invoke(app, ["convert", str(tmp_path / "t.obj"), "-o", str(tmp_path / "out"),
                                 "--set", "hairs=800", "--set", "resolution=32", "--set", "shells=4",
                                 "--specular-exponent", "12.5"])
    assert r.exit_code == 0, r.output
    _, stage = open_asset(tmp_path / "out" / "t")
    assert FurParams.read(fur_prims(stage)[0]).specular_exponent == 12.5
    bad = CliRunner().invoke(app, ["convert", str(tmp_path / "t.obj"), "-o", str(tmp_path / "out2"),
                                   "--specular-exponent", "-1"])
    assert bad.exit_code == 2 and "specular-exponent" in bad.output and not (tmp_path / "out2").exists()


def test_every_option_is_declared_once_and_offered_everywhere():
    """ConvertOptions' fields are the CLI's options and the manifests' keys, by one name each."""
    import typer.main

    from furpipe.cli import app
    from furpipe.convert.options import OPTIONS, PATH_OPTIONS, ConvertOptions, flag, options_from_mapping
    cmd = typer.main.get_command(app).commands["convert"]
    offered = {o for p in cmd.params for o in p.opts if o.startswith("--")} - {"--output", "--json"}
    assert offered == {flag(n) for n in OPTIONS}
    assert {"--xatlas", "--gustiness", "--specular-exponent", "--no-clean"} <= offered | {
        s for p in cmd.params for s in p.secondary_opts}
    opts = options_from_mapping({"xatlas": "true", "gustiness": "0.25", "set": "hairs=9", "presets": "a.toml"})
    assert opts.xatlas and opts.gustiness == 0.25 and opts.set == {"hairs": "9"} and opts.presets == ("a.toml",)
    assert opts.fur_values()["wind_gustiness"] == 0.25
    assert set(PATH_OPTIONS) == {"presets", "density_map", "stiffness_map", "texture_root", "comb_map",
                                 "comb_guides", "length_map"}
    with pytest.raises(Exception, match="unknown option 'force_xatlas'"):
        options_from_mapping({"force_xatlas": True})
    assert ConvertOptions().clean and ConvertOptions().animation
