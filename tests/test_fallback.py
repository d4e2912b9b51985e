"""The fallback for viewers without FurAPI: alpha-cutout shells any USD consumer draws, in a variant
set whose other selection holds nothing; furpipe's renderers and rules never take it for the fur.
(Blender's import and a Cycles render of it are measured by furpipe.bench.fallback.)"""
from __future__ import annotations

import numpy as np
import pytest

from furpipe.convert.run import ConvertOptions, convert
from furpipe.fixtures.shapes import torus, write_obj

SMALL = {"hairs": 800, "resolution": 32, "shells": 8, "fin_width": 32, "fin_height": 8}


@pytest.fixture(scope="module")
def asset(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fallback")
    write_obj(torus(16, 8, name="t"), tmp / "t.obj")
    return convert(tmp / "t.obj", tmp / "out", ConvertOptions(name="ring", set=SMALL, fallback_shells=4))


def test_a_variant_set_holds_cutout_shells_any_viewer_draws(asset):
    from pxr import Usd, UsdGeom, UsdShade

    from furpipe.asset import fur_prims, open_asset
    from furpipe.convert.fallback import LAYER, SHELLS, VARIANT_SET
    _, stage = open_asset(asset.asset)
    assert LAYER in asset.files and "./" + LAYER in stage.GetRootLayer().subLayerPaths
    vs = stage.GetPrimAtPath("/ring").GetVariantSets().GetVariantSet(VARIANT_SET)
    assert sorted(vs.GetVariantNames()) == ["none", "shells"] and vs.GetVariantSelection() == SHELLS
    shells = [p for p in Usd.PrimRange(stage.GetPrimAtPath("/ring/FurFallback")) if p.IsA(UsdGeom.Mesh)]
    assert len(shells) == 4 and not any(p.HasAPI("FurAPI") for p in shells)
    assert [p.GetPath() for p in fur_prims(stage)] == [stage.GetPrimAtPath("/ring/t").GetPath()]
    skin = UsdGeom.Mesh(stage.GetPrimAtPath("/ring/t"))
    skin_pts = np.array(skin.GetPointsAttr().Get())
    heights = []
    for p in shells:
        m = UsdGeom.Mesh(p)
        assert list(m.GetFaceVertexIndicesAttr().Get()) == list(skin.GetFaceVertexIndicesAttr().Get())  # referenced
        heights.append(np.linalg.norm(np.array(m.GetPointsAttr().Get()) - skin_pts, axis=1).mean())
        surf = UsdShade.MaterialBindingAPI(p).ComputeBoundMaterial()[0].ComputeSurfaceSource()[0]
        assert surf.GetInput("opacity").HasConnectedSource() and surf.GetInput("opacityThreshold").Get() > 0
    assert np.all(np.diff(heights) > 0) and heights[-1] <= asset.textures["fur_length"] * (1 + 1e-5)   # outward, within
    fb = asset.textures["fallback"]
    assert fb["shells"] == 4 and 0 < fb["bytes"] < fb["asset_bytes"]


def test_the_shells_store_their_points_alone_and_keep_a_far_skins_origin(asset, tmp_path, capfd):
    """Topology and coordinates come from the skin's prim in geometry.usdc (stored once), a far
    mesh's double translate with them; composing the shells raises no USD warning."""
    from pxr import Sdf, Usd, UsdGeom

    from furpipe.convert.fallback import LAYER
    layer = Sdf.Layer.FindOrOpen(str(asset.asset / LAYER))
    names = set()
    layer.Traverse(layer.pseudoRoot.path, lambda p: names.add(p.name) if p.IsPropertyPath() else None)
    assert "points" in names and not names & {"faceVertexIndices", "faceVertexCounts", "primvars:st",
                                               "primvars:fur:st", "xformOpOrder"}
    t = torus(16, 8, name="far")
    write_obj(t.with_(points=t.points + 1e6), tmp_path / "far.obj")
    rep = convert(tmp_path / "far.obj", tmp_path / "out", ConvertOptions(set=SMALL, fallback_shells=2))
    capfd.readouterr()
    stage = Usd.Stage.Open(str(rep.root_layer))
    shells = [p for p in Usd.PrimRange(stage.GetPrimAtPath("/far/FurFallback")) if p.IsA(UsdGeom.Mesh)]
    skin = UsdGeom.Mesh(stage.GetPrimAtPath("/far/far"))
    world = lambda m: np.array(UsdGeom.Xformable(m).ComputeLocalToWorldTransform(0))  # noqa: E731
    for p in shells:
        assert np.array_equal(world(p), world(skin)) and abs(world(p)[3, 0] - 1e6) < 10
        assert UsdGeom.Mesh(p).GetFaceVertexIndicesAttr().Get() == skin.GetFaceVertexIndicesAttr().Get()
        assert "/FurFallback/Looks/" in str(_bound(p))      # its own cutout, not the skin's material
    assert len(shells) == 2 and "Warning" not in capfd.readouterr().err     # USD reports out-of-scope targets


def _bound(prim):
    from pxr import UsdShade
    return UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()[0].GetPath()


def test_the_none_selection_holds_nothing(asset):
    from pxr import Usd, UsdGeom

    from furpipe.asset import open_asset
    from furpipe.convert.fallback import NONE, VARIANT_SET
    _, stage = open_asset(asset.asset)
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        stage.GetPrimAtPath("/ring").GetVariantSets().GetVariantSet(VARIANT_SET).SetVariantSelection(NONE)
    meshes = [str(p.GetPath()) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    assert meshes == ["/ring/t"] and not stage.GetPrimAtPath("/ring/FurFallback")


def test_usd_validators_and_the_rules_pass_and_zero_writes_none(asset, tmp_path):
    from furpipe.validate.run import validate_asset
    rep = validate_asset(asset.asset)
    assert rep.findings == [], [(f.rule, f.message) for f in rep.findings]
    write_obj(torus(16, 8, name="t"), tmp_path / "t.obj")
    none = convert(tmp_path / "t.obj", tmp_path / "out", ConvertOptions(name="ring", set=SMALL, fallback_shells=0))
    assert not any("fallback" in f for f in none.files) and none.textures["fallback"]["shells"] == 0
    with pytest.raises(Exception, match="--fallback-shells"):
        ConvertOptions(fallback_shells=-1).check()


@pytest.mark.slow
def test_spot_with_the_default_fallback_is_at_most_twice_its_size(tmp_path):
    from furpipe.convert.run import bundled_sample
    size = {}
    for n in (0, ConvertOptions().fallback_shells):
        rep = convert(bundled_sample(), tmp_path / str(n), ConvertOptions(name="spot", fallback_shells=n))
        size[n] = sum((rep.asset / f).stat().st_size for f in rep.files)
    assert ConvertOptions().fallback_shells == 8 and size[8] <= 2 * size[0]
