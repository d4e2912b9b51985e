"""Clean: weld, drop degenerate and duplicate faces, repair non-manifold parts, orient.

pymeshlab's filters weld (exact and within a tolerance), remove null and duplicate faces and
unreferenced vertices, and split non-manifold vertices. Each face carries its original index
through them (pymeshlab keeps per-face scalars and corner order), so st indices follow their
faces: welding merges positions and never st, and a UV seam stays a seam.

Ours, in vectorized numpy, where pymeshlab fell short on the shared meshes (measured):
- the zero-area test is relative to the bounding-box diagonal (pymeshlab's is absolute);
- non-manifold edges: pymeshlab's "Split Vertices" repair added 553k vertices to
  bun_zipper_res2 (8k points), so we detach the third and later faces of such edges;
- coherent orientation: pymeshlab's re_orient_faces_coherently raised the conflicting edges
  of bun_zipper_res2 from 15 to 554, so we orient by parity over a spanning forest;
- outward orientation of each closed component by its signed volume;
- pre-checks that hand the mesh to pymeshlab only where one of its filters has work
  (`points_may_weld`, duplicate faces, unused points; `vertex_fans` for its non-manifold-vertex
  repair): at 1.3M faces the hand-off and the weld cost 2.5 s and the repair 1.2 s where they
  found nothing, the checks 0.5 s in all.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree

from ..mesh.data import MeshData
from ..params import TOL
from ..mesh.vectors import cross3
from ..mesh.topology import (bbox_diagonal, bounds, box_centre, corner_rows, edge_end_corners, face_areas_doubled,
                             face_components, unique_edges, weld_st, zero_area)

__all__ = ["CleanReport", "clean", "degenerate_faces", "orientation_conflicts", "face_components",
           "orient_coherently", "orient_outward", "split_nonmanifold_edges", "vertex_fans"]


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

    def as_dict(self) -> dict:
        return {"changes": [dict(step=s, what=w, count=c) for s, w, c in self.rows],
                "orientable": self.orientable, "flipped_components": self.flipped_components,
                "components": self.components}


def degenerate_faces(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Masks (m,) bool of repeated-index faces and of zero-area faces (topology.zero_area)."""
    rep = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0])
    zero = (face_areas_doubled(points, faces) * 0.5 <= zero_area(points)) & ~rep
    return rep, zero


@dataclass(frozen=True)
class _Manifold:
    """The two-face edges of a mesh: faces a, b on each side, and whether they agree."""

    fa: np.ndarray
    fb: np.ndarray
    same: np.ndarray       # both faces run the edge the same way: one must flip
    counts: np.ndarray     # faces per unique edge
    inverse: np.ndarray    # unique edge of each directed edge (3m,)
    rows: np.ndarray       # (k, 2) the two directed edges (3 face + corner) of each pair


def _manifold_pairs(faces: np.ndarray, n_points: int, topo=None) -> _Manifold:
    """topo : unique_edges(faces, n_points, order=True), where the caller has it."""
    edges, inv, o = topo if topo is not None else unique_edges(faces, n_points, order=True)
    cnt = np.bincount(inv, minlength=len(edges))
    start = faces.reshape(-1)          # the first point of directed edge 3f + c is corner c of face f
    # the two-face edges' directed edges by edge, then by row: the edges' own stable order,
    # filtered (a second sort of them cost 70 ms at 1M faces)
    pair = o[cnt[inv[o]] == 2].reshape(-1, 2)
    fa, fb = pair[:, 0] // 3, pair[:, 1] // 3
    same = start[pair[:, 0]] == start[pair[:, 1]]
    ok = fa != fb               # (a face can hold an edge twice only with a repeated point)
    if ok.all():
        return _Manifold(fa, fb, same, cnt, inv, pair)
    return _Manifold(fa[ok], fb[ok], same[ok], cnt, inv, pair[ok])


def vertex_fans(faces: np.ndarray, n_points: int, mp: _Manifold | None = None) -> int:
    """Number of face fans around the mesh's points: the corners at a point joined across its
    two-face edges, counted as connected components (every used point has at least one fan; more
    than one is a non-manifold point: a bowtie, or two surfaces touching at it). Equals the number
    of used points exactly when no point is non-manifold."""
    from scipy.sparse.csgraph import connected_components
    m = len(faces)
    if m == 0:
        return 0
    mp = mp or _manifold_pairs(faces, n_points)
    out, inc = links = _corner_links(mp, m)
    if _one_fan_each(faces, links):     # the common case: a walk round each point, no graph search
        return int(np.count_nonzero(np.bincount(faces.reshape(-1), minlength=n_points)))
    u = np.concatenate([np.flatnonzero(out >= 0), np.flatnonzero(inc >= 0)])
    g = coo_matrix((np.ones(len(u), np.int8), (u, np.concatenate([out[out >= 0], inc[inc >= 0]]))), shape=(3 * m, 3 * m))
    return int(connected_components(g, directed=False)[0])


def _corner_links(mp: _Manifold, m: int) -> tuple[np.ndarray, np.ndarray]:
    """((3m,), (3m,)) int64: each corner's neighbour in its fan across its outgoing edge and
    across its incoming edge, -1 where that edge has no second face. Corner c of face f starts
    directed edge 3f + c and ends 3f + c - 1 (mod 3 in the face); each directed edge is in one
    pair at most, so no slot is written twice, and both ends of a link are corners of one point."""
    ra, rb = mp.rows[:, 0], mp.rows[:, 1]
    a1, b1 = edge_end_corners(ra), edge_end_corners(rb)
    out, inc = np.full(3 * m, -1, np.int64), np.full(3 * m, -1, np.int64)
    out[ra] = np.where(mp.same, rb, b1)            # the same way round: start meets start
    inc[a1] = np.where(mp.same, b1, rb)
    out[rb] = np.where(mp.same, ra, a1)
    inc[b1] = np.where(mp.same, a1, ra)
    return out, inc


_FAN_WALK = 1024        # steps the walks take at most: a point with more corners is left to the search


def _one_fan_each(faces: np.ndarray, links) -> bool:
    """True where every used point's corners (links: _corner_links) form one fan; False where
    one does not, or a point has more than _FAN_WALK corners. A corner has two links at most, so
    a point's corners are paths and cycles, and one walk from each point (from a path's end
    where it has one) visits all its corners exactly when they are one path or one cycle."""
    out, inc = links
    point = faces.reshape(-1)
    corners = np.bincount(point)
    ends = np.flatnonzero((out < 0) | (inc < 0))   # corners with a link missing: paths' ends
    # each link-less slot is half a path's two ends: more than two at a point is a second path
    if len(ends) and (np.bincount(point[ends], weights=(out[ends] < 0) + 1.0 * (inc[ends] < 0)) > 2.5).any():
        return False
    start = np.full(len(corners), -1, np.int64)
    start[point] = np.arange(len(point))
    start[point[ends]] = ends                      # a path's end, where the point has a path
    start = start[corners > 0]
    need = corners[corners > 0]
    cur, prev, seen = start, np.full(len(start), -1, np.int64), 1
    for _ in range(min(int(need.max()), _FAN_WALK)):
        n0 = np.take(out, cur)
        nxt = np.where(n0 != prev, n0, np.take(inc, cur))     # on, not back (a two-corner cycle goes back)
        go = (nxt >= 0) & (nxt != start)
        if (need[~go] != seen).any():
            return False
        keep = np.flatnonzero(go)
        if not len(keep):
            return True
        cur, prev, start, need, seen = nxt[keep], cur[keep], start[keep], need[keep], seen + 1
    return False


def orientation_conflicts(faces: np.ndarray, n_points: int) -> int:
    """Number of two-face edges that both faces traverse the same way (0 when coherent)."""
    if len(faces) == 0:
        return 0
    return int(_manifold_pairs(faces, n_points).same.sum())


def orient_coherently(faces: np.ndarray, n_points: int, mp: _Manifold | None = None) -> tuple[np.ndarray, int, int]:
    """Flip faces so that neighbours across two-face edges agree.

    A spanning forest of the face graph (through two-face edges, preferring edges that already
    agree) fixes each face's flip as the parity of "same direction" edges on its path to the
    root (pointer jumping: log2(m) vectorized steps). Per component, the choice that flips
    fewer faces wins, so authored winding is kept where it was coherent.

    Returns (faces (m, 3), faces flipped, edges still in conflict: > 0 means non-orientable).
    """
    m = len(faces)
    if m == 0:
        return faces, 0, 0
    mp = mp or _manifold_pairs(faces, n_points)
    if not mp.same.any():
        return faces, 0, 0          # already coherent: the common case costs nothing more
    fa, fb, same = mp.fa, mp.fb, mp.same
    g = coo_matrix(((same + 1).astype(np.float64), (fa, fb)), shape=(m, m)).tocsr()
    g = g + g.T
    t = minimum_spanning_tree(g).tocoo()
    ncomp, lab = face_components(faces, n_points)
    roots = np.unique(lab, return_index=True)[1]
    # one BFS from a virtual node joined to each component's lowest face orients the forest
    tt = coo_matrix((np.ones(t.nnz + len(roots)),
                     (np.concatenate([t.row, np.full(len(roots), m)]), np.concatenate([t.col, roots]))),
                    shape=(m + 1, m + 1)).tocsr()
    tt = tt + tt.T
    _, pred = breadth_first_order(tt, m, directed=False, return_predecessors=True)
    pred = pred[:m]
    has = (pred >= 0) & (pred < m)
    parent = np.arange(m)
    parent[has] = pred[has]
    val = np.zeros(m, np.int8)
    if has.any():   # (scipy returns a sparse matrix, not values, for an empty index: found by fuzzing)
        w = np.asarray(g[np.flatnonzero(has), pred[has]]).reshape(-1)
        val[has] = (np.round(w) == 2).astype(np.int8)
    par = parent
    for _ in range(int(np.ceil(np.log2(max(m, 2)))) + 1):
        val = val ^ val[par]
        par = par[par]
    flips_per = np.bincount(lab, weights=val, minlength=ncomp)
    size = np.bincount(lab, minlength=ncomp)
    invert = flips_per * 2 > size
    flip = (val ^ invert[lab].astype(np.int8)).astype(bool)
    out = faces.copy()
    out[flip] = out[flip][:, ::-1]
    conflicts = int(((flip[fa] ^ flip[fb]) != same).sum())
    return out, int(flip.sum()), conflicts


def orient_outward(points: np.ndarray, faces: np.ndarray, report: CleanReport,
                   mp: _Manifold | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Flip each closed component whose signed volume is negative.

    Returns (faces, (m,) bool of faces flipped).
    """
    ncomp, lab = face_components(faces, len(points), ordered=False)     # (sums by component alone)
    report.components = ncomp
    flipped = np.zeros(len(faces), bool)
    if ncomp == 0:
        return faces, flipped
    mp = mp or _manifold_pairs(faces, len(points))
    open_corner = (mp.counts[mp.inverse] != 2).reshape(-1, 3)
    open_face = open_corner[:, 0] | open_corner[:, 1] | open_corner[:, 2]
    closed = np.bincount(lab, weights=open_face, minlength=ncomp) == 0
    c = box_centre(points)
    q = points - c  # relative to the centre: keeps precision far from the origin
    a, b, d = corner_rows(q, faces)
    vol = np.einsum("ij,ij->i", a, cross3(b, d))
    comp_vol = np.bincount(lab, weights=vol, minlength=ncomp)
    flip = closed & (comp_vol < 0)
    report.flipped_components = int(flip.sum())
    if flip.any():
        flipped = flip[lab]
        faces = faces.copy()
        faces[flipped] = faces[flipped][:, ::-1]
        report.add("orient", "faces flipped outward", int(flipped.sum()))
    return faces, flipped


def split_nonmanifold_edges(points: np.ndarray, faces: np.ndarray, topo=None) -> tuple[np.ndarray, np.ndarray, int]:
    """Detach the third and later faces (in face order) of every edge with 3+ faces.

    Each such face gets its own copies of that edge's two points, so every edge ends with at
    most two faces. The first two faces keep the edge, the same rule `fins` uses.

    Returns (points (n', 3), faces (m, 3), number of edges split).
    """
    if len(faces) == 0:
        return points, faces, 0
    edges, inv = topo if topo is not None else unique_edges(faces, len(points))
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
    flag.reshape(-1)[extra] = True                 # both ends of each extra face's edge
    flag.reshape(-1)[edge_end_corners(extra)] = True
    faces = faces.copy()
    k = int(flag.sum())
    new_pts = points[faces[flag]]
    faces[flag] = len(points) + np.arange(k)
    return np.concatenate([points, new_pts]), faces, int((cnt > 2).sum())


def points_may_weld(points: np.ndarray, tol: float) -> bool:
    """Whether two points may lie within tol of each other: False is certain, True may be a
    near miss (the weld then decides). Cells of 2 tol on the 8 grids shifted by 0 or tol per
    axis: two points within tol differ by at most one tol-cell on each axis, so they share a
    cell of at least one grid. Costs eight sorts of the points' cell keys (0.1 s for 650k
    points, where pymeshlab's weld takes 1.4 s to find nothing)."""
    if len(points) < 2:
        return False
    if not (np.isfinite(tol) and tol > 0):
        return True
    c = np.floor((points - bounds(points)[0]) / tol)
    span = float(c.max(initial=0.0)) + 2.0
    if not np.isfinite(span) or span ** 3 >= 2.0 ** 62:   # keys would overflow: let the weld look
        return True
    c = c.astype(np.int64)
    K = int(span) // 2 + 2
    for sx in (0, 1):
        for sy in (0, 1):
            for sz in (0, 1):
                key = ((c[:, 0] + sx) // 2 * K + (c[:, 1] + sy) // 2) * K + (c[:, 2] + sz) // 2
                key.sort()
                if (key[1:] == key[:-1]).any():
                    return True
    return False


def _has_duplicate_faces(faces: np.ndarray, n_points: int) -> bool:
    """Whether two faces use the same three points (in any order): pymeshlab's duplicates.
    True where the key would overflow (the filter then looks)."""
    if n_points ** 3 >= 2 ** 62:
        return True
    a, b, c = (np.asarray(faces[:, k], np.int64) for k in range(3))
    lo, hi = np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)
    mid = a + b + c - lo - hi                   # the rows sorted, 3x faster than np.sort(axis=1)
    key = (lo * n_points + mid) * n_points + hi
    key.sort()
    return bool((key[1:] == key[:-1]).any())


def _pymeshlab_mesh(points: np.ndarray, faces: np.ndarray, src_face: np.ndarray):
    import pymeshlab
    ms = pymeshlab.MeshSet()
    # column-major arrays: pymeshlab's Eigen matrices take them without a transposing copy (0.3 s at 1M faces)
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asfortranarray(points), face_matrix=np.asfortranarray(faces, np.int32),
                               f_scalar_array=src_face.astype(np.float64)))
    return ms


def _from_pymeshlab(ms) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points, faces, source face of each face) of the MeshSet's current mesh (pymeshlab keeps
    per-face scalars and corner order through its filters)."""
    m = ms.current_mesh()
    return (np.ascontiguousarray(m.vertex_matrix(), np.float64), np.ascontiguousarray(m.face_matrix(), np.int64),
            np.asarray(m.face_scalar_array()).round().astype(np.int64))


def _weld_and_dedupe(rel: np.ndarray, faces: np.ndarray, orig: np.ndarray, weld_relative: float,
                     rep: "CleanReport"):
    """(points, faces, source face per face) after pymeshlab's weld, null, duplicate-face and
    unreferenced-point filters, where one has work (the zero-area test before this already
    removed every null face a weld did not make); each change added to rep."""
    tol = weld_relative * bbox_diagonal(rel)
    weld = weld_relative <= 0 or points_may_weld(rel, 1.001 * tol)
    if not (weld or _has_duplicate_faces(faces, len(rel)) or
            np.count_nonzero(np.bincount(faces.reshape(-1), minlength=len(rel))) < len(rel)):
        return rel, faces, orig
    import pymeshlab      # only here: a mesh with nothing for these filters never loads it
    ms = _pymeshlab_mesh(rel, faces, orig)

    def step(name: str, fn, **params):
        m = ms.current_mesh()
        v0, f0 = m.vertex_number(), m.face_number()
        getattr(ms, fn)(**params)
        m = ms.current_mesh()
        rep.add(name, "vertices removed", v0 - m.vertex_number())
        rep.add(name, "faces removed", f0 - m.face_number())

    if weld_relative <= 0:
        step("weld", "meshing_remove_duplicate_vertices")
    elif weld:
        # an absolute threshold: pymeshlab's PercentageValue(p) merged only within p / 10^4
        # of the diagonal (measured), 100x tighter than the p / 100 it is documented as
        step("weld", "meshing_merge_close_vertices", threshold=pymeshlab.PureValue(tol))
    step("degenerate", "meshing_remove_null_faces")
    step("duplicate faces", "meshing_remove_duplicate_faces")
    step("unreferenced", "meshing_remove_unreferenced_vertices")
    return _from_pymeshlab(ms)


def _relative(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(points (n, 3) less their box centre, the centre (3,)): clean works relative to it, so
    pymeshlab's float tolerances and the zero-area test are unaffected by a far-away origin; the
    offset is added back in float64."""
    centre = box_centre(points)
    return points - centre, centre


def unchanged(mesh: MeshData) -> tuple[np.ndarray, np.ndarray]:
    """The points (n, 3) float64 and faces (m, 3) int64 that clean returns for a mesh (m > 0) it
    finds nothing to change in: its own arithmetic, relative to the box centre and back, so the
    bits are the same. What runs beside clean on its guess compares these with clean's output."""
    rel, centre = _relative(mesh.points)
    return rel + centre, np.asarray(mesh.faces, np.int64)      # (equal to clean's, not a copy)


def clean(mesh: MeshData, weld_relative: float = TOL.weld_relative) -> tuple[MeshData, CleanReport]:
    """Clean a mesh; returns the new mesh and a report of every change."""
    rep = CleanReport()
    pts, faces = mesh.points, mesh.faces.astype(np.int64)
    if len(faces) == 0:
        return mesh, rep
    rel, centre = _relative(pts)
    r, z = degenerate_faces(rel, faces)
    rep.add("degenerate", "repeated-index faces removed", int(r.sum()))
    rep.add("degenerate", "zero-area faces removed", int(z.sum()))
    orig = np.flatnonzero(~(r | z))          # original face of each face we keep
    faces = np.take(faces, orig, axis=0)
    if len(faces) == 0:
        return mesh.with_(faces=faces, st=None, st_indices=None), rep

    v, f, src = _weld_and_dedupe(rel, faces, orig, weld_relative, rep)
    topo = unique_edges(f, len(v), order=True)
    v2, f2, nsplit = split_nonmanifold_edges(v, f, topo[:2])
    if nsplit:
        rep.add("non-manifold edges", "edges split", nsplit)
        rep.add("non-manifold edges", "vertices added", len(v2) - len(v))
    mp = _manifold_pairs(f2, len(v2), topo if not nsplit else None)
    out_pts, out_faces, src_face = v2, f2, src
    if vertex_fans(f2, len(v2), mp) != len(v2):     # every point is used by now: one fan each, or a repair
        ms = _pymeshlab_mesh(v2, f2, src)        # pymeshlab's repair, where there is one to make
        ms.meshing_repair_non_manifold_vertices()
        out_pts, out_faces, src_face = _from_pymeshlab(ms)
        rep.add("non-manifold vertices", "vertices added", len(out_pts) - len(v2))
    split = bool(nsplit) or len(out_pts) != len(v2)        # repairs that give a position two points
    # the edge topology still holds unless the vertex repair changed the points
    if out_faces is not f2:
        mp = _manifold_pairs(out_faces, len(out_pts))
    oriented, nflip, conflicts = orient_coherently(out_faces, len(out_pts), mp)
    flipped = (oriented[:, 0] != out_faces[:, 0]) | (oriented[:, 1] != out_faces[:, 1]) \
        | (oriented[:, 2] != out_faces[:, 2])
    rep.add("orient", "faces flipped to agree with neighbours", nflip)
    rep.orientable = conflicts == 0
    if conflicts:
        rep.add("orient", "edges left inconsistently oriented (non-orientable surface)", conflicts)
    # flips change no undirected edge: the edge topology above still holds
    oriented, flipped2 = orient_outward(out_pts, oriented, rep, mp)
    flipped ^= flipped2
    st_idx = None
    if mesh.has_st:
        st_idx = np.take(mesh.st_indices, src_face, axis=0)
        st_idx[flipped] = st_idx[flipped][:, ::-1]
    # each cleaned point's source point (corner order survives pymeshlab): animation follows it
    source = np.zeros(len(out_pts), np.int64)
    source[out_faces.reshape(-1)] = np.take(mesh.faces, src_face, axis=0).reshape(-1)
    if mesh.vertex_source is not None:
        source = np.asarray(mesh.vertex_source)[source]
    st = mesh.st if mesh.has_st else None
    if st is not None:     # welded points: their corners' equal st become one (one island, not one per face)
        st, st_idx, merged = weld_st(out_pts, oriented, st, st_idx, distinct_points=weld_relative > 0 and not split)
        rep.add("st", "face corners given the shared st of their point", merged)
    out = mesh.with_(points=out_pts + centre, faces=oriented, st=st, st_indices=st_idx, normals=None,
                     vertex_source=source)
    return out, rep
