"""A leftHanded USD mesh is the same surface as its rightHanded twin, for every stage: convert,
validate and preview read it through the one mesh reader (mesh/usd), which reverses its winding."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import requires_gl

SMALL = {"hairs": 3000, "resolution": 64, "shells": 6, "fin_width": 64, "fin_height": 16}


def _author(path, faces, st, st_indices, points, left: bool):
    """A Mesh /Twin/torus with faceVarying indexed st; leftHanded with every face reversed."""
    from pxr import Sdf, Usd, UsdGeom, Vt
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, "Y")
    root = UsdGeom.Xform.Define(stage, "/Twin")
    stage.SetDefaultPrim(root.GetPrim())
    mesh = UsdGeom.Mesh.Define(stage, "/Twin/torus")
    f, si = (faces[:, ::-1], st_indices[:, ::-1]) if left else (faces, st_indices)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr([3] * len(f))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(f.reshape(-1).astype(np.int32)))
    if left:
        mesh.CreateOrientationAttr(UsdGeom.Tokens.leftHanded)
    pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "faceVarying")
    pv.Set(Vt.Vec2fArray.FromNumpy(st.astype(np.float32)))
    pv.SetIndices(Vt.IntArray.FromNumpy(si.reshape(-1).astype(np.int32)))
    stage.Save()


def _make_left_handed(asset):
    """Author the converted asset's fur mesh leftHanded in its root layer: orientation, each
    face's corners reversed, and every faceVarying primvar's corners with them."""
    from pxr import Usd, UsdGeom, Vt

    from furpipe.asset import fur_prims, open_asset
    root, stage = open_asset(asset)
    stage.SetEditTarget(Usd.EditTarget(stage.GetRootLayer()))
    for prim in fur_prims(stage):
        mesh = UsdGeom.Mesh(prim)
        assert set(mesh.GetFaceVertexCountsAttr().Get()) == {3}
        idx = np.array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
        mesh.GetFaceVertexIndicesAttr().Set(Vt.IntArray.FromNumpy(idx[:, ::-1].reshape(-1).astype(np.int32)))
        mesh.GetOrientationAttr().Set(UsdGeom.Tokens.leftHanded)
        for pv in UsdGeom.PrimvarsAPI(prim).GetPrimvars():
            if pv.GetInterpolation() != "faceVarying" or not pv.HasValue():
                continue
            if pv.IsIndexed():
                ind = np.array(pv.GetIndices()).reshape(-1, 3)
                pv.SetIndices(Vt.IntArray.FromNumpy(ind[:, ::-1].reshape(-1).astype(np.int32)))
            else:
                v = np.array(pv.Get())
                pv.Set(type(pv.Get()).FromNumpy(v.reshape(len(idx), 3, -1)[:, ::-1].reshape(v.shape)))
    stage.GetRootLayer().Save()
    return root


@pytest.fixture(scope="module")
def twins(tmp_path_factory):
    from furpipe.convert.run import ConvertOptions, convert
    from furpipe.fixtures.shapes import torus
    out = tmp_path_factory.mktemp("twins")
    t = torus(24, 12, name="torus")
    reports = {}
    for hand in ("right", "left"):
        (out / hand).mkdir()
        _author(out / hand / "twin.usda", t.faces, t.st, t.st_indices, t.points, hand == "left")
        reports[hand] = convert(out / hand / "twin.usda", out / hand / "asset",
                                ConvertOptions(name="twin", set=SMALL, fur_color=(0.6, 0.4, 0.3)))
    return reports


def test_left_handed_input_converts_to_the_same_bytes(twins):
    from furpipe.ingest import load
    right, left = twins["right"], twins["left"]
    assert right.files == left.files
    for f in right.files:
        assert (right.asset / f).read_bytes() == (left.asset / f).read_bytes(), f
    # and ingest reads the same triangles from both (not merely the same after cleaning)
    a, b = load(right.asset.parent.parent / "twin.usda")[0], load(left.asset.parent.parent / "twin.usda")[0]
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_array_equal(a.st[a.st_indices], b.st[b.st_indices])


def test_a_left_handed_asset_validates_like_its_twin(twins, tmp_path):
    import shutil

    from furpipe.mesh.usd import read_mesh
    from furpipe.validate.run import validate_asset
    from furpipe.asset import fur_prims, open_asset
    left = tmp_path / "twin"
    shutil.copytree(twins["right"].asset, left)
    _make_left_handed(left)
    stage = open_asset(left)[1]
    assert read_mesh(fur_prims(stage)[0]).left_handed
    r, lf = validate_asset(twins["right"].asset), validate_asset(left)
    assert [(f.rule, f.message) for f in lf.findings] == [(f.rule, f.message) for f in r.findings] == []
    # the one reader gives both the same triangles, wound the same way
    twin = open_asset(twins["right"].asset)[1]
    np.testing.assert_array_equal(read_mesh(fur_prims(stage)[0]).faces, read_mesh(fur_prims(twin)[0]).faces)


@requires_gl
def test_a_left_handed_asset_previews_like_its_twin(twins, tmp_path):
    import shutil

    from furpipe.preview.render import Renderer, headless_context
    left = tmp_path / "twin"
    shutil.copytree(twins["right"].asset, left)
    _make_left_handed(left)
    ctx = headless_context()
    try:
        imgs = []
        for asset in (twins["right"].asset, left):
            r = Renderer(asset, ctx=ctx)
            imgs.append(r.render(r.default_camera(azimuth=30.0), (96, 96)))
            r.release()
    finally:
        ctx.release()
    fur = np.abs(imgs[0] - imgs[0][0, 0]).max(axis=-1) > 0.02
    assert fur.mean() > 0.1                      # the torus and its fur fill the view
    np.testing.assert_array_equal(imgs[0], imgs[1])
