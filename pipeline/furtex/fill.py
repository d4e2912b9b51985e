"""Hole filling before mipmaps, the mip chain, and the mip direction error that judges both.

Isidoro & Mitchell: "each unfilled pixel in the texture is replaced by a weighted average of
the filled pixels within a small kernel radius", so the texture varies smoothly and can be
down-sampled without artifacts in the lighting or the albedo offsets.
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import convolve1d

from ..mesh.vectors import unit_rows

DEFAULT_FILL_RADIUS = 1          # pixels; from docs/benchmarks: the least mip direction error of the radii and push-pull, as fast


def _gauss(radius: int) -> np.ndarray:
    x = np.arange(-radius, radius + 1, dtype=np.float64)
    k = np.exp(-0.5 * (x / max(radius / 2.0, 0.5)) ** 2)
    return (k / k.sum()).astype(np.float32)


def _blur(a: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Separable wrapped blur over the last two (image) axes of a (..., H, W) array.

    Both passes run along the contiguous axis (a transpose between them): a pass along rows of
    a C-ordered stack is 4-5x slower (measured).
    """
    b = convolve1d(a, k, axis=-1, mode="wrap")
    b = np.ascontiguousarray(np.swapaxes(b, -1, -2))
    b = convolve1d(b, k, axis=-1, mode="wrap")
    return np.ascontiguousarray(np.swapaxes(b, -1, -2))


def _sum2(a: np.ndarray) -> np.ndarray:
    """2x2 sums over the last two axes (odd sizes wrap their last row/column onto the first)."""
    H, W = a.shape[-2:]
    if H % 2:
        a = np.concatenate([a, a[..., :1, :]], axis=-2)
    if W % 2:
        a = np.concatenate([a, a[..., :1]], axis=-1)
    H, W = a.shape[-2:]
    return a.reshape(*a.shape[:-2], H // 2, 2, W // 2, 2).sum(axis=(-3, -1))


def _fill_layer(layer: np.ndarray, covered: np.ndarray, fill_ch: list[int], dir_pos: list[int],
                k: np.ndarray) -> None:
    """Fill one (H, W, C) layer in place (see fill_holes); it has at least one covered pixel.

    dir_pos : positions of dir.x/y/z within fill_ch.
    """
    mask = covered.astype(np.float32)
    num = np.moveaxis(layer[..., fill_ch], -1, 0) * mask[None]       # (k, H, W)
    I0, J0 = np.nonzero(~covered)
    res = np.empty((I0.size, len(fill_ch)), np.float32)
    left = np.arange(I0.size)
    scale = 1
    while left.size:
        den_b = _blur(mask, k)
        num_b = _blur(num, k)
        ci_, cj_ = I0[left] // scale, J0[left] // scale
        d = den_b[ci_, cj_]
        ok = d > 1e-6
        res[left[ok]] = (num_b[:, ci_[ok], cj_[ok]] / d[ok][None]).T
        left = left[~ok]
        if min(mask.shape) <= 1:
            break
        mask, num, scale = _sum2(mask), _sum2(num), scale * 2
    dv = res[:, dir_pos]
    dv, n = unit_rows(dv)
    res[:, dir_pos] = np.where((n > 0)[:, None], dv, np.array([0, 0, 1], np.float32))
    sub = layer[I0, J0]
    sub[:, fill_ch] = res
    layer[I0, J0] = sub


def fill_holes(img: np.ndarray, channels: tuple[str, ...], radius: int = DEFAULT_FILL_RADIUS) -> np.ndarray:
    """Fill uncovered pixels of one image or a stack of layers.

    Parameters
    ----------
    img : (..., H, W, C) float32, channel names in `channels` (must include coverage, opacity
        and dir.x/y/z)
    radius : kernel radius in pixels

    Every pixel with coverage 0 takes, in every channel but opacity and coverage, the
    Gaussian-weighted average of covered pixels within `radius` (the tile wraps). A hole with
    no covered pixel in reach takes the same weighted average at the first coarser scale (2x2
    sums of value x coverage and of coverage, blurred by the same kernel) that has one: the
    radius doubles per scale. A layer with no covered pixel at all takes the nearest lower
    layer's filled values, or dir = (0, 0, 1), src = 0, thinning = 0 when there is none.
    Directions are renormalized; one that averages to zero length becomes (0, 0, 1).

    Returns a new (..., H, W, C) float32 array.
    """
    ci = {c: i for i, c in enumerate(channels)}
    lead = img.shape[:-3]
    H, W, C = img.shape[-3:]
    a = img.reshape(-1, H, W, C).astype(np.float32, copy=True)
    fill_ch = [i for c, i in ci.items() if c not in ("opacity", "coverage")]
    k = _gauss(max(1, int(radius)))
    covered = a[..., ci["coverage"]] > 0
    empty = ~covered.any(axis=(1, 2))
    dir_pos = [fill_ch.index(ci[c]) for c in ("dir.x", "dir.y", "dir.z")]
    for li in np.flatnonzero(~empty):   # per layer: its planes stay in cache (2-3x faster here)
        _fill_layer(a[li], covered[li], fill_ch, dir_pos, k)
    default = np.zeros(len(fill_ch), np.float32)
    default[fill_ch.index(ci["dir.z"])] = 1.0
    for li in np.flatnonzero(empty):  # only layers without one covered pixel: a few at most
        # layers are done bottom-up, so the one below is filled (really, or by this rule)
        a[li][..., fill_ch] = a[li - 1][..., fill_ch] if li > 0 else default
    return a.reshape(*lead, H, W, C)


def mip_chain(img: np.ndarray) -> list[np.ndarray]:
    """Box-filtered mips (2x2 averages, as GL's generateMipmap does) of (..., H, W, C).

    Level 0 is the input; an odd row or column is dropped before halving. Values are plain
    averages (directions are not renormalized, as a GPU's are not).
    """
    levels = [img.astype(np.float32)]
    cur = levels[0]
    while min(cur.shape[-3], cur.shape[-2]) > 1:
        H, W = cur.shape[-3] // 2 * 2, cur.shape[-2] // 2 * 2
        c = cur[..., :H, :W, :]
        c = c.reshape(*c.shape[:-3], H // 2, 2, W // 2, 2, c.shape[-1]).mean(axis=(-4, -2))
        levels.append(c.astype(np.float32))
        cur = c
    return levels
