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
