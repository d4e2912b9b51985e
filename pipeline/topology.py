"""Small vectorized helpers over triangle index arrays, shared by the stages."""
from __future__ import annotations

import numpy as np


def triangulate_polygons(counts: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fan-triangulate polygons given as USD/OBJ-style counts and flat indices.

    Parameters
    ----------
    counts : (p,) int
        Corners per polygon; polygons with fewer than 3 corners are dropped.
    indices : (sum(counts),) int
        Flat corner values (point indices, or any per-corner value).

    Returns
    -------
    corners : (m, 3) int64
        Positions in `indices` of each triangle's corners (index `indices[corners]` to get values).
    poly_of_tri : (m,) int64
        Which polygon each triangle came from.
    """
    counts = np.asarray(counts, dtype=np.int64)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]]) if counts.size else np.zeros(0, np.int64)
    ntri = np.maximum(counts - 2, 0)
    poly_of_tri = np.repeat(np.arange(len(counts), dtype=np.int64), ntri)
    # k-th triangle of its polygon: 0..ntri-1
    first_tri = np.concatenate([[0], np.cumsum(ntri)[:-1]]) if counts.size else np.zeros(0, np.int64)
    k = np.arange(poly_of_tri.size, dtype=np.int64) - first_tri[poly_of_tri]
    s = start[poly_of_tri]
    corners = np.stack([s, s + k + 1, s + k + 2], axis=1)
    return corners, poly_of_tri


def directed_edges(faces: np.ndarray) -> np.ndarray:
    """(3m, 2) int64: edge c of face f (corner c -> c+1) at row 3f + c."""
    f = np.asarray(faces, dtype=np.int64)
    return np.stack([f, np.roll(f, -1, axis=1)], axis=2).reshape(-1, 2)


def unique_edges(faces: np.ndarray, n_points: int) -> tuple[np.ndarray, np.ndarray]:
    """Unique undirected edges of a triangle mesh.

    Returns
    -------
    edges : (e, 2) int64
        Sorted pairs (lo, hi), ordered by key lo * n + hi.
    inverse : (3m,) int64
        Unique-edge index of each directed edge of `directed_edges(faces)`.
    """
    d = directed_edges(faces)
    lo = np.minimum(d[:, 0], d[:, 1])
    hi = np.maximum(d[:, 0], d[:, 1])
    key = lo * np.int64(max(n_points, 1)) + hi
    ukey, inverse = np.unique(key, return_inverse=True)
    n = np.int64(max(n_points, 1))
    edges = np.stack([ukey // n, ukey % n], axis=1)
    return edges, inverse.reshape(-1)


def face_areas_doubled(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m,) float64: twice the area of each triangle."""
    p = points[faces]
    return np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)


def bbox_diagonal(points: np.ndarray) -> float:
    """Length of the bounding-box diagonal (0 for no points)."""
    if len(points) == 0:
        return 0.0
    return float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
