"""Smooth extrusion normals: angle-weighted, one per position, never zero or NaN."""
from __future__ import annotations

import numpy as np

from .topology import box_centre, corner_rows, label_sums
from .vectors import cross3, row_norms, unit_rows


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit rows, ok mask): the rows that have a direction."""
    u, ln = unit_rows(v)
    return u, ln > 0


def vertex_normals(points: np.ndarray, faces: np.ndarray, up_axis: str = "Y", return_fallback: bool = False):
    """Angle-weighted vertex normals for shell and fin extrusion.

    Normals are per position, so they are never split at creases or UV seams: split normals
    would tear the shells apart at hard edges.

    Fallbacks, in order, for a vertex whose angle-weighted sum vanishes (all its faces
    degenerate, or opposite faces cancelling): the area-weighted sum of its face normals; the
    direction from the mesh centre to the vertex; the stage's up axis.

    Parameters
    ----------
    points : (n, 3) float64
    faces : (m, 3) int
    up_axis : "Y" or "Z"

    Returns
    -------
    (n, 3) float64, unit length, finite; with return_fallback, also (n,) bool: the points that
    took a fallback.
    """
    n = len(points)
    up = np.array([0.0, 0.0, 1.0]) if up_axis == "Z" else np.array([0.0, 1.0, 0.0])
    if n == 0:
        return (np.zeros((0, 3)), np.zeros(0, bool)) if return_fallback else np.zeros((0, 3))
    centre = box_centre(points)
    acc = np.zeros((n, 3))
    fn = None
    if len(faces):
        q = points - centre  # relative coordinates keep precision far from the origin
        p = list(corner_rows(q, faces))
        e = [p[(c + 1) % 3] - p[c] for c in range(3)]
        del p                # 72 MB at 1M faces, and the normals run beside the fur coordinates
        fn = cross3(e[0], -e[2])
        fu, _ = _unit(fn)
        w = np.empty((len(faces), 3, 3))
        for c in range(3):  # three corners, each vectorized over all faces
            # the angle between e[c] and -e[c - 1], without the negated copy: a cross and a dot
            # with -b are those with b negated, bit for bit (IEEE products and sums are symmetric
            # under a sign); the first corner's cross is fn itself
            a, b = e[c], e[(c + 2) % 3]
            sine = row_norms(fn if c == 0 else cross3(a, b))
            dot = np.einsum("ij,ij->i", a, b)
            ang = np.arctan2(sine, np.negative(dot, out=dot), out=sine)
            np.multiply(fu, ang[:, None], out=w[:, c])
        # every corner at once, a bincount per component over the corners' points: the sums of one
        # bincount over (point, component) pairs, in the same order, without its (m, 3, 3) index
        acc = label_sums(np.asarray(faces, np.int64).reshape(-1), w.reshape(-1, 3), n)
    out, ok = _unit(acc)
    if not ok.all():
        bad = np.flatnonzero(~ok)
        alt = np.zeros((len(bad), 3))
        if fn is not None:
            idx = (np.asarray(faces, np.int64)[:, :, None] * 3 + np.arange(3)).reshape(-1)
            area = np.bincount(idx, weights=np.repeat(fn[:, None, :], 3, axis=1).reshape(-1),
                               minlength=3 * n).reshape(n, 3)
            alt = area[bad]
        alt, ok2 = _unit(alt)
        rad, ok3 = _unit(points[bad] - centre)
        out[bad] = np.where(ok2[:, None], alt, np.where(ok3[:, None], rad, up[None, :]))
    return (out, ~ok) if return_fallback else out
