"""The stochastic hair model: each hair a curve in tile space from its root to its tip.

Tile space: x along the surface tangent T (st's s), y along B (st's t), both in tile widths
and wrapping at 1; z is height as a fraction of the fur length (0 root, 1 the outermost shell).
A hair of relative length L grows from its root (x0, y0) at z = 0 to z = L.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import HairParams


@dataclass(frozen=True)
class Hairs:
    """Per-hair attributes, all (N,) float64, in generation order (index = generation)."""

    root: np.ndarray        # (N, 2) root position in [0, 1)^2
    length: np.ndarray      # relative length L in [length_min, length_max]
    slant: np.ndarray       # radians from the normal
    azimuth: np.ndarray     # radians in the tangent plane
    curl_phase: np.ndarray
    wave_phase: np.ndarray
    clump_pull: np.ndarray  # (N, 2) vector from the root to its clump centre (nearest wrap)
    params: HairParams

    @property
    def count(self) -> int:
        return int(self.length.shape[0])

    @property
    def thinning(self) -> np.ndarray:
        """(N,) 1.0 for the first hair generated, 0.0 for the last, linear in order."""
        n = self.count
        return np.ones(1) if n == 1 else 1.0 - np.arange(n) / (n - 1)


def wrap_delta(d: np.ndarray) -> np.ndarray:
    """Wrap tile-space differences to the nearest copy: [-0.5, 0.5)."""
    return d - np.floor(d + 0.5)


def generate(p: HairParams) -> Hairs:
    """Draw every hair's attributes from the seeded generator (same params: same hairs)."""
    rng = np.random.default_rng(p.seed)
    n = p.hairs
    root = rng.random((n, 2))
    length = p.length_min + (p.length_max - p.length_min) * rng.random(n)
    spread = np.radians(p.slant_spread)
    slant = np.clip(np.radians(p.slant) + spread * rng.standard_normal(n), 0.0, np.radians(85.0))
    azimuth = np.radians(p.slant_azimuth) + spread * rng.standard_normal(n)
    curl_phase = rng.random(n) * 2 * np.pi
    wave_phase = rng.random(n) * 2 * np.pi
    centres = rng.random((p.clumps, 2))
    # nearest clump centre, through the wrap; chunked so memory stays O(chunk x clumps)
    pull = np.empty((n, 2))
    for s in range(0, n, 65536):
        d = wrap_delta(centres[None, :, :] - root[s:s + 65536, None, :])
        k = np.argmin((d * d).sum(-1), axis=1)
        pull[s:s + 65536] = d[np.arange(len(k)), k]
    return Hairs(root, length, slant, azimuth, curl_phase, wave_phase, pull, p)


def centre_and_tangent(h: Hairs, z: np.ndarray, idx: np.ndarray | None = None):
    """Position and unit tangent of hairs at heights z.

    Parameters
    ----------
    z : (k,) float, heights (fraction of fur length), each <= its hair's length
    idx : (k,) int, which hair each z belongs to (default: all hairs, one z each)

    Returns
    -------
    pos : (k, 2) float64, tile space, wrapped to [0, 1)
    tangent : (k, 3) float64, unit, in the (T, B, N) frame
    radius : (k,) float64, tile widths
    """
    p = h.params
    if idx is None:
        idx = np.arange(h.count)
    L = h.length[idx]
    s = np.clip(z / L, 0.0, 1.0)         # position along the hair, 0 root .. 1 tip
    az = h.azimuth[idx]
    dirv = np.stack([np.cos(az), np.sin(az)], 1)
    perp = np.stack([-dirv[:, 1], dirv[:, 0]], 1)
    tan_sl = np.tan(h.slant[idx]) * p.height          # sideways per unit z (tile widths)
    pos = h.root[idx] + dirv * (tan_sl * z)[:, None]
    d = dirv * tan_sl[:, None]
    if p.curl_radius > 0 and p.curl_turns > 0:
        w = 2 * np.pi * p.curl_turns
        ph = h.curl_phase[idx]
        a = w * s + ph
        pos = pos + p.curl_radius * np.stack([np.cos(a) - np.cos(ph), np.sin(a) - np.sin(ph)], 1)
        d = d + (p.curl_radius * w / L)[:, None] * np.stack([-np.sin(a), np.cos(a)], 1)
    if p.wave > 0 and p.wave_frequency > 0:
        w = 2 * np.pi * p.wave_frequency
        a = w * s + h.wave_phase[idx]
        pos = pos + perp * (p.wave * (np.sin(a) - np.sin(h.wave_phase[idx])))[:, None]
        d = d + perp * (p.wave * w * np.cos(a) / L)[:, None]
    if p.clumping > 0:
        pos = pos + h.clump_pull[idx] * (p.clumping * s)[:, None]
        d = d + h.clump_pull[idx] * (p.clumping / L)[:, None]
    t = np.concatenate([d, np.full((len(z), 1), p.height)], 1)
    # the vertical component is height > 0, so the norm never vanishes
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    radius = p.root_radius * (1.0 - p.tip_taper * s)
    return np.mod(pos, 1.0), t, radius
