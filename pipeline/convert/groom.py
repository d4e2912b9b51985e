"""Grooming: where hairs lean (primvars:fur:comb) and how long they grow (primvars:fur:lengthScale).

A comb is one vector per point in the tangent plane of its smooth normal: its direction is where
the hair leans, its length the lean at the tip in radians, on the same arc as gravity (the
shaders bend shells and fins along it; furpipe.motion mirrors them). Three sources:
- a world direction, projected onto each tangent plane (`comb_from_direction`);
- a tangent-space flow map over the albedo's st, RG as game engines' flow maps (`comb_from_map`);
- a few guide strokes spread to a smooth field (a long diffusion of the guides with the
  connection Laplacian, as in the vector heat method of Sharp, Soliman and Crane 2019, then a
  heat flow of the unit field, its turn spread evenly by a smooth rotation, each guide's pull
  tapered over its neighbourhood: `comb_from_guides`); mesh.tangent counts and places its
  singular points.
Lean then never depends on how the fur's coordinates are oriented.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..mesh.vectors import unit_rows
from ..mesh.tangent import beyond_first_loop, frame_rotations, singular_faces, turns
from ..motion import MAX_BEND
from ..params import TOL
from .guides import Guide, GuideArrays, guide_arrays


def _tangential(v: np.ndarray, normals: np.ndarray) -> np.ndarray:
    return v - normals * np.einsum("ij,ij->i", v, normals)[:, None]


def _scaled(v: np.ndarray, strength: np.ndarray | float, ref: np.ndarray | None = None) -> np.ndarray:
    """v's direction at `strength` radians; 0 where v has no direction (shorter than 1e-6 of ref)."""
    floor = 1e-6 * (np.linalg.norm(ref, axis=1) if ref is not None else 1.0)
    u, _ = unit_rows(v, np.maximum(floor, TOL.tiny))
    return u * np.broadcast_to(np.asarray(strength, np.float64), len(u))[:, None]


def comb_from_direction(normals: np.ndarray, direction, strength: float) -> np.ndarray:
    """(n, 3): a world direction (3,) projected onto each point's tangent plane, `strength`
    radians long; 0 at points whose normal is along it (no tangent component to lean along)."""
    d = np.broadcast_to(np.asarray(direction, np.float64), normals.shape)
    return _scaled(_tangential(d, normals), strength, d)


def point_st_frames(mesh, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, B) (n, 3) each: per point, the world directions of increasing albedo s and t, in its
    tangent plane (area-weighted over its faces; mirrored islands keep their own sense)."""
    from ..mesh.topology import label_sums, st_gradients
    ds, dt = st_gradients(mesh.points, mesh.faces, mesh.st[mesh.st_indices])
    corner_points = mesh.faces.T.reshape(-1)        # corner 0 of every face, then 1, then 2
    T = label_sums(corner_points, np.concatenate([ds, ds, ds]), mesh.n_points)
    B = label_sums(corner_points, np.concatenate([dt, dt, dt]), mesh.n_points)
    return _scaled(_tangential(T, normals), 1.0), _scaled(_tangential(B, normals), 1.0)


def comb_from_map(mesh, normals: np.ndarray, flow: np.ndarray, strength: float) -> np.ndarray:
    """(n, 3) from a flow map (H, W, >=2) over albedo st: R along s and G along t, 0.5 for none,
    the vector's length (at most 1) a share of `strength`."""
    from .maps import sample_at_points
    rg = sample_at_points(mesh, flow)[:, :2] * 2.0 - 1.0
    T, B = point_st_frames(mesh, normals)
    share = np.minimum(np.linalg.norm(rg, axis=1), 1.0)
    return _scaled(T * rg[:, :1] + B * rg[:, 1:2], strength * share)


@dataclass(frozen=True)
class GuidedComb:
    """comb (n, 3); weak (n,) bool: points where the smooth field nearly vanishes (its direction
    is not defined there: the neighbourhood of a singular point)."""

    comb: np.ndarray
    weak: np.ndarray


@dataclass(frozen=True)
class Connection:
    """What the field solves need of a surface (connection_laplacian)."""

    L: object          # (n, n) complex csc: the connection Laplacian
    Ls: object         # (n, n) csc: the scalar Laplacian with the same weights
    area: np.ndarray   # (n,) lumped point areas
    T: np.ndarray      # (n, 3) tangent frames: complex coordinates z = c.T + i c.B
    B: np.ndarray
    h2: float          # mean squared edge length (diffusion times are in these units)


def _edge_laplacian(i: np.ndarray, j: np.ndarray, w: np.ndarray, n: int, r=None):
    """(n, n) csc: sum over the edges (i, j) of w |u_i - r u_j|^2 as a matrix (r: (k,) complex of
    modulus 1, a connection; none: the scalar Laplacian)."""
    from scipy.sparse import coo_matrix
    d = np.bincount(i, weights=w, minlength=n) + np.bincount(j, weights=w, minlength=n)
    rows, cols = np.concatenate([np.arange(n), i, j]), np.concatenate([np.arange(n), j, i])
    off = (-w, -w) if r is None else (-w * r, -w * np.conj(r))
    return coo_matrix((np.concatenate([d, *off]), (rows, cols)), shape=(n, n)).tocsc()


def connection_laplacian(points: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> Connection:
    """The surface's connection Laplacian on its own edges, for fields of complex coordinates
    in topology.normal_frames(normals): sum over edges of w |u_i - r_ij u_j|^2, r_ij carrying j's frame
    into i's by the least rotation of the point normals (the transport the smoothness of a comb
    is measured with), w the cotan weights (potpourri3d's), clamped positive.

    Any triangle soup works: no manifold or orientation is needed (geometry-central's vector heat
    solver refuses non-orientable meshes such as bun_zipper_res2)."""
    import potpourri3d as pp3d

    from ..mesh.topology import face_areas_doubled, normal_frames, unique_edges
    n = len(points)
    T, B = normal_frames(normals)
    e, _ = unique_edges(faces, n)
    i, j = e[:, 0], e[:, 1]
    r = frame_rotations(normals, T, B, i, j)
    cot = pp3d.cotan_laplacian(np.ascontiguousarray(points, np.float64), np.ascontiguousarray(faces, np.int64)).tocsr()
    w = -np.asarray(cot[i, j]).reshape(-1)
    w = np.where(np.isfinite(w), w, 0.0)
    # No edge couples less than 0.3 of the median one. Cotan weights vanish on the diagonals of
    # a triangulated quad mesh (spot) and go negative across obtuse pairs, so a field could turn
    # freely across edges the smoothness bound counts like any other (a wall of 30-51 degrees).
    # A floor at the median smooths more but moves spot's singular points where shells draw the
    # guided comb worse (+11.5% against the strands, bound +10%; the grooming issue's note).
    w = np.maximum(w, 0.3 * max(float(np.median(w)) if len(w) else 0.0, TOL.tiny))
    L, Ls = _edge_laplacian(i, j, w, n, r), _edge_laplacian(i, j, w, n)
    area = np.bincount(faces.reshape(-1), weights=np.repeat(face_areas_doubled(points, faces) / 6.0, 3), minlength=n)
    h2 = float(np.mean(np.sum((points[i] - points[j]) ** 2, axis=1))) if len(e) else 1.0
    return Connection(L, Ls, area, T, B, h2 if h2 > 0 and np.isfinite(h2) else 1.0)


def _harmonic(con: Connection, idx: list[int], values: list[float]) -> np.ndarray:
    """(n,) the smoothest blend of values held at points idx: Ls s = 0 elsewhere (positive
    weights, so it stays within the values' range and equals each at its point; a point given
    two values takes their mean). A slight pull to the mean settles parts no guide reaches."""
    from scipy.sparse import diags
    from scipy.sparse.linalg import spsolve
    n = con.Ls.shape[0]
    cnt = np.bincount(idx, minlength=n)
    held = cnt > 0
    s = np.full(n, float(np.mean(values)))
    s[held] = np.bincount(idx, weights=values, minlength=n)[held] / cnt[held]
    pull = diags(1e-9 * np.maximum(con.area, TOL.tiny) / con.h2)
    A = (con.Ls + pull).tocsr()
    free = np.flatnonzero(~held)
    if len(free):
        rhs = pull.diagonal()[free] * s[free] - A[free][:, np.flatnonzero(held)] @ s[held]
        s[free] = spsolve(A[free][:, free].tocsc(), rhs)
    return s


def _guide_taper(con: Connection, M, z: np.ndarray, q: np.ndarray, idx: np.ndarray, time: float = 16.0) -> np.ndarray:
    """(n,) radians: a smooth turn of the settled field z that takes each guide's neighbourhood
    to the guide's direction, fading over a heat kernel of `time` squared mean edge lengths.
    Where a guide disagrees with the field its neighbours settle into, holding the guide at
    its point alone leaves a one-point cowlick (docs/benchmarks/groom.md measures it). A turn by
    a smooth angle moves no singular point.

    The turn is the blend of heat kernels, one per guided point, that is exact at each: so
    (M + time h2 Ls) turn vanishes off the guided points, and the turn is one sparse solve over
    the free points with the guided ones held, never a points-by-guides kernel matrix (10,000
    guides on spot took 239 s and 2.4 GB that way)."""
    from scipy.sparse.linalg import spsolve
    u = z / np.maximum(np.abs(z), TOL.tiny)
    L = con.L.tocsr()
    held = np.unique(idx)                                    # guides on one point share q: one value
    heard = L.diagonal()[held] * u[held] - L[held] @ u       # sum over j of w_ij r_ij u_j: the neighbours' say
    turn = np.zeros(len(z))
    turn[held] = np.angle(q[held] * np.conj(heard))          # 0 where a guide has no neighbours
    free = np.setdiff1d(np.arange(len(z)), held, assume_unique=True)
    if len(free):
        A = (M + time * con.h2 * con.Ls).tocsr()
        Af = A[free]
        turn[free] = spsolve(Af[:, free].tocsc(), -(Af[:, held] @ turn[held]))
    return np.where(np.isfinite(turn), turn, 0.0)


def _spread_turn(con: Connection, faces: np.ndarray, normals: np.ndarray, z: np.ndarray, q: np.ndarray,
                 idx: np.ndarray, rounds: int = 4, target_deg: float = 25.0) -> np.ndarray:
    """(n,) complex: the field z turned by the smooth angle psi that evens out how far it turns
    across edges: the least squares sum over edges of w (t + psi_j - psi_i)^2 (t: the turn from i
    to j), psi held at the guides (idx) to their directions q. A turn by a smooth angle moves no
    singular point and changes no index, so this is the field with the flow's singular points
    that turns least, in least squares. w is 1 at first: the smoothness bound counts every edge
    alike (the cotan weights vanish on spot's quad diagonals). Then, for `rounds`, each edge
    beyond the singular faces' first loop (beyond_first_loop) that still turns more than
    target_deg weighs (turn / target)^2 more, handing its turn on to its neighbours; the first
    loop, where the turn is forced, keeps its weight. furpipe.bench.groom --field measures the
    rounds against the time they take (docs/benchmarks/groom.md)."""
    from scipy.sparse import identity
    from scipy.sparse.linalg import LinearOperator, cg, splu

    from ..mesh.topology import unique_edges
    n = len(z)
    e, _ = unique_edges(faces, n)
    i, j = e[:, 0], e[:, 1]
    t = turns(normals, con.T, con.B, z, e)
    sing = singular_faces(faces, normals, con.T * z.real[:, None] + con.B * z.imag[:, None])
    beyond = beyond_first_loop(faces, n, sing, e)
    held = np.zeros(n, bool)
    held[idx] = True
    free, h = np.flatnonzero(~held), np.flatnonzero(held)
    psi = np.zeros(n)
    psi[h] = np.angle(q[h] * np.conj(z[h]))
    w = np.ones(len(e))
    lu = None
    for k in range(rounds + 1):
        # the normal equations: Ls psi = sum over edges of w t (+ at i, - at j); a slight pull
        # to 0 settles points of no face and parts no guide reaches
        Ls = (_edge_laplacian(i, j, w, n) + 1e-9 * identity(n)).tocsr()
        b = np.bincount(i, weights=w * t, minlength=n) - np.bincount(j, weights=w * t, minlength=n)
        Lf = Ls[free]
        A, rhs = Lf[:, free].tocsc(), b[free] - Lf[:, h] @ psi[h]
        if lu is None:           # the uniform weights' factors; a round reweighs a few edges, so
            lu = splu(A)         # conjugate gradients preconditioned by them take a few steps
            psi[free] = lu.solve(rhs)
        else:
            psi[free] = cg(A, rhs, x0=psi[free], M=LinearOperator(A.shape, lu.solve), rtol=1e-10, maxiter=200)[0]
        psi = np.where(np.isfinite(psi), psi, 0.0)
        deg = np.degrees(np.abs(t + psi[j] - psi[i]))
        over = beyond & (deg > target_deg)
        if k == rounds or not over.any():
            break
        w = np.where(over, w * (deg / target_deg) ** 2, w)
    return z * np.exp(1j * psi)


def comb_from_guides(points: np.ndarray, faces: np.ndarray, normals: np.ndarray, guides: list[Guide] | GuideArrays,
                     strength: float, smoothing: float = 0.5, iterations: int = 60,
                     spread_rounds: int | None = 4) -> GuidedComb:
    """The guides spread to a smooth tangent field. First the smoothest field that leans the
    guides' way: the guide vectors diffused for a long time (100 squared mean edge lengths) with
    the connection Laplacian (globally smooth, no walls, but fading between guides); then a heat
    flow of the unit field (normalize, diffuse briefly, the guides held) that lifts the fading
    parts back to full lean, turning only near the field's zeros: its singular points. The flow
    leaves their turn bunched where it settled; a turn by a smooth angle spreads it evenly over
    the surface without moving them (_spread_turn), and each guide's pull fades smoothly over its
    neighbourhood (_guide_taper). The lean is each guide's strength at its point, blended
    harmonically between them. docs/benchmarks/groom.md gives its smoothness on 26 guide sets
    and its error against the strands.

    smoothing : diffusion time per step of the flow, in squared mean edge lengths; iterations :
    its steps (the flow's whole time, smoothing x iterations, stays 30); spread_rounds : the
    spread's reweighting rounds (None: no spread; furpipe.bench.groom --field trades them
    against time).
    """
    from scipy.sparse import diags, identity
    from scipy.sparse.linalg import splu
    from scipy.spatial import cKDTree

    con = connection_laplacian(points, faces, normals)
    L, area, bx, by, h2 = con.L, con.area, con.T, con.B, con.h2
    g = guide_arrays(guides)
    used = np.unique(faces)
    # each guide on its nearest used point: a k-d tree, never a guides-by-points distance matrix
    i = used[cKDTree(points[used]).query(g.points)[1]]
    d = g.directions - normals[i] * np.einsum("ij,ij->i", normals[i], g.directions)[:, None]
    dn = np.linalg.norm(d, axis=1)
    keep = dn > 1e-9 * np.linalg.norm(g.directions, axis=1)   # along the normal there: no lean to give
    if not keep.any():
        raise InputError(None, "--comb-guides: every guide points along the surface normal where it sits")
    i, d = i[keep], d[keep] / dn[keep, None]
    q = np.zeros(len(points), complex)
    np.add.at(q, i, np.einsum("ij,ij->i", d, bx[i]) + 1j * np.einsum("ij,ij->i", d, by[i]))
    idx = i
    amp = np.where(np.isnan(g.strengths[keep]), strength, g.strengths[keep])
    M = diags(area) + max(1e-12 * float(area.mean()), TOL.tiny) * identity(len(points))   # points of no face
    far = splu((M + 100.0 * h2 * L).tocsc())
    z = far.solve(area * q)
    lu = splu((M + smoothing * h2 * L).tocsc())
    for _ in range(iterations):
        u = z / np.maximum(np.abs(z), TOL.tiny)
        u[idx] = q[idx]
        z = lu.solve(area * u)
    z = np.where(np.isfinite(z), z, 0)
    if spread_rounds is not None:
        z = _spread_turn(con, faces, normals, z, q, idx, spread_rounds)
    z = z * np.exp(1j * _guide_taper(con, M, z, q, idx))
    z[idx] = q[idx] / np.maximum(np.abs(q[idx]), TOL.tiny) * np.maximum(np.abs(z[idx]), TOL.tiny)   # the guides hold
    world = bx * z.real[:, None] + by * z.imag[:, None]
    if np.ptp(amp) > 0:
        s = _harmonic(con, idx, amp)
    else:
        s = np.full(len(points), amp[0])
    mag = np.abs(z)
    weak = mag < 0.05 * max(float(np.median(mag[used])), TOL.tiny)
    return GuidedComb(_scaled(_tangential(world, normals), np.clip(np.nan_to_num(s), 0.0, MAX_BEND)), weak)


