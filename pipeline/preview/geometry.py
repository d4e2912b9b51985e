"""CPU side of the preview: GPU vertex layout, tangent frames and fin quads, all vectorized.

These are derived from the asset cheaply, so the asset does not store them.
"""
from __future__ import annotations

import numpy as np

from ..params import TOL
from ..mesh.topology import face_normals, normal_frames, st_gradients
from ..mesh.vectors import cross3, unit_rows


def st_jacobian(st, st_indices, fur_st, fur_st_indices, tris, n_verts: int) -> np.ndarray:
    """(v, 4) float32 d(st)/d(fur:st) per GPU vertex, columns (d st/d u, d st/d v): how an offset
    in the fur's coordinates moves in the albedo's, for colour sourcing (FUR-SCHEMA v2).

    Per face J = E_st E_fur^-1 (E: the face's two edge vectors in each coordinate set); per GPU
    vertex the mean of its faces' J weighted by their fur:st area (a vertex belongs to one chart
    of each set, so no seam is averaged across). A face degenerate in fur:st contributes nothing;
    a vertex with none keeps 0 (the hair takes the albedo where it stands).
    """
    t = st[st_indices]
    f = fur_st[fur_st_indices]
    es = np.stack([t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]], -1)     # (m, 2, 2), columns = edges
    ef = np.stack([f[:, 1] - f[:, 0], f[:, 2] - f[:, 0]], -1)
    det = ef[:, 0, 0] * ef[:, 1, 1] - ef[:, 0, 1] * ef[:, 1, 0]
    ok = np.abs(det) > TOL.uv_zero_area
    sdet = np.where(ok, det, 1.0)
    inv = np.stack([np.stack([ef[:, 1, 1], -ef[:, 0, 1]], -1), np.stack([-ef[:, 1, 0], ef[:, 0, 0]], -1)], 1) / sdet[:, None, None]
    J = np.einsum("mij,mjk->mik", es, inv)                       # (m, 2, 2)
    w = np.where(ok, np.abs(det), 0.0)
    flat = np.concatenate([J[:, :, 0], J[:, :, 1]], 1) * w[:, None]   # columns: (dst/du, dst/dv)
    idx = tris.astype(np.int64).reshape(-1)
    acc = np.zeros((n_verts, 4))
    for c in range(4):
        acc[:, c] = np.bincount(idx, weights=np.repeat(flat[:, c], 3), minlength=n_verts)
    wsum = np.bincount(idx, weights=np.repeat(w, 3), minlength=n_verts)
    return np.divide(acc, wsum[:, None], out=np.zeros_like(acc), where=wsum[:, None] > 0).astype(np.float32)


def tangent_frames(points, faces, st, st_indices, normals, vert_point, tris) -> np.ndarray:
    """(v, 4) float32 per-GPU-vertex tangent T (from st's s) and handedness w.

    T and B accumulate per GPU vertex from each triangle's dP/ds and dP/dt; T is made
    orthogonal to the smooth normal; w = sign(dot(cross(N, T), B)) is -1 on mirrored st
    islands. A vertex whose st has no gradient (degenerate st) gets any unit T orthogonal to N.
    """
    nv = len(vert_point)
    sdir, tdir = st_gradients(points, faces, st[st_indices])
    idx = (tris.astype(np.int64)[:, :, None] * 3 + np.arange(3)).reshape(-1)
    T = np.bincount(idx, weights=np.repeat(sdir[:, None, :], 3, 1).reshape(-1), minlength=3 * nv).reshape(nv, 3)
    B = np.bincount(idx, weights=np.repeat(tdir[:, None, :], 3, 1).reshape(-1), minlength=3 * nv).reshape(nv, 3)
    N = normals[vert_point]
    full = np.linalg.norm(T, axis=1)
    # no direction in the tangent plane: nothing left, or only the projection's rounding (a T
    # along N leaves ~1e-16 of itself, which normalizes to a vector along N)
    T, ln = unit_rows(T - N * np.einsum("ij,ij->i", N, T)[:, None], np.maximum(TOL.tiny * 1e10, 1e-6 * full))
    T = np.where((ln > 0)[:, None], T, normal_frames(N)[0])     # fallback: a direction orthogonal to N
    w = np.where(np.einsum("ij,ij->i", cross3(N, T), B) < 0, -1.0, 1.0)
    return np.concatenate([T, w[:, None]], 1).astype(np.float32)


def fin_quads(points, normals, faces, fin_edges, fin_faces, fin_st, fin_dudv, fin_tiling):
    """Vertex arrays of the fin quads: 4 vertices and 2 triangles per fin.

    Returns dict of float32 arrays (4e, k): position, normal, edge_normal, edge_dir, fin_uv,
    albedo_st, dudv; and 'index' (6e,) uint32.
    """
    e = len(fin_edges)
    fn = face_normals(points, faces)[0]
    f0 = fn[fin_faces[:, 0]]
    f1 = np.where((fin_faces[:, 1] >= 0)[:, None], fn[np.maximum(fin_faces[:, 1], 0)], 0.0)
    en, ln = unit_rows(f0 + f1, 1e-12)
    en = np.where((ln > 0)[:, None], en, f0)
    a, b = fin_edges[:, 0], fin_edges[:, 1]
    ed, length = unit_rows(points[b] - points[a], 0.0)
    u1 = length * fin_tiling
    # vertex order per fin: (a, v0), (b, v0), (b, v1), (a, v1)
    pt = np.stack([a, b, b, a], 1).reshape(-1)
    uv = np.stack([np.zeros(e), u1, u1, np.zeros(e)], 1).reshape(-1)
    vv = np.tile([0.0, 0.0, 1.0, 1.0], e)
    st = fin_st.reshape(e, 2, 2)
    ast = np.stack([st[:, 0], st[:, 1], st[:, 1], st[:, 0]], 1).reshape(-1, 2)
    rep = lambda x: np.repeat(x, 4, axis=0)  # noqa: E731
    base = (np.arange(e, dtype=np.uint32) * 4)[:, None]
    index = (base + np.array([0, 1, 2, 0, 2, 3], np.uint32)).reshape(-1)
    return {
        "point": pt,
        "normal": normals[pt].astype(np.float32),
        "edge_normal": rep(en).astype(np.float32),
        "edge_dir": rep(ed).astype(np.float32),
        "fin_uv": np.stack([uv, vv], 1).astype(np.float32),
        "albedo_st": ast.astype(np.float32),
        "dudv": rep(fin_dudv).astype(np.float32),
        "index": index,
    }


def silhouette_fins(centre, edge_normal, half_length, model, eye, reach: float, fade_out: float) -> np.ndarray:
    """Indices of the fins a frame can show: those whose edge is near the silhouette.

    A fin is drawn where |dot(edge normal, view)| < fade_out (the fin shader's fade). The
    shader tests each vertex; this tests the edge's centre, with a margin for how far the view
    direction can turn across the fin (its half length plus the fur's reach, over the distance),
    so no fin the shader would draw is dropped.

    centre, edge_normal : (e, 3) float64, object space; half_length : (e,) float64;
    model : (4, 4) float64 object to world; eye : (3,) world. Returns (k,) int64, ascending.
    """
    m3 = model[:3, :3]
    wc = centre @ m3.T + model[:3, 3]
    wn = edge_normal @ m3.T
    wn = unit_rows(wn)[0]
    v = eye[None, :] - wc
    d = np.linalg.norm(v, axis=1)
    s = np.abs(np.einsum("ij,ij->i", wn, v)) / np.maximum(d, 1e-300)
    scale = float(np.linalg.norm(m3, axis=0).max())
    turn = (half_length * scale + reach) / np.maximum(d, 1e-300)
    return np.flatnonzero((s < fade_out + 0.02 + turn) | ~(d > 1e-12))
