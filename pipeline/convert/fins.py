"""Fins: one per unique undirected edge, with seam-aware st and per-fin albedo du/dv.

Rules (FUR-SCHEMA.md):
- `edges[i]` is oriented as the edge runs in `faces[i, 0]`'s winding;
- `faces[i]` are the first two faces (in face order) that use the edge, -1 for a boundary;
  an edge with 3+ faces (non-manifold) keeps its first two: fins fade by the angle between
  those two faces' normals, and the rest are ignored;
- `st[2i], st[2i+1]` are the st of the edge's ends as seen from `faces[i, 0]`;
- `albedo_dudv[i] = (st[2i+1] - st[2i]) / (length_i * fin_tiling)`, and 0 where the
  edge has zero length (never a division by zero).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..furapi import fin_albedo_dudv
from ..mesh.topology import sorted_edges


@dataclass(frozen=True)
class FinData:
    """Fin arrays, as written to `fur:fin*`.

    edges : (e, 2) int64; faces : (e, 2) int64; st : (2e, 2) float64;
    albedo_dudv : (e, 2) float64; lengths : (e,) float64 (derived, not written).
    """

    edges: np.ndarray
    faces: np.ndarray
    st: np.ndarray
    albedo_dudv: np.ndarray
    lengths: np.ndarray

    @property
    def count(self) -> int:
        return int(self.edges.shape[0])

    def subset(self, keep: np.ndarray) -> "FinData":
        k2 = np.repeat(keep, 2)
        return FinData(self.edges[keep], self.faces[keep], self.st[k2], self.albedo_dudv[keep],
                       self.lengths[keep])


def build_fins(points: np.ndarray, faces: np.ndarray, st: np.ndarray, st_indices: np.ndarray,
               fin_tiling: float, edges=None) -> FinData:
    """Build the fin arrays of a triangle mesh.

    Parameters
    ----------
    points : (n, 3) float64
    faces : (m, 3) int
    st : (k, 2) float, or None for a mesh without albedo st (then finSt and du/dv are 0: the
        albedo is uniform)
    st_indices : (m, 3) int, or None
    fin_tiling : repeats of the fin texture per stage unit of edge length (> 0)
    edges : sorted_edges(faces, len(points)), where the caller has them

    Returns
    -------
    FinData
    """
    m = len(faces)
    if st is None or st_indices is None:
        st, st_indices = np.zeros((1, 2)), np.zeros((m, 3), np.int64)
    if m == 0:
        z = np.zeros((0, 2), np.int64)
        return FinData(z, z.copy(), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
    # One stable sort gives everything: groups of equal keys, in face order within a group.
    a, b, key, order = edges if edges is not None else sorted_edges(faces, len(points))
    ks = key[order]
    newgrp = np.empty(len(ks), bool)
    newgrp[0] = True
    np.not_equal(ks[1:], ks[:-1], out=newgrp[1:])
    start = np.flatnonzero(newgrp)
    e = len(start)
    nxt_start = np.empty(e, np.int64)
    nxt_start[:-1] = start[1:]
    nxt_start[-1] = len(ks)
    row0 = order[start]
    second = order[np.minimum(start + 1, len(ks) - 1)]
    row1 = np.where(nxt_start - start >= 2, second, -1)
    # contiguous 1-D index arrays and np.take: strided fancy indexing costs twice as much here
    e0 = np.take(a, row0)
    e1 = np.take(b, row0)
    face0 = row0 // 3
    nxt = face0 * 3 + (row0 - face0 * 3 + 1) % 3
    si = np.asarray(st_indices, np.int64).reshape(-1)
    s0 = np.take(st, np.take(si, row0), axis=0)
    s1 = np.take(st, np.take(si, nxt), axis=0)
    edges = np.stack([e0, e1], axis=1)
    fin_faces = np.stack([face0, np.where(row1 >= 0, row1 // 3, -1)], axis=1)
    fin_st = np.stack([s0, s1], axis=1).reshape(-1, 2)
    dudv, length = fin_albedo_dudv(points, e0, e1, s0, s1, fin_tiling)     # 0 for zero-length edges
    return FinData(edges, fin_faces, fin_st, dudv, length)


def bald_fins(fins: FinData, density: np.ndarray) -> np.ndarray:
    """(e,) bool: fins whose both ends sample density 0 in a density map.

    density : (h, w) float, picture order (row 0 = top, t = 1), sampled nearest, clamped to
        the edge like the albedo it comes from (albedo st does not repeat).
    """
    h, w = density.shape
    s = fins.st
    col = np.clip(np.floor(s[:, 0] * w), 0, w - 1).astype(np.int64)
    row = np.clip(np.floor((1.0 - s[:, 1]) * h), 0, h - 1).astype(np.int64)
    d = density[row, col].reshape(-1, 2)
    return (d <= 0).all(axis=1)
