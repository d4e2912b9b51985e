"""The one guarded normalize (mesh.vectors) on the hard cases: zero, tiny, huge, NaN, Inf."""
from __future__ import annotations

import numpy as np

from furpipe.mesh.vectors import unit, unit_rows


def test_unit_rows_on_hard_cases():
    v = np.array([[3.0, 4.0, 0.0],            # ordinary
                  [0.0, 0.0, 0.0],            # zero
                  [1e-160, 0.0, 1e-160],      # squares underflow: still a direction
                  [1e200, -1e200, 0.0],       # squares overflow: still a direction
                  [1.5e308, 1.5e308, 0.0],    # longer than the largest float
                  [np.nan, 1.0, 0.0],
                  [np.inf, 0.0, 0.0],
                  [1e-310, 0.0, 0.0]])        # subnormal: no longer than TOL.tiny
    u, ln = unit_rows(v)
    assert np.isfinite(u).all() and np.isfinite(ln).all()
    has = ln > 0
    assert has.tolist() == [True, False, True, True, False, False, False, False]
    np.testing.assert_allclose(np.linalg.norm(u[has], axis=1), 1.0, rtol=1e-15)
    assert (u[~has] == 0).all()
    np.testing.assert_allclose(u[0], [0.6, 0.8, 0.0])
    np.testing.assert_allclose(u[2], [2 ** -0.5, 0.0, 2 ** -0.5])
    np.testing.assert_allclose(u[3], [2 ** -0.5, -(2 ** -0.5), 0.0])
    np.testing.assert_allclose(ln[[0, 2, 3]], [5.0, 2 ** 0.5 * 1e-160, 2 ** 0.5 * 1e200], rtol=1e-15)


def test_thresholds_per_row_and_dtypes():
    v = np.array([[1e-3, 0.0], [1.0, 0.0]], np.float32)
    u, ln = unit_rows(v, np.array([1e-2, 1e-2]))
    assert u.dtype == np.float32 and ln.tolist() == [0.0, 1.0]
    assert unit([0, 0, 2]).tolist() == [0.0, 0.0, 1.0]          # integers are measured as floats
    assert unit([0.0, 0.0, 0.0]).tolist() == [0.0, 0.0, 0.0]
    assert unit_rows(np.zeros((0, 3)))[0].shape == (0, 3)


def test_row_norms_are_numpys_bit_for_bit():
    """row_norms sums the columns in np.linalg.norm's order: the same bits, in either float,
    through overflow, underflow, NaN and Inf."""
    from furpipe.mesh.vectors import row_norms
    rng = np.random.default_rng(2)
    for dt in (np.float64, np.float32):
        for d in (2, 3, 4):
            with np.errstate(all="ignore"):                # float32 overflows to Inf: a hard case too
                v = (rng.normal(size=(5000, d)) * 10.0 ** rng.integers(-200, 200, (5000, 1))).astype(dt)
                v[5] = np.nan
                v[6, 0] = np.inf
                want, got = np.linalg.norm(v, axis=1), row_norms(v)
            assert got.dtype == want.dtype and np.array_equal(got.view(np.uint8), want.view(np.uint8))


def test_cross3_is_numpys_cross_bit_for_bit():
    """cross3 does np.cross's products and differences in its order: the same bits in either
    float, through overflow, NaN and Inf; shapes it does not take go to np.cross itself."""
    from furpipe.mesh.vectors import cross3
    rng = np.random.default_rng(3)
    for dt in (np.float64, np.float32):
        with np.errstate(all="ignore"):
            a = (rng.normal(size=(4000, 3)) * 10.0 ** rng.integers(-200, 200, (4000, 1))).astype(dt)
            b = (rng.normal(size=(4000, 3)) * 10.0 ** rng.integers(-200, 200, (4000, 1))).astype(dt)
            a[7], b[8, 1] = np.nan, np.inf
            want, got = np.cross(a, b), cross3(a, b)
        assert got.dtype == want.dtype and np.array_equal(got.view(np.uint8), want.view(np.uint8))
    a = rng.normal(size=(5, 3))
    assert np.array_equal(cross3(a, a[:1]), np.cross(a, a[:1]))           # broadcast: np.cross
    assert np.array_equal(cross3(a[0], a[1]), np.cross(a[0], a[1]))        # one vector each: np.cross
    assert cross3(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0, 3)
    assert cross3(a.astype(np.float32), a).dtype == np.float64            # promoted as np.cross does
