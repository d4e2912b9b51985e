"""Rasterize the hair model into shell layers and the fin texture.

Images are in picture order: row 0 is the top (t near 1), as the files store them and as
UsdUVTexture reads them. A pixel (row i, column j) has st ((j + 0.5) / W, 1 - (i + 0.5) / H).

Overlap rule: where hairs overlap, the hair generated last (lowest `thinning`) owns the
pixel. It is the hair that survives the most thinning, so at any density every hair that is
drawn keeps all of its pixels; the rule depends only on generation order, so it is
deterministic.
"""
from __future__ import annotations

import numpy as np

from ..furapi import FIN_CHANNELS, SHELL_CHANNELS   # the contract's channel order
from .hairs import Hairs, centre_and_tangent, wrap_delta


def _resolve(n_pix: int, pix: np.ndarray, hid: np.ndarray) -> np.ndarray:
    """(k,) bool: samples whose hair owns their pixel (highest hair index wins)."""
    win = np.full(n_pix, -1, np.int64)
    np.maximum.at(win, pix, hid)
    return win[pix] == hid


def shell_layers(h: Hairs) -> np.ndarray:
    """All shell layers.

    Returns
    -------
    (L, R, R, 8) float32, channels SHELL_CHANNELS, picture order. Uncovered pixels are 0
    (hole filling comes later).
    """
    p = h.params
    R, L = p.resolution, p.shells
    out = np.zeros((L, R * R, len(SHELL_CHANNELS)), np.float32)
    thin = h.thinning
    for k in range(L):  # one vectorized pass per layer (a handful), never per hair or pixel
        z = (k + 1) / L
        # a hair's end rounds to the nearest shell: it is drawn where it reaches half a layer
        # below this one, at its tip height if that is lower
        alive = np.flatnonzero(h.length >= (k + 0.5) / L)
        if alive.size == 0:
            continue
        pos, tan, rad = centre_and_tangent(h, np.minimum(z, h.length[alive]), alive)
        r_px = rad * R
        S = int(np.ceil(r_px.max() + 0.5))
        o = np.arange(-S, S + 1)
        oi, oj = [a.ravel() for a in np.meshgrid(o, o, indexing="ij")]
        cx = pos[:, 0] * R - 0.5
        cy = (1.0 - pos[:, 1]) * R - 0.5
        J = np.rint(cx)[:, None] + oj[None, :]
        I = np.rint(cy)[:, None] + oi[None, :]
        dist = np.hypot(J - cx[:, None], I - cy[:, None])
        alpha = np.clip(r_px[:, None] + 0.5 - dist, 0.0, 1.0)
        hit = alpha > 0
        local = np.broadcast_to(np.arange(alive.size)[:, None], hit.shape)[hit]
        Jm = np.mod(J[hit], R).astype(np.int64)
        Im = np.mod(I[hit], R).astype(np.int64)
        pix = Im * R + Jm
        a = alpha[hit]
        own = _resolve(R * R, pix, alive[local])
        pix, local, a, Jm, Im = pix[own], local[own], a[own], Jm[own], Im[own]
        sp = np.stack([(Jm + 0.5) / R, 1.0 - (Im + 0.5) / R], 1)
        src = wrap_delta(h.root[alive[local]] - sp)
        layer = out[k]
        layer[pix, 0:3] = tan[local]
        layer[pix, 3] = a
        layer[pix, 4:6] = src
        layer[pix, 6] = thin[alive[local]]
        layer[pix, 7] = 1.0
    return out.reshape(L, R, R, len(SHELL_CHANNELS))


def fin_slab_hairs(h: Hairs) -> np.ndarray:
    """Indices of the hairs in the fin's slab: roots within fin_slab / 2 of y = 0.5."""
    return np.flatnonzero(np.abs(h.root[:, 1] - 0.5) < h.params.fin_slab / 2)


def fin_texture(h: Hairs) -> np.ndarray:
    """The fin texture: the hairs of a slab seen from the side.

    u runs along the edge (tile x, wrapping), v from the root (0, bottom row) to the tip (1,
    top row). A hair's cross-section in a row is its tube cut horizontally: radius / cos(tilt).

    Returns
    -------
    (Hf, Wf, 7) float32, channels FIN_CHANNELS, picture order.
    """
    p = h.params
    W, H = p.fin_width, p.fin_height
    out = np.zeros((H * W, len(FIN_CHANNELS)), np.float32)
    slab = fin_slab_hairs(h)
    if slab.size == 0:
        return out.reshape(H, W, len(FIN_CHANNELS))
    z_rows = 1.0 - (np.arange(H) + 0.5) / H                 # row i sits at height z
    reach = h.length[slab][None, :] >= z_rows[:, None]
    row, col = np.nonzero(reach)
    hid = slab[col]
    z = z_rows[row]
    pos, tan, rad = centre_and_tangent(h, z, hid)
    cos_tilt = tan[:, 2] / np.maximum(np.hypot(tan[:, 0], tan[:, 2]), 1e-12)
    r_px = rad / np.maximum(cos_tilt, 1e-3) * W
    S = int(np.ceil(r_px.max() + 0.5))
    o = np.arange(-S, S + 1)
    cx = pos[:, 0] * W - 0.5
    J = np.rint(cx)[:, None] + o[None, :]
    alpha = np.clip(r_px[:, None] + 0.5 - np.abs(J - cx[:, None]), 0.0, 1.0)
    hit = alpha > 0
    smp = np.broadcast_to(np.arange(len(hid))[:, None], hit.shape)[hit]
    Jm = np.mod(J[hit], W).astype(np.int64)
    pix = row[smp] * W + Jm
    a = alpha[hit]
    own = _resolve(H * W, pix, hid[smp])
    pix, smp, a, Jm = pix[own], smp[own], a[own], Jm[own]
    t = tan[smp]
    out[pix, 0] = t[:, 0]          # along the edge
    out[pix, 1] = t[:, 2]          # up the fin
    out[pix, 2] = t[:, 1]          # out of the fin's plane
    out[pix, 3] = a
    out[pix, 4] = wrap_delta(h.root[hid[smp], 0] - (Jm + 0.5) / W)
    out[pix, 5] = h.thinning[hid[smp]]
    out[pix, 6] = 1.0
    return out.reshape(H, W, len(FIN_CHANNELS))
