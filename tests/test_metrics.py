"""The measuring code of the speed-against-error benchmarks, tested itself (not timings)."""
from __future__ import annotations

import numpy as np

from furpipe.bench.metrics import dssim, rmse_linear


def test_zero_for_identical_images():
    img = np.random.default_rng(0).random((32, 32, 3))
    assert rmse_linear(img, img) == 0.0 and dssim(img, img) < 1e-12


def test_grow_with_a_known_perturbation():
    rng = np.random.default_rng(1)
    img = np.clip(gaussian_blobs(rng), 0, 1)
    noise = rng.standard_normal(img.shape)
    errs = [(rmse_linear(img, img + s * noise), dssim(img, np.clip(img + s * noise, 0, 1))) for s in (0.01, 0.03, 0.1)]
    assert all(a[0] < b[0] and a[1] < b[1] for a, b in zip(errs, errs[1:]))
    np.testing.assert_allclose(errs[0][0], 0.01, rtol=0.1)      # RMSE of N(0, s^2) noise is s


def test_symmetric():
    rng = np.random.default_rng(2)
    a, b = rng.random((16, 16, 3)), rng.random((16, 16, 3))
    assert rmse_linear(a, b) == rmse_linear(b, a) and abs(dssim(a, b) - dssim(b, a)) < 1e-12


def gaussian_blobs(rng):
    y, x = np.mgrid[0:48, 0:48] / 48.0
    img = np.zeros((48, 48, 3))
    for _ in range(6):
        cx, cy, r = rng.random(3)
        img += np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (0.02 + 0.05 * r))[..., None] * rng.random(3)
    return img


def test_pareto_front_keeps_only_the_unbeaten_cheapest_first():
    from furpipe.bench.report import pareto_front
    cost = [5.0, 1.0, 3.0, 2.0, 4.0]
    err = [0.1, 0.9, 0.4, 0.95, 0.5]          # (2, 0.95) is beaten by (1, 0.9); (4, 0.5) by (3, 0.4)
    assert pareto_front(cost, err) == [1, 2, 0]


def test_knee_is_the_cheapest_within_tolerance_of_the_best():
    from furpipe.bench.report import knee
    cost, err = [1, 2, 4, 8], [0.30, 0.212, 0.205, 0.200]
    assert knee(cost, err, 0.05) == 2 and knee(cost, err, 0.10) == 1 and knee(cost, err, 0.0) == 3


def test_loglog_slope_recovers_a_power_law_and_refuses_too_few_points():
    from furpipe.bench.metrics import loglog_slope
    x = np.array([1e4, 3e4, 1e5, 1e6])
    assert abs(loglog_slope(x, 3.0 * x ** 1.5) - 1.5) < 1e-9
    assert np.isnan(loglog_slope([1.0], [2.0])) and np.isnan(loglog_slope([1.0, 2.0], [0.0, 1.0]))
