"""The one guarded normalize: rows of vectors scaled to unit length, never NaN or Inf.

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
