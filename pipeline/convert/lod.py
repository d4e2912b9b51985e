"""Levels of detail (FUR-SCHEMA.md v3): coarser face sets over the mesh's own points, each with
its own fins, so skins, blend shapes and time-sampled points carry over unchanged.

The simplifier is meshoptimizer's `simplify` (Kapoulkine's quadric collapse that keeps the
original vertices, which a level over the same points needs). It runs over the mesh's distinct
(point, st, fur:st) corners, the vertices a renderer uploads, so every seam of either coordinate
set splits vertices there and stays a seam; open boundaries are locked. Each level records the
error meshoptimizer reports, in object-space units, so a renderer can draw the coarsest level
whose error is under what a pixel shows. docs/benchmarks/lod.md compares it with pymeshlab's
quadric collapse.
"""
from __future__ import annotations

import numpy as np

from ..furapi import FinArrays, LodLevel
from ..mesh.data import MeshData
from ..mesh.topology import gpu_vertices, morton_codes, quantize_box, stable_order
from .fins import build_fins

LOD_RATIOS = (0.25, 0.0625)      # each level's target share of the faces
LOD_TARGET_ERROR = 0.05          # relative to the mesh's extent: a level may stray no further
MIN_REDUCTION = 0.8              # a level keeping more than this share of the faces is not written


def build_levels(mesh: MeshData, fur_st_indices: np.ndarray | None, fin_tiling: float,
                 ratios=LOD_RATIOS) -> list[LodLevel]:
    """The coarser levels of a triangle mesh (points (n, 3), faces (m, 3), st indices (m, 3) or
    None; fur_st_indices (m, 3), or None where the fur uses st), coarsest last; fewer where a level
    would not reduce. Only where fur:st's seams split a point's corners, and in which order,
    counts: furcoords.seam_labels serve for fur_st_indices, and give the same levels."""
    import meshoptimizer as mo
    faces = np.asarray(mesh.faces, np.int64).reshape(-1, 3)
    m = len(faces)
    if m < 64:
        return []
    st_idx = mesh.st_indices if mesh.has_st else None
    # the coordinate sets whose seams split vertices: fur:st only where the fur has its own (no
    # second unique over the corners where it is st, 0.4 s at 1.3M faces)
    sets = [ix for ix in (st_idx, fur_st_indices) if ix is not None] or [np.zeros_like(faces)]
    vp, *_, tris = gpu_vertices(faces, *sets)
    del _
    corner_of = np.empty(len(vp), np.int64)
    corner_of[tris.reshape(-1)] = np.arange(3 * m)     # one base corner per vertex
    pos = np.take(mesh.points, vp, axis=0).astype(np.float32)
    if not np.isfinite(pos).all():
        return []
    # The simplifier gets its vertices along a Morton curve and the faces by their least vertex
    # there: its passes then walk memory in order. A mesh whose numbering jumps about (a
    # subdivided one: the blob) took 2.5x as long in the order it came (3.4 s against 1.4 s at
    # 1.3M faces). The levels keep the base corners, mapped back through corner_of. Ties keep their
    # order, so every machine gets the same levels.
    order = stable_order(morton_codes(quantize_box(pos)))
    rank = np.empty(len(order), np.uint32)
    rank[order] = np.arange(len(order), dtype=np.uint32)
    pos = np.take(pos, order, axis=0)
    corner_of = np.take(corner_of, order)
    tri = np.take(rank, tris)
    del vp, tris, rank, order                # this runs beside the writer: hold no more than it needs
    first = stable_order(np.minimum(np.minimum(tri[:, 0], tri[:, 1]), tri[:, 2]))
    idx = np.take(tri, first, axis=0).reshape(-1)
    del tri, first
    scale = float(mo.simplify_scale(pos))
    out, last, error = [], 3 * m, 0.0
    for ratio in ratios:
        # each level simplifies the one before (a cascade: 1.3M faces take 1.4 s to the first
        # level, the second then a quarter of that); its error bound is the errors' sum
        dst = np.zeros_like(idx)
        err = np.zeros(1, np.float32)
        n = int(mo.simplify(dst, idx, pos, target_index_count=max(3, int(3 * m * ratio) // 3 * 3),
                            target_error=LOD_TARGET_ERROR, options=mo.SIMPLIFY_LOCK_BORDER, result_error=err))
        if n < 3 or n > MIN_REDUCTION * last:
            continue
        idx = np.ascontiguousarray(dst[:n])
        corners = np.take(corner_of, idx)
        lf = np.take(faces.reshape(-1), corners).reshape(-1, 3)
        keep = (lf[:, 0] != lf[:, 1]) & (lf[:, 1] != lf[:, 2]) & (lf[:, 0] != lf[:, 2])
        corners = corners.reshape(-1, 3)[keep].reshape(-1)
        lf = lf[keep]
        f = build_fins(mesh.points, lf, mesh.st if mesh.has_st else None,
                       st_idx.reshape(-1)[corners].reshape(-1, 3) if mesh.has_st else None, fin_tiling)
        step = float(err[0]) * scale
        error += step if np.isfinite(step) else 0.0
        out.append(LodLevel(corners, error, FinArrays(f.edges, f.faces, f.st, f.albedo_dudv)))
        last = len(corners)
    return out
