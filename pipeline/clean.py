"""Clean: weld, drop degenerate and duplicate faces, repair non-manifold parts, orient.

pymeshlab's filters do the welding, duplicate removal, non-manifold repair and coherent
orientation; st rides along as wedge (per-corner) coordinates, so welding merges positions and
never st: a UV seam stays a seam. The zero-area test (relative to the bounding-box diagonal)
and the outward flip of closed components are vectorized numpy, since pymeshlab's null-face
test is absolute and it has no per-component outward rule.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .ingest import corners_to_indexed
from .meshdata import MeshData
from .params import TOL
from .topology import bbox_diagonal, face_areas_doubled, unique_edges


@dataclass
class CleanReport:
    """Every change cleaning made, as (step, what, count) rows, plus orientation findings."""

    rows: list[tuple[str, str, int]] = field(default_factory=list)
    orientable: bool = True
    flipped_components: int = 0
    components: int = 0

    def add(self, step: str, what: str, count: int) -> None:
        if count > 0:
            self.rows.append((step, what, int(count)))

    @property
    def changed(self) -> bool:
        return bool(self.rows)

    def as_dict(self) -> dict:
        return {"changes": [dict(step=s, what=w, count=c) for s, w, c in self.rows],
                "orientable": self.orientable, "flipped_components": self.flipped_components,
                "components": self.components}


def degenerate_faces(points: np.ndarray, faces: np.ndarray, rel: float = TOL.zero_area_relative) -> tuple[np.ndarray, np.ndarray]:
    """Masks (m,) bool of repeated-index faces and of zero-area faces (relative to diagonal^2)."""
    rep = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0])
    diag = bbox_diagonal(points)
    zero = (face_areas_doubled(points, faces) * 0.5 <= rel * diag * diag) & ~rep
    return rep, zero


def orientation_conflicts(faces: np.ndarray, n_points: int) -> int:
    """Number of two-face edges that both faces traverse the same way (0 when coherent)."""
    if len(faces) == 0:
        return 0
    edges, inv = unique_edges(faces, n_points)
    d = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)
    forward = d[:, 0] < d[:, 1]
    cnt = np.bincount(inv, minlength=len(edges))
    fwd = np.bincount(inv, weights=forward, minlength=len(edges))
    return int(((cnt == 2) & (fwd != 1)).sum())


def face_components(faces: np.ndarray, n_points: int) -> tuple[int, np.ndarray]:
    """Connected components through shared points: (count, (m,) label per face)."""
    m = len(faces)
    if m == 0:
        return 0, np.zeros(0, np.int64)
    rows = np.repeat(np.arange(m), 3)
    g = coo_matrix((np.ones(3 * m, np.int8), (rows, faces.reshape(-1))), shape=(m, n_points)).tocsr()
    # faces joined through points: bipartite graph face <-> point
    from scipy.sparse import bmat
    big = bmat([[None, g], [g.T, None]]).tocsr()
    n, lab = connected_components(big, directed=False)
    lab_f = lab[:m]
    _, lab_f = np.unique(lab_f, return_inverse=True)
    return int(lab_f.max()) + 1, lab_f


def orient_coherently(faces: np.ndarray, n_points: int) -> tuple[np.ndarray, int, int]:
    """Flip faces so that neighbours across two-face edges agree.

    A spanning forest of the face graph (through two-face edges) fixes each face's flip as the
    parity of "same direction" edges on its path to the root (pointer jumping, no Python loop
    over faces). Per component, the choice that flips fewer faces wins, so authored winding is
    kept where it was coherent.

    Returns (faces (m, 3), faces flipped, edges still in conflict: > 0 means non-orientable).
    """
    from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree
    m = len(faces)
    if m == 0:
        return faces, 0, 0
    edges, inv = unique_edges(faces, n_points)
    d = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)
    cnt = np.bincount(inv, minlength=len(edges))
    rows = np.flatnonzero(cnt[inv] == 2)
    order = np.argsort(inv[rows], kind="stable")
    pair = rows[order].reshape(-1, 2)            # the two directed edges of each manifold edge
    fa, fb = pair[:, 0] // 3, pair[:, 1] // 3
    same = (d[pair[:, 0], 0] == d[pair[:, 1], 0]).astype(np.int8)  # same direction: must differ in flip
    ok = fa != fb
    fa, fb, same = fa[ok], fb[ok], same[ok]
    # weights 1 (agree) / 2 (same): a spanning forest that prefers agreeing edges
    g = coo_matrix(((same + 1).astype(np.float64), (fa, fb)), shape=(m, m)).tocsr()
    g = g + g.T
    t = minimum_spanning_tree(g).tocoo()
    parent = np.arange(m)
    val = np.zeros(m, np.int8)
    ncomp, lab = connected_components(t, directed=False)
    if t.nnz:
        # one BFS from a virtual node joined to each component's lowest face orients the forest
        roots = np.unique(lab, return_index=True)[1]
        tt = coo_matrix((np.ones(t.nnz + len(roots)),
                         (np.concatenate([t.row, np.full(len(roots), m)]), np.concatenate([t.col, roots]))),
                        shape=(m + 1, m + 1)).tocsr()
        tt = tt + tt.T
        _, pred = breadth_first_order(tt, m, directed=False, return_predecessors=True)
        pred = pred[:m]
        has = (pred >= 0) & (pred < m)
        parent[has] = pred[has]
        w = np.asarray(g[np.flatnonzero(has), pred[has]]).reshape(-1)
        val[has] = (np.round(w) == 2).astype(np.int8)
        par = parent.copy()
        for _ in range(int(np.ceil(np.log2(max(m, 2)))) + 1):  # pointer jumping: log2(m) steps
            val = val ^ val[par]
            par = par[par]
    # keep the majority: invert a component's flips if more than half its faces would flip
    flips_per = np.bincount(lab, weights=val, minlength=ncomp)
    size = np.bincount(lab, minlength=ncomp)
    invert = flips_per * 2 > size
    flip = (val ^ invert[lab].astype(np.int8)).astype(bool)
    out = faces.copy()
    out[flip] = out[flip][:, ::-1]
    conflicts = int(((flip[fa] ^ flip[fb]) != same.astype(bool)).sum())
    return out, int(flip.sum()), conflicts


def orient_outward(points: np.ndarray, faces: np.ndarray, report: CleanReport) -> np.ndarray:
    """Flip each closed component whose signed volume is negative."""
    ncomp, lab = face_components(faces, len(points))
    report.components = ncomp
    if ncomp == 0:
        return faces
    edges, inv = unique_edges(faces, len(points))
    cnt = np.bincount(inv, minlength=len(edges))
    open_face = np.zeros(len(faces), bool)
    open_face[(cnt[inv] != 2).reshape(-1, 3).any(axis=1)] = True
    closed = np.bincount(lab, weights=open_face, minlength=ncomp) == 0
    c = points.mean(axis=0)
    p = points[faces] - c  # relative to the centroid: keeps precision far from the origin
    vol = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2]))
    comp_vol = np.bincount(lab, weights=vol, minlength=ncomp)
    flip = closed & (comp_vol < 0)
    report.flipped_components = int(flip.sum())
    if flip.any():
        ff = flip[lab]
        faces = faces.copy()
        faces[ff] = faces[ff][:, ::-1]
        report.add("orient", "faces flipped outward", int(ff.sum()))
    return faces


def clean(mesh: MeshData, weld_relative: float = TOL.weld_relative) -> tuple[MeshData, CleanReport]:
    """Clean a mesh; returns the new mesh and a report of every change."""
    import pymeshlab

    rep = CleanReport()
    pts, faces = mesh.points, mesh.faces.astype(np.int64)
    if len(faces) == 0:
        return mesh, rep
    wedge = mesh.st[mesh.st_indices].reshape(-1, 2) if mesh.has_st else None

    r, z = degenerate_faces(pts, faces)
    rep.add("degenerate", "repeated-index faces removed", int(r.sum()))
    rep.add("degenerate", "zero-area faces removed", int(z.sum()))
    keep = ~(r | z)
    faces = faces[keep]
    if wedge is not None:
        wedge = wedge.reshape(-1, 3, 2)[keep].reshape(-1, 2)
    if len(faces) == 0:
        return mesh.with_(faces=faces, st=None, st_indices=None), rep

    # Work relative to the centroid: pymeshlab's tolerances and orientation are then unaffected
    # by a far-away origin; the offset is added back in float64.
    centre = (pts.max(axis=0) + pts.min(axis=0)) * 0.5
    kw = dict(vertex_matrix=pts - centre, face_matrix=faces.astype(np.int32))
    if wedge is not None:
        kw["w_tex_coords_matrix"] = wedge
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(**kw))

    def step(name: str, fn, **params):
        m = ms.current_mesh()
        v0, f0 = m.vertex_number(), m.face_number()
        getattr(ms, fn)(**params)
        m = ms.current_mesh()
        rep.add(name, "vertices removed", v0 - m.vertex_number())
        rep.add(name, "vertices added", m.vertex_number() - v0)
        rep.add(name, "faces removed", f0 - m.face_number())

    step("weld exact", "meshing_remove_duplicate_vertices")
    if weld_relative > 0:
        step("weld tolerance", "meshing_merge_close_vertices",
             threshold=pymeshlab.PercentageValue(weld_relative * 100.0))
    step("degenerate", "meshing_remove_null_faces")
    step("duplicate faces", "meshing_remove_duplicate_faces")
    step("unreferenced", "meshing_remove_unreferenced_vertices")
    m = ms.current_mesh()
    v, f = np.asarray(m.vertex_matrix(), np.float64), np.asarray(m.face_matrix(), np.int64)
    v2, f2, nsplit = split_nonmanifold_edges(v, f)
    if nsplit:
        # pymeshlab's own "Split Vertices" repair detached whole sheets here (553k new
        # vertices on bun_zipper_res2), so the split is ours: see split_nonmanifold_edges.
        w = np.asarray(m.wedge_tex_coord_matrix()) if m.has_wedge_tex_coord() else None
        kw = dict(vertex_matrix=v2, face_matrix=f2.astype(np.int32))
        if w is not None:
            kw["w_tex_coords_matrix"] = w
        ms.add_mesh(pymeshlab.Mesh(**kw))
        rep.add("non-manifold edges", "edges split", nsplit)
        rep.add("non-manifold edges", "vertices added", len(v2) - len(v))
    step("non-manifold vertices", "meshing_repair_non_manifold_vertices")
    m = ms.current_mesh()
    out_pts = np.ascontiguousarray(m.vertex_matrix(), np.float64)
    ml_faces = np.ascontiguousarray(m.face_matrix(), np.int64)
    # pymeshlab's re_orient_faces_coherently made bun_zipper_res2 worse (15 -> 554 conflicting
    # edges, measured), so coherent orientation is ours: see orient_coherently.
    out_faces, nflip, conflicts = orient_coherently(ml_faces, len(out_pts))
    rep.add("orient", "faces flipped to agree with neighbours", nflip)
    rep.orientable = conflicts == 0
    if conflicts:
        rep.add("orient", "edges left inconsistently oriented (non-orientable surface)", conflicts)
    out_faces = orient_outward(out_pts, out_faces, rep)
    st = st_idx = None
    if wedge is not None and m.has_wedge_tex_coord():
        w = np.asarray(m.wedge_tex_coord_matrix(), np.float64).reshape(-1, 3, 2)
        # re-orientation reorders corners; wedges follow pymeshlab's faces, and our outward flip
        # reversed some: reverse their wedges the same way.
        flipped = _reversed_rows(ml_faces, out_faces)
        w[flipped] = w[flipped][:, ::-1]
        st, st_idx = corners_to_indexed(w.reshape(-1, 2), len(out_faces))
    out = mesh.with_(points=out_pts + centre, faces=out_faces, st=st, st_indices=st_idx, normals=None)
    return out, rep


def split_nonmanifold_edges(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Detach the third and later faces (in face order) of every edge with 3+ faces.

    Each such face gets its own copies of that edge's two points, so every edge ends with at
    most two faces. The first two faces keep the edge, the same rule `fins` uses.

    Returns (points (n', 3), faces (m, 3), number of edges split).
    """
    if len(faces) == 0:
        return points, faces, 0
    edges, inv = unique_edges(faces, len(points))
    cnt = np.bincount(inv, minlength=len(edges))
    nm = cnt[inv] > 2
    if not nm.any():
        return points, faces, 0
    rows = np.flatnonzero(nm)
    order = np.lexsort((rows // 3, inv[rows]))   # by edge, then by face
    rows = rows[order]
    grp = inv[rows]
    first = np.concatenate([[True], grp[1:] != grp[:-1]])
    start = np.maximum.accumulate(np.where(first, np.arange(len(rows)), 0))
    rank = np.arange(len(rows)) - start
    extra = rows[rank >= 2]
    flag = np.zeros((len(faces), 3), bool)
    flag[extra // 3, extra % 3] = True
    flag[extra // 3, (extra % 3 + 1) % 3] = True
    faces = faces.copy()
    k = int(flag.sum())
    new_pts = points[faces[flag]]
    faces[flag] = len(points) + np.arange(k)
    return np.concatenate([points, new_pts]), faces, int((cnt > 2).sum())


def _reversed_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[:, ::-1] == b).all(axis=1) & ~(a == b).all(axis=1)
