"""Fur coordinates (primvars:fur:st): near-isometric charts at one world scale.

The fur tile repeats, so its coordinates need no packing and may overlap: they only have to be
locally isometric, so hair density and thickness are the same everywhere. Charts grow from
evenly spaced seeds over the face graph (multi-source shortest paths, mesh.topology's
nearest_source: each face joins its nearest seed, the distance weighted up where the surface
bends), and a chart whose normals spread past a cone splits. Every chart is then flattened by
a least-squares conformal map (LSCM, Levy et al. 2002), all charts in block-diagonal sparse
solves, and scaled so its area in fur:st equals its area on the surface: one unit of fur:st is
one stage unit everywhere. Linear in the face count (every step is a sort, a graph search or a
sparse solve of bounded blocks).
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..params import TOL, FurCoordParams
from ..mesh.quality import CoordQuality, coordinate_quality, corner_signed_areas, signed_areas
from ..mesh.topology import (bounds, box_centre, corner_rows, directed_edges, edge_keys, label_argmin, label_sums, nearest_source,
                             normal_frames, sorted_edges, stable_order, triangle_normals, unique_inverse)
from ..mesh.vectors import cross3, row_norms, unit_rows

SOLVE_THREADS = 4       # LSCM solves at once at most (each holds its factorization)


class Later:
    """A value made once, by whoever asks first: a pool's job (Later is callable) or a reader
    that would otherwise wait for that job to start; a second asker waits for the first."""

    def __init__(self, fn):
        self._fn, self._value, self._lock = fn, None, threading.Lock()

    def __call__(self):
        with self._lock:
            if self._fn is not None:
                self._value, self._fn = self._fn(), None     # (the arrays fn held go with it)
            return self._value


@dataclass(frozen=True)
class FurCoords:
    """st (k, 2) float64 stage units; st_indices (m, 3) int64; chart (m,) int64 per face;
    measures: (seam edges, where two faces meet with different coordinates; their total length;
    the coordinates' CoordQuality), or a Later that makes them (flatten_first_charts' later)."""

    st: np.ndarray
    st_indices: np.ndarray
    chart: np.ndarray
    charts: int
    measures: tuple | Later

    def _measured(self) -> tuple:
        return self.measures() if isinstance(self.measures, Later) else self.measures

    @property
    def seam_edges(self) -> int:
        return self._measured()[0]

    @property
    def seam_length(self) -> float:
        return self._measured()[1]

    @property
    def quality(self) -> CoordQuality:
        return self._measured()[2]

    def report(self) -> dict:
        n_seam, seam_len, q = self._measured()
        return {"charts": self.charts, "seam_edges": n_seam, "seam_length": seam_len, **q.as_dict()}


def seams(points, faces, st_indices) -> tuple[int, float]:
    """Edges whose two faces do not share both ends' coordinates, and their total length."""
    a, b = directed_edges(faces)
    key = edge_keys(a, b, len(points))
    sa, sb = directed_edges(st_indices)
    # a corner pair (point, coordinate) on each side: equal on both sides where no seam runs
    lo = np.where(a < b, sa, sb)
    hi = np.where(a < b, sb, sa)
    o = np.lexsort((hi, lo, key))
    k = key[o]
    same_edge = k[1:] == k[:-1]
    differ = (lo[o][1:] != lo[o][:-1]) | (hi[o][1:] != hi[o][:-1])
    seam = same_edge & differ
    rows = o[1:][seam]
    length = np.linalg.norm(np.asarray(points)[a[rows]] - np.asarray(points)[b[rows]], axis=1)
    return int(seam.sum()), float(length.sum())


def chart_seams(points, edges, chart) -> tuple[int, float]:
    """seams(points, faces, corners) for corners numbering each (chart, point) apart, chart-major
    (_chart_vertices): an edge's two sides then share their coordinates exactly where their faces
    share a chart, and sorting an edge's sides by coordinate is sorting them by chart. So the
    face graph's sorted edges (sorted_edges) serve, with no sort of its own (0.68 s at 1M
    faces); the same count and, summed in the same order, the same length."""
    a, b, key, o = edges
    k = key[o]
    c = chart[o // 3]
    start = np.r_[True, k[1:] != k[:-1]][: len(k)]
    gid = np.cumsum(start) - 1
    size = np.bincount(gid)[gid]
    # an edge of two faces: a seam where their charts differ
    seam = ~start[1:] & (size[1:] == 2) & (c[1:] != c[:-1])
    rows = o[1:][seam]
    big = np.flatnonzero(size > 2)           # 3+ faces on an edge (before clean splits it)
    if len(big):
        r = big[np.lexsort((c[big], k[big]))]
        d = (k[r][1:] == k[r][:-1]) & (c[r][1:] != c[r][:-1])
        rows = np.concatenate([rows, o[r[1:][d]]])
        rows = rows[np.argsort(key[rows], kind="stable")]
    p = np.asarray(points)
    length = row_norms(np.take(p, a[rows], axis=0) - np.take(p, b[rows], axis=0))
    return len(rows), float(length.sum())


# -- charting ----------------------------------------------------------------------------------

def _face_frames(points, faces):
    p0, p1, p2 = corner_rows(points, faces)     # not one (m, 3, 3) gather: a third faster at 1M faces
    nu, a2 = triangle_normals(p0, p1, p2)
    p0 += p1
    p0 += p2
    p0 /= 3.0                                               # p.mean(axis=1)'s bits, 4x faster
    return nu, 0.5 * a2, p0


def face_graph(points, faces, normals, centres, penalty: float, edges=None):
    """CSR (m, m) graph joining faces across manifold, consistently oriented edges, weighted by
    centre distance x (1 + penalty x (1 - cos of the fold)). edges : sorted_edges(faces),
    where the caller has them."""
    from scipy.sparse import csr_matrix
    a, b, key, o = edges if edges is not None else sorted_edges(faces, len(points))
    k = key[o]
    pair = np.flatnonzero(k[1:] == k[:-1])
    # exactly two faces on the edge (not three), wound against each other (one orientation)
    two = np.ones(len(pair), bool)
    two[1:] &= pair[1:] != pair[:-1] + 1
    two[:-1] &= pair[:-1] + 1 != pair[1:]
    r0, r1 = o[pair[two]], o[pair[two] + 1]
    r0, r1 = r0[a[r0] == b[r1]], r1[a[r0] == b[r1]]
    i, j = r0 // 3, r1 // 3
    keep = i != j
    i, j = i[keep], j[keep]
    w = row_norms(np.take(centres, i, axis=0) - np.take(centres, j, axis=0))
    w *= 1.0 + penalty * (1.0 - np.einsum("ij,ij->i", np.take(normals, i, axis=0), np.take(normals, j, axis=0)))
    w = np.maximum(w, 1e-12 * max(float(w.max()) if len(w) else 1.0, TOL.tiny))   # 0 would read as "no edge"
    m = len(faces)
    return csr_matrix((np.concatenate([w, w]), (np.concatenate([i, j]), np.concatenate([j, i]))), shape=(m, m))


def _grid_seeds(centres, area, cell: float) -> np.ndarray:
    """One face per occupied cell of a cube grid: the one nearest the cell's centre."""
    lo = bounds(centres)[0]
    q = np.floor((centres - lo) / cell).astype(np.int64)
    qlo, qhi = bounds(q)
    q -= qlo
    dims = qhi - qlo + 1
    key = (q[:, 0] * dims[1] + q[:, 1]) * dims[2] + q[:, 2]
    dist = row_norms(centres - (lo + (q + 0.5) * cell)) + np.where(area > 0, 0.0, np.inf)   # np.linalg.norm's bits
    cells, cell_of = unique_inverse(key)
    return np.sort(label_argmin(cell_of, dist, len(cells)))


def _grow(g, seeds: np.ndarray) -> np.ndarray:
    """Label (index into seeds) of each node of g: its nearest seed; every component gets one."""
    from scipy.sparse.csgraph import connected_components
    seeds = np.unique(seeds)
    while True:
        lab = nearest_source(g, seeds)
        lost = lab < 0
        if not lost.any():
            return seeds, lab
        idx = np.flatnonzero(lost)
        _, comp = connected_components(g[idx][:, idx], directed=False)
        _, first = np.unique(comp, return_index=True)
        seeds = np.unique(np.concatenate([seeds, idx[first]]))


def _split(g, seeds, normals, area, params: FurCoordParams):
    """Grow charts over all faces of g from `seeds`, splitting those whose normals leave the
    cone; each round searches only the faces of the charts that split. Returns (m,) int64 labels."""
    m = g.shape[0]
    chart = np.full(m, -1, np.int64)
    pos = np.arange(m)                         # the faces still being charted
    cos_cone = np.cos(np.radians(params.cone_deg))
    n_charts = 0
    for rnd in range(params.max_rounds):
        sub = g if rnd == 0 else g[pos][:, pos]
        seeds, lab = _grow(sub, seeds)
        k = len(seeds)
        nrm, ar = np.take(normals, pos, axis=0), area[pos]
        mean = label_sums(lab, nrm * ar[:, None], k)
        mean = unit_rows(mean)[0]
        c = np.einsum("ij,ij->i", nrm, np.take(mean, lab, axis=0))
        real = ar > 0
        tot = np.bincount(lab, weights=ar, minlength=k)
        out_share = np.bincount(lab, weights=ar * ((c < cos_cone) & real), minlength=k) / np.maximum(tot, 1e-300)
        folded = np.bincount(lab, weights=(c <= 0) & real, minlength=k) > 0      # would flip when flattened
        bad = ((out_share > params.cone_share) | folded) & (np.bincount(lab, minlength=k) > 1)
        if rnd == params.max_rounds - 1:
            bad[:] = False
        good = ~bad[lab]
        if good.any():
            _, relabel = unique_inverse(lab[good])
            chart[pos[good]] = n_charts + relabel
            n_charts += int(relabel.max()) + 1
        if not bad.any():
            break
        seeds = _halves(lab, np.where(real, c, np.nan), bad)
        keep = bad[lab]
        seeds = (np.cumsum(keep) - 1)[seeds]          # positions in the next, smaller face set
        pos = pos[keep]
    return chart


def _halves(lab, score, bad):
    """Seeds that split each bad chart in two: its face of the highest score and of the lowest
    (NaN scores are never chosen). Returns positions into lab."""
    lowest, _ = _extremes(lab, np.where(np.isnan(score), np.inf, score), len(bad))
    _, highest = _extremes(lab, np.where(np.isnan(score), -np.inf, score), len(bad))
    return np.unique(np.concatenate([highest[bad], lowest[bad]]))


def _extremes(lab, values, k):
    """((k,), (k,)) int64: per label in [0, k), every one present, the row of its least value
    (the first of equal ones) and of its greatest (the last of equal ones): what a stable sort
    by (label, value) puts first and last in each label's run, without the sort."""
    return label_argmin(lab, values, k), len(lab) - 1 - label_argmin(lab[::-1], -values[::-1], k)


def chart_faces(points, faces, params: FurCoordParams = FurCoordParams(), graph=None, frames=None) -> np.ndarray:
    """(m,) int64 chart of each face: grown from grid seeds, split where the normals spread.
    graph, frames : the face graph and (normals, areas, centres), where the caller has them."""
    m = len(faces)
    normals, area, centres = frames if frames is not None else _face_frames(points, faces)
    g = graph if graph is not None else face_graph(points, faces, normals, centres, params.bend_penalty)
    total = float(area.sum())
    n_seeds = max(1, m // max(params.chart_faces, 1))
    cell = np.sqrt(total / n_seeds) if total > 0 else 1.0
    seeds = _grid_seeds(centres, area, cell) if total > 0 else np.array([0])
    return _split(g, seeds, normals, area, params)


# -- flattening --------------------------------------------------------------------------------

def _chart_vertices(faces, chart, n_points):
    """One coordinate vertex per (chart, point): (vertex chart (v,), vertex point (v,), corner
    indices (m, 3))."""
    key = np.repeat(chart, 3) * np.int64(max(n_points, 1)) + faces.reshape(-1)
    uk, inv = unique_inverse(key)
    return uk // max(n_points, 1), uk % max(n_points, 1), inv.reshape(-1, 3)


def _projection(points, chart, vchart, vpoint, normals, area, k):
    """Each chart projected onto the plane of its mean normal (the LSCM pins and fallback).
    Returns (vertex coordinates (v, 2), chart mean normals (k, 3))."""
    mean = label_sums(chart, normals * area[:, None], k)
    mean, ln = unit_rows(mean)
    mean = np.where((ln > 0)[:, None], mean, np.array([[0.0, 0.0, 1.0]]))
    t, b = normal_frames(mean)
    pv = np.take(points, vpoint, axis=0)
    origin = label_sums(vchart, pv, k)
    origin /= np.maximum(np.bincount(vchart, minlength=k), 1)[:, None]
    rel = pv - np.take(origin, vchart, axis=0)
    return np.stack([np.einsum("ij,ij->i", rel, np.take(t, vchart, axis=0)),
                     np.einsum("ij,ij->i", rel, np.take(b, vchart, axis=0))], 1), mean


def _lscm_rows(points, faces, corners):
    """The LSCM energy of every face: rows (2m,) x columns of (u | v) as COO triplets, over the
    chart vertices named by corners (m, 3). Zero-area faces get weight 0."""
    m = len(faces)
    p0, p1, p2 = corner_rows(points, faces)
    e1, e2 = p1 - p0, p2 - p0
    del p0, p1, p2
    ex, l1 = unit_rows(e1)
    x3 = np.einsum("ij,ij->i", e2, ex)
    y3 = row_norms(cross3(ex, e2))
    a2 = l1 * y3
    w = np.divide(1.0, np.sqrt(a2), out=np.zeros(m), where=a2 > TOL.tiny)
    z = np.zeros(m)
    x = np.stack([z, l1, x3], 1)
    y = np.stack([z, z, y3], 1)
    wr = np.stack([x[:, 2] - x[:, 1], x[:, 0] - x[:, 2], x[:, 1] - x[:, 0]], 1) * w[:, None]
    wi = np.stack([y[:, 2] - y[:, 1], y[:, 0] - y[:, 2], y[:, 1] - y[:, 0]], 1) * w[:, None]
    return wr, wi


def _solve_group(wr, wi, corners, x0, pinned):
    """LSCM for the charts of one group: minimise |A x|^2 with the pinned unknowns held at x0.
    A tiny pull towards x0 keeps every block solvable (charts of degenerate faces)."""
    from scipy.sparse import coo_matrix, identity
    from scipy.sparse.linalg import spsolve
    m, V = len(corners), len(x0) // 2
    rows = np.repeat(np.arange(m), 3)
    cols = corners.reshape(-1)
    R = np.concatenate([rows, rows, rows + m, rows + m])
    C = np.concatenate([cols, cols + V, cols, cols + V])
    D = np.concatenate([wr.reshape(-1), -wi.reshape(-1), wi.reshape(-1), wr.reshape(-1)])
    A = coo_matrix((D, (R, C)), shape=(2 * m, 2 * V)).tocsc()
    free = ~pinned
    Af = A[:, free]
    N = (Af.T @ Af).tocsc()
    reg = 1e-9 * max(float(N.diagonal().mean()) if N.shape[0] else 1.0, TOL.tiny)
    rhs = -(Af.T @ (A[:, pinned] @ x0[pinned])) + reg * x0[free]
    sol = spsolve((N + reg * identity(N.shape[0], format="csc")).tocsc(), rhs)
    out = x0.copy()
    out[free] = sol
    return out


def flatten_charts(points, faces, chart, params: FurCoordParams = FurCoordParams(), frames=None) -> np.ndarray:
    """(m, 3, 2) float64 coordinates of every face corner, stage units: each chart by LSCM
    (pinned at the two ends of its projection), scaled so its coordinate area equals its surface
    area; a chart whose solve is not finite keeps its projection. frames : the faces'
    (normals, areas, centres), where the caller has them."""
    st, corners, *_ = _flatten(points, faces, chart, params, frames)
    return np.take(st, corners, axis=0)


def _flatten(points, faces, chart, params: FurCoordParams, frames):
    """flatten_charts' coordinates per chart vertex: (st (v, 2), corners (m, 3) into st, vchart
    (v,), vpoint (v,), the charts numbered 0.. (m,))."""
    _, chart = unique_inverse(chart)
    k = int(chart.max()) + 1 if len(chart) else 0
    normals, area, _ = frames if frames is not None else _face_frames(points, faces)
    vchart, vpoint, corners = _chart_vertices(faces, chart, len(points))
    proj, mean = _projection(points, chart, vchart, vpoint, normals, area, k)
    st = proj.copy()
    # A chart flat enough keeps its projection, unsolved: a face tilted by t from the chart's
    # plane maps with singular values 1 and cos t, so its density is cos t and its angles move by
    # at most 2 asin((1 - cos t) / (1 + cos t)) (0.9 degrees at 10, 3.5 at 20). On dense meshes
    # most charts are this flat, and their solves were most of the fur coordinates' time.
    c = np.clip(np.einsum("ij,ij->i", normals, np.take(mean, chart, axis=0)), -1.0, 1.0)
    real = area > 0
    bound = np.degrees(2.0 * np.arcsin(np.clip((1.0 - c) / np.maximum(1.0 + c, TOL.tiny), 0.0, 1.0)))
    tot = np.maximum(np.bincount(chart, weights=area, minlength=k), TOL.tiny)
    steep = np.bincount(chart, weights=real & (c < np.cos(np.radians(params.flat_deg))), minlength=k) > 0
    solve = steep | (np.bincount(chart, weights=area * bound, minlength=k) / tot > params.flat_angle_deg)
    # groups of whole charts, about params.solve_vertices vertices each: bounded fill, bounded memory
    vcount = np.bincount(vchart, minlength=k)
    group = np.where(solve, np.cumsum(vcount * solve) // max(params.solve_vertices, 1), -1)
    vsel = np.flatnonzero(solve[vchart])                       # the vertices solved, by chart
    local = np.full(len(vchart), -1, np.int64)
    local[vsel] = np.arange(len(vsel))
    fsel = np.flatnonzero(solve[chart])
    fgroup = group[chart[fsel]]
    by_group = stable_order(fgroup)
    forder = fsel[by_group]
    n_groups = int(group.max()) + 1 if solve.any() else 0
    fstart = np.searchsorted(fgroup[by_group], np.arange(n_groups + 1))
    wr, wi = _lscm_rows(points, np.take(faces, forder, axis=0), np.take(corners, forder, axis=0))   # rows in forder
    vgroup = group[vchart[vsel]]                               # ascending: charts are in order
    gstart = np.searchsorted(vgroup, np.arange(n_groups + 1))
    # pins: per chart the vertices with the least and the greatest projected s (of equal ones,
    # the first and the last)
    pin = np.zeros(len(vchart), bool)
    pin[np.concatenate(_extremes(vchart, proj[:, 0], k))] = True
    jobs = []                             # groups of charts, each solve vectorized
    for gi in range(n_groups):
        rows = slice(fstart[gi], fstart[gi + 1])
        vs = vsel[gstart[gi]:gstart[gi + 1]]
        if fstart[gi + 1] <= fstart[gi] or len(vs) == 0:
            continue
        x0 = np.concatenate([proj[vs, 0], proj[vs, 1]])
        pv = np.concatenate([pin[vs], pin[vs]])
        jobs.append((vs, (wr[rows], wi[rows], local[corners[forder[rows]]] - gstart[gi], x0, pv)))
    # SuperLU releases the GIL, so the groups are solved side by side; each writes its own vertices
    with ThreadPoolExecutor(max_workers=max(1, min(len(jobs), os.cpu_count() or 1, SOLVE_THREADS))) as pool:
        for (vs, _), x in zip(jobs, pool.map(lambda job: _solve_group(*job[1]), jobs)):
            st[vs] = np.stack([x[: len(vs)], x[len(vs):]], 1)
    ok = np.isfinite(st).all(axis=1)
    bad_chart = np.bincount(vchart, weights=~ok, minlength=k) > 0
    st[bad_chart[vchart]] = proj[bad_chart[vchart]]
    # one world scale: each chart's coordinate area equals its surface area
    sa = signed_areas(st, corners)
    a_st = np.abs(np.bincount(chart, weights=sa, minlength=k))
    a_3d = np.bincount(chart, weights=area, minlength=k)
    scale = np.where((a_st > TOL.tiny) & (a_3d > 0), np.sqrt(a_3d / np.maximum(a_st, TOL.tiny)), 1.0)
    st *= scale[vchart][:, None]
    return st, corners, vchart, vpoint, chart


@dataclass(frozen=True)
class Charts:
    """fur_coordinates' first half: the points centred on their box (n, 3) float64, the faces
    (m, 3) int64, their frames (normals (m, 3), areas (m,), centres (m, 3)), sorted_edges, the
    face graph and the first charts (m,) int64, before the flattening's density rounds."""

    points: np.ndarray
    faces: np.ndarray
    frames: tuple
    edges: tuple
    graph: object
    chart: np.ndarray


def first_charts(points, faces, params: FurCoordParams = FurCoordParams(), edges=None) -> Charts:
    """The charts fur_coordinates grows before it flattens them (see Charts). edges :
    sorted_edges(faces, len(points)), where the caller has them."""
    faces = np.asarray(faces, np.int64)
    pts = np.asarray(points, np.float64)
    pts = pts - box_centre(pts) if len(pts) else pts   # float32 later
    frames = _face_frames(pts, faces)
    edges = edges if edges is not None else sorted_edges(faces, len(pts))
    g = face_graph(pts, faces, frames[0], frames[2], params.bend_penalty, edges)
    return Charts(pts, faces, frames, edges, g, chart_faces(pts, faces, params, graph=g, frames=frames))


def seam_labels(chart) -> np.ndarray:
    """(m, 3) int64, each corner's chart (charts (m,)). fur_coordinates numbers its coordinates
    one per (chart, point), chart-major, so among one point's corners these labels differ and
    order exactly as its st_indices do: what splits vertices at fur:st's seams
    (mesh.topology.gpu_vertices, the levels of detail) may read them in place of st_indices,
    before the charts are flattened."""
    return np.repeat(np.asarray(chart, np.int64)[:, None], 3, axis=1)


def fur_coordinates(points, faces, params: FurCoordParams = FurCoordParams()) -> FurCoords:
    """Fur coordinates of a triangle mesh: points (n, 3) float64, faces (m, 3) int.
    first_charts, then flatten_first_charts."""
    return flatten_first_charts(first_charts(points, faces, params), params)


def flatten_first_charts(c: Charts, params: FurCoordParams = FurCoordParams(), later: bool = False) -> FurCoords:
    """fur_coordinates' second half: flatten the first charts.

    After the first flattening, a chart whose density still strays (more than
    params.density_share of its area off its mean by more than params.density_ratio) splits
    between its densest and its sparsest face, and only the split charts are solved again.
    later : the measures (seams, quality: a report, read by nothing the flattening gives) come
    as a Later, for a pool to make while this thread goes on (0.3 s at 1M faces).
    """
    pts, faces, g, chart = c.points, c.faces, c.graph, c.chart
    normals, area, centres = c.frames
    edges = c.edges
    flat = _flatten(pts, faces, chart, params, c.frames)
    sa = signed_areas(flat[0], flat[1])                        # the first flattening's, every face
    corner_st = None                 # (m, 3, 2) every corner's st, made when a chart first splits
    todo = np.arange(len(faces))                               # faces whose charts were just solved
    for _ in range(params.density_rounds):
        d = np.abs(sa if corner_st is None else corner_signed_areas(np.take(corner_st, todo, axis=0)))
        d /= np.maximum(area[todo], TOL.tiny)
        strays = _straying(chart[todo], d, area[todo], params)
        del d
        if strays is None:
            break
        keep, seeds = strays
        if corner_st is None:
            corner_st = np.take(flat[0], flat[1], axis=0)
        sel = todo[keep]                                        # faces of the charts that split
        _, new = _grow(g[sel][:, sel], seeds)
        chart = chart.copy()
        chart[sel] = int(chart.max()) + 1 + new
        frames = (np.take(normals, sel, axis=0), area[sel], np.take(centres, sel, axis=0))
        corner_st[sel] = flatten_charts(pts, np.take(faces, sel, axis=0), chart[sel], params, frames=frames)
        todo = sel
    split = corner_st is not None
    if split:
        _, chart = unique_inverse(chart)
        vchart, vpoint, corners = _chart_vertices(faces, chart, len(pts))
        st = np.zeros((len(vchart), 2))
        st[corners.reshape(-1)] = corner_st.reshape(-1, 2)
        del corner_st
        sa = None
    else:               # no chart split: the first flattening's vertices are the ones (0.5 s at 1M)
        st, corners, vchart, vpoint, chart = flat
    del flat

    def measures():
        return (*chart_seams(pts, edges, chart), coordinate_quality(pts, faces, st, corners, areas=area, signed=sa))
    return FurCoords(st, corners, chart, int(chart.max()) + 1 if len(chart) else 0,
                     Later(measures) if later else measures())


def _straying(chart, d, area, params: FurCoordParams):
    """The density rounds' test over some faces: their charts (f,), coordinate densities (f,)
    and areas (f,). None where no chart strays; else (the faces of the charts that split (f,)
    bool, two seeds per such chart, positions among those faces)."""
    _, lab = unique_inverse(chart)
    k = int(lab.max()) + 1 if len(lab) else 0
    real = area > 0
    tot = np.maximum(np.bincount(lab, weights=area, minlength=k), TOL.tiny)
    rel = d / np.maximum((np.bincount(lab, weights=d * area, minlength=k) / tot)[lab], TOL.tiny)
    stray = real & ((rel > params.density_ratio) | (rel < 1.0 / params.density_ratio))
    bad = (np.bincount(lab, weights=area * stray, minlength=k) / tot > params.density_share) \
        & (np.bincount(lab, minlength=k) > 1)
    if not bad.any():
        return None
    keep = bad[lab]
    _, sel_lab = unique_inverse(lab[keep])
    seeds = _halves(sel_lab, np.where(real[keep], np.log(np.maximum(rel[keep], TOL.tiny)), np.nan),
                    np.ones(int(sel_lab.max()) + 1, bool))
    return keep, seeds
