"""Decimal numbers in text, parsed with numpy over the bytes: no Python loop over the numbers.

np.fromstring reads a float in about 330 ns here (through Python's correctly rounding dtoa,
taking the GIL back for each one) but an integer in about 30 ns. So a plain decimal, a sign,
at most 15 digits and at most one point, is read as the integer of its digits M (the point
removed) and divided by 10^k, k its digits after the point: Clinger's fast path (1990). M and
10^k are exact float64 values (M < 10^15 < 2^53) and one division rounds correctly, so every
bit equals what a correctly rounding strtod gives; a '-' is applied after, so "-0.0" keeps its
sign. OBJ writers print 6-9 digits, so nearly every number takes it. The rest (an exponent,
more digits, nan, inf, a malformed token) are handed to np.fromstring as floats, one string of
them (a chunk's whole text where they are most of it), which is also where a token that is not a
number is refused.
"""
from __future__ import annotations

import warnings

import numpy as np

_MAX_DIGITS = 15                 # 10^15 < 2^53: M converts to float64 exactly
_POW10 = 10.0 ** np.arange(_MAX_DIGITS + 1)
_CHUNK = 1 << 19                 # tokens at a time: about 5 MB of text
_SP, _NL, _D0, _DOT, _MINUS, _PLUS = 32, 10, 48, 46, 45, 43
_BLANK, _DIGIT, _POINT, _SIGN, _OTHER = range(5)
_CLASS = np.full(256, _OTHER, np.uint8)        # each byte's class: one lookup, one byte per byte
_CLASS[[_SP, _NL]] = _BLANK
_CLASS[_D0:_D0 + 10] = _DIGIT
_CLASS[_DOT] = _POINT
_CLASS[[_MINUS, _PLUS]] = _SIGN


def parse_floats(text: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, int]:
    """(t,) float64: the numbers at the token byte ranges [starts[i], ends[i]) of text (uint8;
    (t,) int64, ascending; tokens separated by blanks and newlines, and nothing else between
    them, text ending in one). Returns (values, how many took the fast path). Raises
    ValueError(i), i the index of a token near the first one that is not a number."""
    t = len(starts)
    v = np.empty(t)
    slow, fast = [], 0
    for c0 in range(0, t, _CHUNK):          # chunks: the per-byte temporaries stay a few MB
        c1 = min(t, c0 + _CHUNK)
        lo, hi = int(starts[c0]), int(ends[c1 - 1]) + 1
        v[c0:c1], idx, n = _fast(text[lo:hi], starts[c0:c1] - lo, ends[c0:c1] - lo)
        slow.append(idx + c0)
        fast += n
    idx = np.concatenate(slow) if slow else np.zeros(0, np.int64)
    if len(idx):
        v[idx] = _floats(text, starts[idx], ends[idx], idx)
    return v, fast


def _fast(b, starts, ends):
    """The fast path over one chunk: (values (t,), the tokens it left (k,) int64, their values
    unset, how many it took)."""
    t = len(starts)
    L = ends - starts
    cls = np.take(_CLASS, b)
    # tokens off the fast path: a byte other than digits, '.', signs; a sign after the first
    # byte; two points; no digit; too many digits
    sg = np.flatnonzero(cls == _SIGN)
    odd = np.concatenate([np.flatnonzero(cls == _OTHER), sg[(sg > 0) & (cls[np.maximum(sg - 1, 0)] != _BLANK)]])
    slow = np.zeros(t, bool)
    slow[np.searchsorted(starts, odd, side="right") - 1] = True
    keep = cls != _POINT
    del cls, sg, odd
    dots = np.flatnonzero(~keep)
    dot_tok = np.searchsorted(starts, dots, side="right") - 1
    n_dot = np.bincount(dot_tok, minlength=t)
    lead = np.take(b, starts)
    neg = lead == _MINUS
    n_digits = L - n_dot - (neg | (lead == _PLUS))
    slow |= (n_dot > 1) | (n_digits < 1) | (n_digits > _MAX_DIGITS)
    if 2 * np.count_nonzero(slow) > t:
        # mostly numbers off the fast path (a writer's repr: 17 digits, exponents): the chunk's
        # text as floats, whole. read_text reads all of it or nothing, so t values are the
        # t tokens' own; otherwise on, token by token, to find the one that is not a number
        vals = read_text(b.tobytes(), np.float64)
        if len(vals) == t:
            return vals, np.zeros(0, np.int64), 0
    # k: the digits after the point (of a token's one point: the last one, where it has one)
    point = np.full(t, -1, np.int64)
    point[dot_tok] = dots
    k = np.where(point >= 0, ends - 1 - point, 0)
    # the integers: the points dropped, each slow token reduced to "0"
    idx = np.flatnonzero(slow)
    if len(idx):
        b = b.copy()
        sl = L[idx]
        off = np.arange(int(sl.sum())) - np.repeat(np.cumsum(sl) - sl, sl)
        b[np.repeat(starts[idx], sl) + off] = _SP
        b[starts[idx]] = _D0
        keep[np.repeat(starts[idx], sl) + off] = True
    m = read_text(b[keep].tobytes(), np.int64)
    if len(m) != t:                  # cannot happen for the tokens kept; leave them all to fromstring
        return np.zeros(t), np.arange(t), 0
    v = np.abs(m).astype(np.float64) / _POW10[np.minimum(k, _MAX_DIGITS)]
    return np.where(neg, -v, v), idx, t - len(idx)


def _floats(text, s, e, idx):
    """np.fromstring over the tokens [s, e), one string of them. Where it fails, a bisection over
    prefixes finds the first token that is not a number: ValueError(its index in idx's terms)."""
    L = e - s
    total = int(L.sum())
    pos = np.zeros(len(L), np.int64)
    np.cumsum(L[:-1] + 1, out=pos[1:])
    off = np.arange(total) - np.repeat(pos - np.arange(len(L)), L)     # each byte's place in its token
    buf = np.full(total + len(L), _SP, np.uint8)
    buf[np.repeat(pos, L) + off] = text[np.repeat(s, L) + off]
    vals = read_text(buf.tobytes(), np.float64)
    if len(vals) == len(idx):
        return vals
    lo, hi = 0, len(idx)                 # the first lo tokens read; the first hi do not
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if len(read_text(buf[: pos[mid - 1] + L[mid - 1]].tobytes(), np.float64)) == mid:
            lo = mid
        else:
            hi = mid
    raise ValueError(int(idx[hi - 1]))


def read_text(text: bytes, dtype) -> np.ndarray:
    """np.fromstring's numbers (dtype) of all of text, blank-separated, or none: numpy 2 raises
    where it cannot read to the end, and numpy 1's warning that it stopped early is raised here
    too. The one place the reader calls np.fromstring."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        try:
            return np.fromstring(text, dtype=dtype, sep=" ")  # noqa: NPY201 (text mode is supported)
        except (ValueError, DeprecationWarning):
            return np.zeros(0, dtype)
