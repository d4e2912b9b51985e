"""The contract in code: FurParams and FinArrays against a real USD stage; the shared helpers."""
from __future__ import annotations

import numpy as np
import pytest

import furpipe  # noqa: F401 - registers FurAPI
from furpipe import furapi as fa
from furpipe.errors import InputError


_STAGES = []      # a prim lives as long as its stage


def _prim():
    from pxr import Usd, UsdGeom
    stage = Usd.Stage.CreateInMemory()
    _STAGES.append(stage)
    prim = UsdGeom.Mesh.Define(stage, "/m").GetPrim()
    prim.AddAppliedSchema(fa.API)
    return prim


def test_fallbacks_come_from_the_schema():
    from pxr import Usd
    d = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition("FurAPI")
    for field, name in fa.ATTRIBUTE_OF.items():
        v = d.GetAttributeFallbackValue(name)
        want = None if v is None else (tuple(v) if hasattr(v, "__len__") else v)
        assert getattr(fa.FurParams.defaults(), field) == (pytest.approx(want) if want is not None else None)


def test_write_omits_fallbacks_and_zero_is_a_value():
    prim = _prim()
    p = fa.FurParams.defaults(length=0.05, fin_tiling=3.0, wind_frequency=0.0, density=0.0, wind=(0.1, 0.0, 0.0))
    p.write(prim)
    authored = {a.GetName() for a in prim.GetAuthoredAttributes()}
    assert authored == {fa.LENGTH, fa.FIN_TILING, fa.WIND_FREQUENCY, fa.DENSITY, fa.WIND}
    back = fa.FurParams.read(prim)
    assert back.wind_frequency == 0.0 and back.density == 0.0
    assert back.length == pytest.approx(0.05) and back.wind == pytest.approx((0.1, 0.0, 0.0))
    assert back.shell_count == 16 and back.gravity == (0.0, 0.0, 0.0)     # unauthored: the fallbacks


def test_read_of_an_unregistered_prim_takes_the_fallbacks():
    from pxr import Usd
    stage = Usd.Stage.CreateInMemory()
    prim = stage.DefinePrim("/x", "Mesh")            # no FurAPI: nothing authored, nothing defined
    assert fa.FurParams.read(prim) == fa.FurParams.defaults()


def test_a_value_that_is_not_a_number_is_input_error():
    from pxr import Sdf, Usd
    stage = Usd.Stage.CreateInMemory()
    prim = stage.DefinePrim("/x", "Mesh")     # without FurAPI USD lets a layer hold any type
    prim.CreateAttribute(fa.LENGTH, Sdf.ValueTypeNames.String).Set("long")
    with pytest.raises(InputError, match="fur:length"):
        fa.FurParams.read(prim)


def test_fin_arrays_round_trip():
    prim = _prim()
    e = np.array([[0, 1], [1, 2]])
    a = fa.FinArrays(e, np.array([[0, -1], [0, 1]]), np.arange(8.0).reshape(4, 2) / 8, np.ones((2, 2)) * 0.5)
    a.write(prim)
    b = fa.FinArrays.read(prim)
    np.testing.assert_array_equal(b.edges, e)
    np.testing.assert_array_equal(b.faces, a.faces)
    np.testing.assert_allclose(b.st, a.st)
    np.testing.assert_allclose(b.dudv, a.dudv)
    assert fa.FinArrays.read(_prim()).edges is None


def test_edge_keys_are_symmetric_and_match_unique_edges():
    from furpipe.mesh.topology import directed_edges, edge_keys, unique_edges
    rng = np.random.default_rng(3)
    faces = rng.integers(0, 40, (200, 3))
    a, b = directed_edges(faces)
    np.testing.assert_array_equal(edge_keys(a, b, 40), edge_keys(b, a, 40))
    edges, inv = unique_edges(faces, 40)
    np.testing.assert_array_equal(edge_keys(edges[inv, 0], edges[inv, 1], 40), edge_keys(a, b, 40))


def test_st_gradients_of_a_known_map_and_a_degenerate_one():
    from furpipe.mesh.topology import st_gradients
    pts = np.array([[0.0, 0, 0], [2, 0, 0], [0, 3, 0]])
    faces = np.array([[0, 1, 2], [0, 1, 2]])
    st = np.array([[[0.0, 0], [1, 0], [0, 1]], [[0.0, 0], [1, 0], [2, 0]]])   # second: zero st area
    ds, dt = st_gradients(pts, faces, st)
    np.testing.assert_allclose(ds[0], [2, 0, 0])
    np.testing.assert_allclose(dt[0], [0, 3, 0])
    assert np.all(ds[1] == 0) and np.all(dt[1] == 0) and np.isfinite(ds).all()


def test_finite_params_take_the_fallback_for_nan_and_inf_only():
    p = fa.FurParams.defaults(length=float("nan"), tiling=float("inf"), density=0.0, gravity=(0.0, float("nan"), 0.0))
    q = p.finite()
    fb = fa.FurParams.defaults()
    assert q.length == fb.length and q.tiling == fb.tiling and q.gravity == fb.gravity
    assert q.density == 0.0                          # zero is a value, not a defect
    assert fb.finite() is fb                         # nothing to replace: the same object
