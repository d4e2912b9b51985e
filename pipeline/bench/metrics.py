"""Measuring code of the benchmarks: image error (RMSE in linear light and a perceptual measure,
both comparing two renders of the same view over the same background) and timing.
"""
from __future__ import annotations

import time

import numpy as np
from scipy.ndimage import gaussian_filter

LUMA = np.array([0.2126, 0.7152, 0.0722])


def rmse_linear(a: np.ndarray, b: np.ndarray) -> float:
    """Root-mean-square difference of scene-linear RGB, (H, W, >=3) images."""
    d = np.asarray(a, np.float64)[..., :3] - np.asarray(b, np.float64)[..., :3]
    return float(np.sqrt(np.mean(d * d)))


def dssim(a_disp: np.ndarray, b_disp: np.ndarray, sigma: float = 1.5) -> float:
    """Structural dissimilarity (1 - SSIM) / 2 of display-encoded images in [0, 1]: 0 for equal
    images, growing with visible differences (Wang et al. 2004, Gaussian window, on luminance)."""
    x = np.asarray(a_disp, np.float64)[..., :3] @ LUMA
    y = np.asarray(b_disp, np.float64)[..., :3] @ LUMA
    c1, c2 = 0.01 ** 2, 0.03 ** 2
    mx, my = gaussian_filter(x, sigma), gaussian_filter(y, sigma)
    vx = gaussian_filter(x * x, sigma) - mx * mx
    vy = gaussian_filter(y * y, sigma) - my * my
    cxy = gaussian_filter(x * y, sigma) - mx * my
    ssim = ((2 * mx * my + c1) * (2 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2))
    return float(np.clip((1.0 - ssim.mean()) / 2.0, 0.0, 1.0))


def silhouette_growth(full: np.ndarray, skin: np.ndarray, threshold: float = 0.02) -> float:
    """How far the fur's silhouette grows past the bald skin's: coverage(full) / coverage(skin) - 1,
    of two (H, W, >=3) renders of one view over the same plain background (their corner pixel)."""
    bg = np.asarray(full)[0, 0, :3]
    cov = [(np.abs(np.asarray(img)[..., :3] - bg).max(-1) > threshold).mean() for img in (full, skin)]
    return float(cov[0] / max(cov[1], 1e-12) - 1)


def median_time(fn, runs: int):
    """(median seconds of `runs` calls after one warm-up, the last result)."""
    out = fn()
    ts = []
    for _ in range(max(runs, 1)):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def alternated(a, b, rounds: int) -> tuple[list, list]:
    """a() and b() run `rounds` times each, alternating, the order flipped each round: their
    results, round by round. One run swings by 30-40% here from one minute to the next, and the
    first run of a pair ran slower (docs/benchmarks/furcoords.md): only pairs compare."""
    xs, ys = [], []
    for i in range(rounds):
        if i % 2 == 0:
            xs.append(a())
            ys.append(b())
        else:
            ys.append(b())
            xs.append(a())
    return xs, ys


def round_ratio(xs: list, ys: list, key: str) -> float:
    """The median over rounds of x[key] / y[key], for alternated's results: each ratio within
    one round, never the ratio of two medians taken in different minutes."""
    return float(np.median([x[key] / max(y[key], 1e-9) for x, y in zip(xs, ys)]))


def loglog_slope(x, y) -> float:
    """Least-squares slope of log y against log x (the exponent of a power law)."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    ok = (x > 0) & (y > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])
