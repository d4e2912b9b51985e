"""Small vectorized helpers over triangle index arrays, shared by the stages.

Rows are gathered with np.take(a, index, axis=0), not a[index]: numpy's fancy indexing copies
each row through its general iterator, 3-6x slower for the (k, 2) and (k, 3) tables a mesh is
made of (points[faces] at 1.3M faces: 265 ms against 87 ms; st[st_indices]: 215 against 35 ms).
The values are the same. Likewise a reduction over a short axis (min, any, mean over 2 or 3
columns) goes column by column: numpy's is 4-10x slower there (bounds, vectors.row_norms)."""
from __future__ import annotations

import numpy as np

from ..params import TOL
from .vectors import cross3, row_norms, unit_rows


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


def edge_keys(a: np.ndarray, b: np.ndarray, n_points: int) -> np.ndarray:
    """(k,) int64 key of each undirected edge (a, b): min * n + max, the same for (b, a).

    The one encoding every stage uses (unique edges, fins, the validator's fin checks), so keys
    from different stages compare. n_points must exceed every index.
    """
    n = np.int64(max(n_points, 1))
    a = np.asarray(a, np.int64)
    b = np.asarray(b, np.int64)
    key = np.minimum(a, b)
    key *= n
    key += np.maximum(a, b)
    return key


def directed_edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(3m,) int64 start and end points of each face's edges; row 3f + c runs from corner c to c + 1."""
    f = np.asarray(faces, np.int64)
    return f.reshape(-1), f[:, [1, 2, 0]].reshape(-1)


def edge_end_corners(rows: np.ndarray) -> np.ndarray:
    """The corners (3f + c, flat over faces (m, 3)) where directed edges `rows` (directed_edges'
    rows 3f + c, which start at corner c) end: corner c + 1 of the same face (2 -> 0)."""
    return rows + 1 - 3 * (rows % 3 == 2)


def st_gradients(points: np.ndarray, faces: np.ndarray, st_tri: np.ndarray):
    """Per-triangle world offsets per unit of s and of t (dP/ds, dP/dt), (m, 3) float64 each.

    st_tri : (m, 3, 2) the corners' st. A triangle whose st area is under TOL.uv_zero_area has
    no gradient: both are 0 there (callers take their own fallback), never a division by ~0.
    """
    p = np.take(points, faces, axis=0)
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    d1, d2 = st_tri[:, 1] - st_tri[:, 0], st_tri[:, 2] - st_tri[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    r = np.divide(1.0, det, out=np.zeros_like(det), where=np.abs(det) > TOL.uv_zero_area)
    dPds = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r[:, None]
    dPdt = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * r[:, None]
    return dPds, dPdt


def sorted_edges(faces: np.ndarray, n_points: int):
    """The faces' directed edges a -> b ((3m,) int64 each; row 3f + c runs from corner c to
    c + 1), their undirected keys (3m,), and the stable order that sorts the keys (3m,): equal
    edges together, in face order (what fins and the fur coordinates' face graph group by)."""
    a, b = directed_edges(faces)
    key = edge_keys(a, b, n_points)
    return a, b, key, stable_order(key)


def unique_edges(faces: np.ndarray, n_points: int, order: bool = False):
    """Unique undirected edges of a triangle mesh.

    Returns
    -------
    edges : (e, 2) int64
        Sorted pairs (lo, hi), ordered by key lo * n + hi.
    inverse : (3m,) int64
        Unique-edge index of each directed edge; row 3f + c is face f's edge from corner c to c + 1.
    order : (3m,) int64, with order=True
        The stable order of the directed edges by inverse (sorted_edges' order): the sort the
        unique edges come from, for callers that group the directed edges by edge.
    """
    n = np.int64(max(n_points, 1))
    uk, inverse, o = _unique_sorted(edge_keys(*directed_edges(faces), n_points))
    edges = np.stack([uk // n, uk % n], axis=1)
    return (edges, inverse, o) if order else (edges, inverse)


def edge_hops(edges: np.ndarray, n_points: int, seeds: np.ndarray, depth: int) -> np.ndarray:
    """(e,) int64: for each edge (e, 2), the fewest edges from either end to a seed point
    (seeds: (n_points,) bool), counted up to depth; depth + 1 for edges farther, or where no seed
    is reached."""
    from scipy.sparse import coo_matrix
    a = np.concatenate([edges[:, 0], edges[:, 1]])
    b = np.concatenate([edges[:, 1], edges[:, 0]])
    adj = coo_matrix((np.ones(len(a)), (a, b)), shape=(n_points, n_points)).tocsr()
    hops = np.where(seeds, 0, depth + 1)
    reached = seeds.astype(np.float64)
    for d in range(1, depth + 1):           # a loop over rings, each a sparse product
        reached = np.minimum(reached + adj @ reached, 1.0)
        hops[(reached > 0) & (hops > d)] = d
    return np.minimum(hops[edges[:, 0]], hops[edges[:, 1]]) if len(edges) else np.zeros(0, np.int64)


# nearest_source's relaxation rounds from this many nodes; scipy's dijkstra below. The rounds
# hold the GIL only between numpy calls, where dijkstra holds it throughout, and from here on
# they are also the faster: 1M faces' graphs 0.17-0.37 s against 0.45-0.60 s, 400k 0.07 s
# against 0.13 s. Below, their fixed cost per round tells: the 100k-face skull's graphs, 0.30 s
# in all against 0.13 s.
ROUNDS_FROM = 250_000


def nearest_source(g, sources: np.ndarray, rounds_from: int = ROUNDS_FROM) -> np.ndarray:
    """(n,) int64: for each node of g (a CSR (n, n) graph, symmetric, with positive weights) the
    index into sources (k,) int (ascending, distinct) of its nearest along the graph, -1 where
    none reaches it: multi-source shortest paths. From rounds_from nodes by rounds of relaxation
    from the nodes whose distance fell in the round before, each round vectorized (about one
    relaxation per edge on a face graph); below, by scipy's dijkstra (min_only).

    The rounds reach the distances dijkstra does (each node's least sum over a neighbour, in
    float64), so the labels are its labels but for exact ties, where the earlier round, then the
    lower neighbour, wins: equal on the 12 meshes and the random graphs checked.
    """
    if g.shape[0] < rounds_from:
        from scipy.sparse.csgraph import dijkstra
        _, _, src = dijkstra(g, directed=False, indices=sources, min_only=True, return_predecessors=True)
        return np.where(src < 0, -1, np.searchsorted(sources, src)).astype(np.int64)
    n = g.shape[0]
    indptr = g.indptr.astype(np.int64)
    indices, weights = g.indices, g.data
    dist = np.full(n, np.inf)
    label = np.full(n, -1, np.int64)
    front = np.asarray(sources, np.int64)
    dist[front] = 0.0
    label[front] = np.arange(len(front))
    while front.size:
        start = indptr[front]
        count = indptr[front + 1] - start
        total = int(count.sum())
        edge = np.arange(total) + np.repeat(start - (np.cumsum(count) - count), count)
        to = indices[edge]
        d = np.repeat(dist[front], count) + weights[edge]
        better = d < dist[to]
        to, d = to[better], d[better]
        lab = np.repeat(label[front], count)[better]
        np.minimum.at(dist, to, d)
        won = d == dist[to]
        front, first = np.unique(to[won], return_index=True)    # the first winner of each node
        label[front] = lab[won][first]
    return label


def face_components(faces: np.ndarray, n_points: int, ordered: bool = True) -> tuple[int, np.ndarray]:
    """Connected components through shared points: (count, (m,) int64 label per face), numbered
    in the order of their first faces. ordered=False: numbered as the search met them, in
    [0, n_points) (the count is still of the components with faces), for callers that only
    group or sum by them (the renumbering is a sort: 22 ms at 1M faces)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    m = len(faces)
    if m == 0:
        return 0, np.zeros(0, np.int64)
    f = np.asarray(faces, np.int64)
    rows = np.concatenate([f[:, 0], f[:, 1]])
    cols = np.concatenate([f[:, 1], f[:, 2]])
    g = coo_matrix((np.ones(2 * m, np.int8), (rows, cols)), shape=(n_points, n_points))
    _, lab = connected_components(g, directed=False)
    if not ordered:
        lab_f = lab[f[:, 0]].astype(np.int64)
        return int(np.count_nonzero(np.bincount(lab_f))), lab_f
    _, lab_f = unique_inverse(lab[f[:, 0]])
    return int(lab_f.max()) + 1, lab_f.astype(np.int64)


def normal_frames(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, B) (n, 3) each: a right-handed unit frame of the plane of each unit normal (T x B = n),
    T across the axis the normal is least along; 0 where the normal is 0."""
    a = np.where(np.abs(normals[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    t = unit_rows(cross3(normals, a), 0.0)[0]
    return t, cross3(normals, t)


def corner_rows(points: np.ndarray, faces: np.ndarray):
    """The faces' (m, 3) first, second and third corners over points (n, d), three contiguous
    gathers (a generator): the cross products and sums over them run faster than over the
    strided columns of one (m, 3, d) gather, with the same values."""
    return (np.take(points, faces[:, k], axis=0) for k in range(3))


def face_areas_doubled(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m,) float64: twice the area of each triangle."""
    a, b, c = corner_rows(points, faces)
    return row_norms(cross3(b - a, c - a))


def triangle_normals(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangles by their corners a, b, c (m, 3) each: (m, 3) unit normals (0 where a triangle
    has no area) and (m,) twice their areas (0 there too). For callers that hold the corners."""
    return unit_rows(cross3(b - a, c - a))


def face_normals(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """triangle_normals of the faces (m, 3) over points (n, 3)."""
    return triangle_normals(*corner_rows(points, faces))


def morton_codes(q: np.ndarray) -> np.ndarray:
    """(m,) int64 interleaved bits of (m, 3) integer coordinates in 0..1023: a Morton (Z-order)
    curve, so rows near each other in space are mostly near each other in code order."""
    def spread(x):
        x = (x | (x << 16)) & 0x030000FF
        x = (x | (x << 8)) & 0x0300F00F
        x = (x | (x << 4)) & 0x030C30C3
        return (x | (x << 2)) & 0x09249249
    q = q.astype(np.int64)
    return spread(q[:, 0]) | (spread(q[:, 1]) << 1) | (spread(q[:, 2]) << 2)


def quantize_box(points: np.ndarray, cells: int = 1024) -> np.ndarray:
    """(k, 3) float64 coordinates of points (k, 3), k > 0, in 0 .. cells - 1 over their bounding
    box (non-finite ones at 0): the input of morton_codes."""
    p = np.asarray(points, np.float64)
    lo, hi = bounds(p)
    q = np.clip((p - lo) / np.maximum(hi - lo, 1e-300) * (cells - 1.0), 0, cells - 1)
    return np.where(np.isfinite(q), q, 0)


def stable_order(key: np.ndarray) -> np.ndarray:
    """(n,) int64: the permutation that sorts key (n,) int, ties in input order: the same as
    argsort(kind="stable"). One sort of key x n + position, whose values are all distinct, so any
    sort gives the one answer: numpy sorts int64 2-6x faster than it argsorts (35 ms against
    190 ms at 1.3M, 0.11 s against 0.24 s for 3.9M edge keys). Where a key is negative or
    key x n would not fit in int64, argsort itself."""
    n = len(key)
    if n and (int(key.min()) < 0 or int(key.max()) >= (2 ** 63 - 1) // n - 1):
        return np.argsort(key, kind="stable")
    k = np.array(key, np.int64)                 # a copy, then in place: two (n,) int64 at most
    k *= n
    k += np.arange(n, dtype=np.int64)
    k.sort()
    k %= n
    return k


def unique_inverse(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """np.unique(key, return_inverse=True) for (n,) int keys: the sorted distinct values (u,) and
    (n,) int64 the place of each key among them. Through stable_order, 2x faster (0.16 s against
    0.34 s for 3.9M corner keys); any order that sorts the keys gives the same answer."""
    return _unique_sorted(key)[:2]


def is_renumbering(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether b (n,) int equals unique_inverse(a)[1] for a (n,) int: a's values renumbered
    0, 1, ... in their order. A table from a's values, not a sort (10 ms against 0.1 s at 1M)."""
    a, b = np.asarray(a).reshape(-1), np.asarray(b).reshape(-1)
    if a.shape != b.shape:
        return False
    if not len(a):
        return True
    lo, hi = int(a.min()), int(a.max())
    if lo < 0 or hi > 4 * len(a) + 1024:               # sparse values: the sort itself
        return bool(np.array_equal(unique_inverse(a)[1], b))
    table = np.full(hi + 1, -1, np.int64)
    table[a] = b                                        # one of each value's b: all of them, if consistent
    used = table[table >= 0] if int(b.min()) >= 0 else table[:0]
    return bool(np.array_equal(table[a], b) and np.count_nonzero(np.bincount(a, minlength=hi + 1)) == len(used)
                and np.array_equal(used, np.arange(len(used))))


def _unique_sorted(key: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """unique_inverse's two arrays and the stable order (n,) int64 they come from."""
    key = np.asarray(key).reshape(-1)
    o = stable_order(key)
    ks = key[o]
    new = np.empty(len(ks), bool)
    if len(ks):
        new[0] = True
        np.not_equal(ks[1:], ks[:-1], out=new[1:])
    inverse = np.empty(len(ks), np.int64)
    inverse[o] = np.cumsum(new) - 1
    return ks[new], inverse, o


def default_tile_size(points: np.ndarray) -> float:
    """One fur tile spans 1/TOL.tiles_per_diagonal of the bounding-box diagonal of `points`
    unless the user says otherwise (convert; the preview, for assets that record no tile)."""
    return bbox_diagonal(points) / TOL.tiles_per_diagonal


def bounds(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), (d,) each in a's dtype: the least and greatest value of each column of a (k, d),
    k > 0 (NaN where the column holds one, as min and max give). Column by column: numpy's
    min(axis=0) over a (k, 3) array is 15x slower (25 ms against 1.5 ms at 655k rows)."""
    a = np.asarray(a)
    cols = range(a.shape[1])
    return np.array([a[:, j].min() for j in cols], a.dtype), np.array([a[:, j].max() for j in cols], a.dtype)


def box_centre(points: np.ndarray) -> np.ndarray:
    """(d,) the centre of the bounding box of points (k, d), k > 0."""
    lo, hi = bounds(points)
    return (hi + lo) * 0.5


def bbox_diagonal(points: np.ndarray) -> float:
    """Length of the bounding-box diagonal (0 for no points)."""
    if len(points) == 0:
        return 0.0
    lo, hi = bounds(points)
    return float(np.linalg.norm(hi - lo))


def zero_area(points: np.ndarray) -> float:
    """The area at or under which a face over these points is zero-area: TOL.zero_area_relative
    x the bounding-box diagonal squared (relative, so a mesh's units do not matter)."""
    d = bbox_diagonal(points)
    return TOL.zero_area_relative * d * d


def label_sums(labels: np.ndarray, values: np.ndarray, k: int) -> np.ndarray:
    """(k, d) float64: the rows of values (n, d) summed by their labels (n,) int in [0, k). A
    bincount per column, in input order like np.add.at and so equal to it bit for bit, 3x
    faster (23 ms against 78 ms for 1M rows of 3)."""
    return np.stack([np.bincount(labels, weights=values[:, j], minlength=k) for j in range(values.shape[1])], 1) \
        if values.shape[1] else np.zeros((k, 0))


def label_argmin(labels: np.ndarray, values: np.ndarray, k: int) -> np.ndarray:
    """(k,) int64: for each label in [0, k) the first row of its least value, -1 where it has
    none; labels (n,) int, values (n,) float without NaN. What a stable sort by (label, value)
    puts first in each label's run (np.lexsort((values, labels))), without the sort: 9 ms
    against 0.37 s at 1M rows."""
    n = len(labels)
    least = np.full(k, np.inf)
    np.minimum.at(least, labels, values)
    at = np.flatnonzero(values == least[labels])
    first = np.full(k, n, np.int64)
    np.minimum.at(first, labels[at], at)
    return np.where(first < n, first, -1)


def row_groups(a: np.ndarray) -> tuple[np.ndarray, int]:
    """((k,) int64 ids, their count): rows of a (k, c) integer array get one id where they are
    equal. A sort by columns: 3-4x faster than np.unique(axis=0), which compares whole rows."""
    if len(a) == 0:
        return np.zeros(0, np.int64), 0
    o = np.lexsort(a.T[::-1])
    s = np.take(a, o, axis=0)
    new = np.zeros(len(a), bool)
    for j in range(a.shape[1]):                  # column by column: any(axis=1) over c is 10x slower
        new[1:] |= s[1:, j] != s[:-1, j]
    ids = np.empty(len(a), np.int64)
    ids[o] = np.cumsum(new)
    return ids, int(ids.max()) + 1


def weld_st(points: np.ndarray, faces: np.ndarray, st: np.ndarray, st_indices: np.ndarray,
            distinct_points: bool = False):
    """Give the corners at one position that carry equal st one index.

    Exporters often write one st per face corner without indices (Blender's USD export, unwelded
    glTF): every face is then an island of its own, and charts, mirrored islands and seams are
    counted wrong. Corners of the same point with bit-equal st values share the smallest of their
    indices; unused values are dropped, the rest keep their order.

    points : (n, 3) float (corners at bit-equal positions count as one point, so split vertices
    weld too); faces, st_indices : (m, 3) int; st : (k, 2) float. Returns (st, st_indices,
    corners re-indexed); the inputs themselves where nothing merges. distinct_points: no two
    points share a position (a welded mesh), so points are compared by index, not by sorting.
    """
    if distinct_points:
        f = np.asarray(faces, np.int64).reshape(-1)
    else:
        pos = np.ascontiguousarray(np.asarray(points, np.float64) + 0.0).view(np.int64).reshape(-1, 3)
        f = row_groups(pos)[0][np.asarray(faces, np.int64).reshape(-1)]
    si = np.asarray(st_indices, np.int64).reshape(-1)
    if not len(f):
        return st, st_indices, 0
    # one id per distinct st value (over the k values, not the 3m corners); where every index
    # holds its own value, nothing can merge
    bits = np.ascontiguousarray(np.asarray(st, np.float64) + 0.0).view(np.int64).reshape(-1, 2)   # + 0.0: -0.0 is 0.0
    vid, n_values = row_groups(bits)
    if n_values == len(bits):
        return st, st_indices, 0
    key = f * np.int64(n_values) + vid[si]                  # (point, value): < 2^63 for any real mesh
    o = np.lexsort((si, key))
    same = key[o][1:] == key[o][:-1]
    start = np.concatenate([[True], ~same])
    canon = si[o][start][np.cumsum(start) - 1]             # the group's smallest index (sorted last by si)
    moved = int((canon != si[o]).sum())
    if moved == 0:
        return st, st_indices, 0
    new = np.empty_like(si)
    new[o] = canon
    used, inv = unique_inverse(new)
    return np.asarray(st)[used], inv.reshape(np.shape(st_indices)), moved


def gpu_vertices(faces: np.ndarray, *index_sets: np.ndarray):
    """One GPU vertex per distinct (point, index, index, ...) corner, so every coordinate set's
    seams split vertices but points do not.

    faces, index_sets : (m, 3) int. Returns vert_point (v,) int64, the point of each GPU vertex;
    one (v,) int64 array per index set, its index there; tris (m, 3) uint32 over GPU vertices.
    """
    inv = faces.astype(np.int64).reshape(-1)
    span = int(inv.max()) + 1 if inv.size else 1          # the key's values lie in [0, span)
    for ix in index_sets:
        ix = ix.astype(np.int64).reshape(-1)
        r = int(ix.max()) + 1 if ix.size else 1
        if span * r >= 1 << 62:         # would overflow int64: number the keys so far first
            _, inv = unique_inverse(inv)
            span = int(inv.max()) + 1 if inv.size else 1
        # (point, index, ...) keys in the order of their tuples, so one sort at the end numbers
        # the corners as a sort per set would (0.12 s less per set at 1M faces)
        inv = inv * r + ix
        span *= r
    if index_sets:
        _, inv = unique_inverse(inv)
    corner = np.zeros(int(inv.max()) + 1 if inv.size else 0, np.int64)
    corner[inv] = np.arange(len(inv))
    vert_point = np.take(faces.reshape(-1), corner).astype(np.int64)
    return (vert_point, *[np.take(ix.reshape(-1), corner).astype(np.int64) for ix in index_sets],
            inv.reshape(-1, 3).astype(np.uint32))
