"""The one guarded normalize: rows of vectors scaled to unit length, never NaN or Inf; and the
row-wise norms and cross products it and the stages share.

Every stage that normalizes vectors comes here, each keeping its own threshold (where a
direction stops being one) and its own fallback for the rows that have none.
"""
from __future__ import annotations

import numpy as np

from ..params import TOL


def row_norms(v: np.ndarray) -> np.ndarray:
    """(k,) Euclidean lengths of the rows of v (k, d), in v's float dtype: column by column for
    d = 2 or 3, the same sums in the same order as np.linalg.norm(v, axis=1), so the same bits,
    3x faster (13 ms against 40 ms at 1.3M rows: numpy reduces a short axis slowly)."""
    v = np.asarray(v)
    if v.ndim != 2 or v.shape[1] not in (2, 3) or v.dtype.kind != "f":
        return np.linalg.norm(v, axis=1)
    s = v[:, 0] * v[:, 0]
    for j in range(1, v.shape[1]):
        s += v[:, j] * v[:, j]
    return np.sqrt(s, out=s)


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k, 3) row-wise cross products of a, b (k, 3) each: np.cross's arithmetic, column by
    column in the same order, so the same bits, without its axis moves and broadcasting (8x
    faster at 100k rows, 1.6x at 1M). Other shapes go to np.cross itself."""
    a, b = np.asarray(a), np.asarray(b)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape != b.shape:
        return np.cross(a, b)
    out = np.empty(a.shape, np.result_type(a, b))
    t = np.empty(len(a), out.dtype)
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):     # out_i = a_j b_k - a_k b_j
        np.multiply(a[:, j], b[:, k], out=out[:, i])
        np.multiply(a[:, k], b[:, j], out=t)
        out[:, i] -= t
    return out


def unit_rows(v: np.ndarray, tiny: float | np.ndarray = TOL.tiny) -> tuple[np.ndarray, np.ndarray]:
    """Rows of v (k, d) float scaled to unit length, and (k,) the lengths used.

    A row no longer than `tiny` (a float, or one per row), not finite, or longer than the
    largest float has no direction: it comes back zero with length 0, so `length > 0` marks
    the rows a caller may trust and `np.where((length > 0)[:, None], unit, fallback)` gives
    its fallback. Rows whose squares overflow or underflow are still measured exactly.
    """
    v = np.asarray(v)
    if v.dtype.kind != "f":
        v = v.astype(np.float64)
    with np.errstate(over="ignore", under="ignore"):
        ln = row_norms(v)
    # squares that overflowed (|v| past ~1e154) or fell near or under the smallest normal float
    # (|v| under ~1e-152: their sum loses bits): measured again scaled by the largest component;
    # only those rows, so every other row keeps its bits
    bad = np.flatnonzero(~(np.isfinite(ln) & (ln > np.sqrt(np.finfo(v.dtype).tiny) * 256)))
    if bad.size:
        vb = v[bad]
        big = np.abs(vb).max(axis=1, initial=0)
        redo = np.isfinite(vb).all(axis=1) & (big > 0)
        with np.errstate(over="ignore", under="ignore"):
            ln[bad[redo]] = np.linalg.norm(vb[redo] / big[redo, None], axis=1) * big[redo]
    ok = np.isfinite(ln) & (ln > tiny)
    ln = np.where(ok, ln, 0).astype(ln.dtype, copy=False)
    return np.divide(v, ln[:, None], out=np.zeros_like(v), where=ok[:, None]), ln


def unit(v: np.ndarray, tiny: float = TOL.tiny) -> np.ndarray:
    """One vector (d,) scaled to unit length; zero where it has no direction (see unit_rows)."""
    return unit_rows(np.asarray(v)[None, :], tiny)[0][0]
