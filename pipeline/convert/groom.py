"""Grooming: where hairs lean (primvars:fur:comb) and how long they grow (primvars:fur:lengthScale).

A comb is one vector per point in the tangent plane of its smooth normal: its direction is where
the hair leans, its length the lean at the tip in radians, on the same arc as gravity (the
shaders bend shells and fins along it; furpipe.motion mirrors them). Three sources:
- a world direction, projected onto each tangent plane (`comb_from_direction`);
- a tangent-space flow map over the albedo's st, RG as game engines' flow maps (`comb_from_map`);
- a few guide strokes spread to a smooth field (a long diffusion of the guides with the
  connection Laplacian, as in the vector heat method of Sharp, Soliman and Crane 2019, then a
  heat flow of the unit field, its turn spread evenly by a smooth rotation, each guide's pull
  tapered over its neighbourhood), with its singular points counted and placed
  (`comb_from_guides`, `comb_index`, `comb_summary`).
Lean then never depends on how the fur's coordinates are oriented.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..motion import MAX_BEND
from ..params import TOL


def _tangential(v: np.ndarray, normals: np.ndarray) -> np.ndarray:
    return v - normals * np.einsum("ij,ij->i", v, normals)[:, None]


def _scaled(v: np.ndarray, strength: np.ndarray | float, ref: np.ndarray | None = None) -> np.ndarray:
    """v's direction at `strength` radians; 0 where v has no direction (shorter than 1e-6 of ref)."""
    ln = np.linalg.norm(v, axis=1)
    floor = 1e-6 * (np.linalg.norm(ref, axis=1) if ref is not None else 1.0)
    ok = np.isfinite(ln) & (ln > np.maximum(floor, TOL.tiny))
    out = np.zeros_like(v)
    out[ok] = v[ok] / ln[ok, None] * np.broadcast_to(np.asarray(strength, np.float64), ln.shape)[ok, None]
    return out


def comb_from_direction(normals: np.ndarray, direction, strength: float) -> np.ndarray:
    """(n, 3): a world direction (3,) projected onto each point's tangent plane, `strength`
    radians long; 0 at points whose normal is along it (no tangent component to lean along)."""
    d = np.broadcast_to(np.asarray(direction, np.float64), normals.shape)
    return _scaled(_tangential(d, normals), strength, d)


def point_st_frames(mesh, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, B) (n, 3) each: per point, the world directions of increasing albedo s and t, in its
    tangent plane (area-weighted over its faces; mirrored islands keep their own sense)."""
    from ..mesh.topology import st_gradients
    ds, dt = st_gradients(mesh.points, mesh.faces, mesh.st[mesh.st_indices])
    n = mesh.n_points
    T = np.zeros((n, 3))
    B = np.zeros((n, 3))
    for c in range(3):
        np.add.at(T, mesh.faces[:, c], ds)
        np.add.at(B, mesh.faces[:, c], dt)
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
class Guide:
    point: np.ndarray        # (3,) world
    direction: np.ndarray    # (3,) world
    strength: float | None   # radians; None: the option's


def read_guides(path: str | Path) -> list[Guide]:
    """Guide strokes from JSON ({"guides": [{"point": [x, y, z], "direction": [dx, dy, dz],
    "strength": radians?}, ...]}, or a bare list of those) or USD BasisCurves (each curve's first
    two points: where it starts and where it heads)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "--comb-guides: no such file")
    if path.suffix.lower() in (".usd", ".usda", ".usdc", ".usdz"):
        return _guides_from_usd(path)
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError(path, f"guides are not JSON or USD ({e})") from None
    rows = data.get("guides") if isinstance(data, dict) else data
    if not isinstance(rows, list) or not rows:
        raise InputError(path, 'guides must be a list of {"point": [x, y, z], "direction": [dx, dy, dz]}')
    out = []
    for i, g in enumerate(rows):
        try:
            p = np.asarray(g["point"], np.float64).reshape(3)
            d = np.asarray(g["direction"], np.float64).reshape(3)
            s = None if g.get("strength") is None else float(g["strength"])
        except (KeyError, TypeError, ValueError, AttributeError):
            raise InputError(path, f"guide {i}: needs a point and a direction of three numbers each") from None
        if not (np.isfinite(p).all() and np.isfinite(d).all() and np.linalg.norm(d) > 0) or \
                (s is not None and not (np.isfinite(s) and 0 <= s <= MAX_BEND)):
            raise InputError(path, f"guide {i}: point and direction must be finite, the direction non-zero, "
                                   f"the strength in 0..{MAX_BEND}")
        out.append(Guide(p, d, s))
    return out


def _guides_from_usd(path: Path) -> list[Guide]:
    from pxr import Usd, UsdGeom

    from ..asset import open_stage
    stage = open_stage(path)
    out = []
    for prim in Usd.PrimRange(stage.GetPseudoRoot()):
        if not prim.IsA(UsdGeom.BasisCurves):
            continue
        c = UsdGeom.BasisCurves(prim)
        pts = np.asarray(c.GetPointsAttr().Get() or [], np.float64).reshape(-1, 3)
        counts = np.asarray(c.GetCurveVertexCountsAttr().Get() or [], np.int64)
        m = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()), np.float64)
        pts = pts @ m[:3, :3] + m[3, :3]
        start = np.concatenate([[0], np.cumsum(counts)[:-1]]) if len(counts) else np.zeros(0, np.int64)
        for s0, n in zip(start, counts):
            if n >= 2 and s0 + 1 < len(pts) and np.isfinite(pts[s0:s0 + 2]).all() and \
                    np.linalg.norm(pts[s0 + 1] - pts[s0]) > 0:
                out.append(Guide(pts[s0], pts[s0 + 1] - pts[s0], None))
    if not out:
        raise InputError(path, "holds no BasisCurves with two distinct points to guide the comb")
    return out


@dataclass(frozen=True)
class GuidedComb:
    """comb (n, 3); weak (n,) bool: points where the smooth field nearly vanishes (its direction
    is not defined there: the neighbourhood of a singular point)."""

    comb: np.ndarray
    weak: np.ndarray


def transport(v: np.ndarray, n_from: np.ndarray, n_to: np.ndarray) -> np.ndarray:
    """(k, 3): vectors v carried from the tangent planes of n_from to those of n_to by the least
    rotation (about n_from x n_to); unchanged where the normals agree, reversed where they are
    opposite (no axis: the plane is the same)."""
    k = np.cross(n_from, n_to)
    sn = np.linalg.norm(k, axis=1)
    ku = np.divide(k, sn[:, None], out=np.zeros_like(k), where=sn[:, None] > TOL.tiny)
    th = np.arctan2(sn, np.einsum("ij,ij->i", n_from, n_to))[:, None]
    return (np.cos(th) * v + np.sin(th) * np.cross(ku, v)
            + (1.0 - np.cos(th)) * ku * np.einsum("ij,ij->i", ku, v)[:, None])


def frame_rotations(normals: np.ndarray, T: np.ndarray, B: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(k,) complex of modulus 1: r carrying a vector's complex coordinate in point j's frame
    (topology.normal_frames) into point i's, by the least rotation between their normals."""
    tj = transport(T[j], normals[j], normals[i])
    r = np.einsum("ij,ij->i", tj, T[i]) + 1j * np.einsum("ij,ij->i", tj, B[i])
    return np.divide(r, np.abs(r), out=np.ones_like(r), where=np.abs(r) > TOL.tiny)


def _turns(normals: np.ndarray, T: np.ndarray, B: np.ndarray, z: np.ndarray, e: np.ndarray) -> np.ndarray:
    """(k,) radians in [-pi, pi]: how far the field of complex coordinates z (n,) in the frames
    (T, B) turns from e[:, 0] to e[:, 1] (e: (k, 2)), after the least rotation of the normals;
    0 where either end has no lean."""
    r = frame_rotations(normals, T, B, e[:, 0], e[:, 1])
    return np.angle(r * z[e[:, 1]] * np.conj(z[e[:, 0]]))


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
    its point alone leaves a one-point cowlick (over comb_from_guides' 26 guide sets, 51 edges
    at guides turned more than 30 degrees beyond the singular faces' two rings; 15 with the
    taper). A turn by a smooth angle moves no singular point."""
    from scipy.sparse.linalg import splu
    u = z / np.maximum(np.abs(z), TOL.tiny)
    L = con.L.tocsr()
    heard = L.diagonal()[idx] * u[idx] - L[idx] @ u          # sum over j of w_ij r_ij u_j: the neighbours' say
    delta = np.angle(q[idx] * np.conj(heard))                # 0 where a guide has no neighbours
    rhs = np.zeros((len(z), len(idx)))
    rhs[idx, np.arange(len(idx))] = con.area[idx]
    kern = splu((M + time * con.h2 * con.Ls).tocsc()).solve(rhs)          # (n, g) heat kernels
    c = np.linalg.lstsq(kern[idx], delta, rcond=None)[0]     # exact at every guide (two on one point: their mean)
    turn = kern @ c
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
    loop, where the turn is forced, keeps its weight.

    Over comb_from_guides' 26 guide sets, edges over 30 degrees beyond the singular faces' first
    loop: 269 without this pass, 74 with the uniform weights alone, 27 after 4 rounds (20 of
    them where two of spot's random guides 5 edges apart differ by 143 degrees: at least 29 per
    edge between them); furpipe.bench.groom --field gives them with the time for each count of
    rounds."""
    from scipy.sparse import identity
    from scipy.sparse.linalg import LinearOperator, cg, splu

    from ..mesh.topology import unique_edges
    n = len(z)
    e, _ = unique_edges(faces, n)
    i, j = e[:, 0], e[:, 1]
    t = _turns(normals, con.T, con.B, z, e)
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


def comb_from_guides(points: np.ndarray, faces: np.ndarray, normals: np.ndarray, guides: list[Guide],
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
    harmonically between them.

    Measured over 26 sets of three guides on five meshes (spot's test set and five seeded sets
    each on spot, bunny, hand_lowres, Fox and fandisk; the grooming issue's notes), edges
    turning more than 30 degrees beyond the singular points' first loops (beyond_first_loop):
    269 after the flow and taper alone, 27 with the spread (0 on spot's test set; 20 of them
    where two random guides on spot, 5 edges apart, differ by 143 degrees). The comb bench
    draws the spread field as well as the one before: against the uncombed error, +9.0% and
    +9.3% on two sets of four fur tiles (+9.0% and +9.5% before; bound +10%).

    smoothing : diffusion time per step of the flow, in squared mean edge lengths; iterations :
    its steps (the flow's whole time, smoothing x iterations, stays 30); spread_rounds : the
    spread's reweighting rounds (None: no spread; furpipe.bench.groom --field trades them
    against time).
    """
    from scipy.sparse import diags, identity
    from scipy.sparse.linalg import splu

    con = connection_laplacian(points, faces, normals)
    L, area, bx, by, h2 = con.L, con.area, con.T, con.B, con.h2
    used = np.unique(faces)
    q = np.zeros(len(points), complex)
    idx, amp = [], []
    for g in guides:             # a few strokes: a loop over guides, not over points
        i = used[int(np.argmin(np.linalg.norm(points[used] - g.point, axis=1)))]
        d = g.direction - normals[i] * float(normals[i] @ g.direction)
        if not np.linalg.norm(d) > 1e-9 * np.linalg.norm(g.direction):
            continue             # along the normal there: no lean to give
        d = d / np.linalg.norm(d)
        q[i] += float(d @ bx[i]) + 1j * float(d @ by[i])
        idx.append(int(i))
        amp.append(strength if g.strength is None else g.strength)
    if not idx:
        raise InputError(None, "--comb-guides: every guide points along the surface normal where it sits")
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
        z = _spread_turn(con, faces, normals, z, q, np.asarray(idx), spread_rounds)
    z = z * np.exp(1j * _guide_taper(con, M, z, q, np.asarray(idx)))
    z[idx] = q[idx] / np.maximum(np.abs(q[idx]), TOL.tiny) * np.maximum(np.abs(z[idx]), TOL.tiny)   # the guides hold
    world = bx * z.real[:, None] + by * z.imag[:, None]
    if len(set(amp)) > 1:
        s = _harmonic(con, idx, amp)
    else:
        s = np.full(len(points), amp[0])
    mag = np.abs(z)
    weak = mag < 0.05 * max(float(np.median(mag[used])), TOL.tiny)
    return GuidedComb(_scaled(_tangential(world, normals), np.clip(np.nan_to_num(s), 0.0, MAX_BEND)), weak)


def _frame_coords(normals: np.ndarray, comb: np.ndarray):
    """(T, B, z): the points' tangent frames (topology.normal_frames) and the comb's complex
    coordinates in them, (n,) complex."""
    from ..mesh.topology import normal_frames
    T, B = normal_frames(normals)
    return T, B, np.einsum("ij,ij->i", comb, T) + 1j * np.einsum("ij,ij->i", comb, B)


def comb_index(faces: np.ndarray, normals: np.ndarray, comb: np.ndarray) -> np.ndarray:
    """(m,) int64: the comb field's index in each face, +1 where it leaves or meets a point or
    circles it, -1 at a saddle, 0 elsewhere; on a closed surface they sum to its Euler
    characteristic. Measured with the connection the field is solved and judged with: the turn
    between corners after the least rotation of their normals, less the face's holonomy (the
    rotation that transport gathers around it). Projecting the corners onto the face's plane
    instead, as before, missed some where the surface bends fast and reported others where there
    are none (16 guided fields on five meshes: 14 missed in 8 of them, 5 false in 4; most on Fox
    and hand_lowres)."""
    T, B, z = _frame_coords(normals, comb)
    turn = np.zeros(len(faces))
    hol = np.ones(len(faces), complex)
    for k in range(3):           # the three edges of every face, vectorized over faces
        i, j = faces[:, k], faces[:, (k + 1) % 3]
        r = frame_rotations(normals, T, B, i, j)
        turn += np.angle(r * z[j] * np.conj(z[i]))      # 0 where a corner's comb is 0
        hol *= r
    return np.rint((turn - np.angle(hol)) / (2.0 * np.pi)).astype(np.int64)


def singular_faces(faces: np.ndarray, normals: np.ndarray, comb: np.ndarray) -> np.ndarray:
    """(k,) int64: faces holding a singular point of the comb field: a non-zero index
    (comb_index), or a comb that vanishes at some corners but not all."""
    zero = np.linalg.norm(comb[faces], axis=2) <= 1e-9
    vanishes = zero.any(axis=1) & ~zero.all(axis=1)
    return np.flatnonzero((comb_index(faces, normals, comb) != 0) | vanishes)


def edge_turns(faces: np.ndarray, normals: np.ndarray, comb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(edges (e, 2) int64, degrees (e,)): how far the comb turns across each edge after the
    least rotation of the normals (the connection comb_index and the field solves use); 0 where
    either end has no lean."""
    from ..mesh.topology import unique_edges
    T, B, z = _frame_coords(normals, comb)
    e, _ = unique_edges(faces, len(comb))
    return e, np.degrees(np.abs(_turns(normals, T, B, z, e)))


def beyond_first_loop(faces: np.ndarray, n_points: int, sing: np.ndarray, e: np.ndarray) -> np.ndarray:
    """(k,) bool: the edges e (k, 2) whose ends are both two or more edges from every corner of
    the singular faces sing: beyond each singular point's first loop (the ring through its
    corners' neighbours). Inside it the turn is forced: round a point of index k the first loop
    turns by 360 k degrees less the curvature it holds, over only 8-12 edges, so some edge there
    turns by more than TOL.comb_turn_deg on any mesh (spot's test field: 24 to 40 degrees per
    edge on average round each of its ten, at most 35 to 54). Beyond it a smooth comb need not."""
    return singular_rings(faces, n_points, sing, e, 2) >= 2


def singular_rings(faces: np.ndarray, n_points: int, sing: np.ndarray, e: np.ndarray, depth: int) -> np.ndarray:
    """(k,) int64: the rings each edge of e (k, 2) lies out from the corners of the singular
    faces sing (0: it touches one), counted up to depth (depth + 1 beyond; topology.edge_hops)."""
    from ..mesh.topology import edge_hops
    corner = np.zeros(n_points, bool)
    corner[faces[sing].reshape(-1)] = True
    return edge_hops(e, n_points, corner, depth)


def comb_summary(points: np.ndarray, faces: np.ndarray, normals: np.ndarray, comb: np.ndarray) -> dict:
    """What convert reports of a comb: its singular points (where each is: the centroid of its
    face, and its index: +1 a whorl, -1 a parting's saddle, 0 where the comb fades to nothing
    across the face), the edges beyond their first loops (beyond_first_loop) that turn more than
    TOL.comb_turn_deg, the largest lean, and the mesh's connected parts with the count of those
    that lean nowhere (no guide reaches a part the guides are not on; a flat map can leave one
    bare). The first 100 singular points are listed (a noisy flow map can have thousands; the
    count is whole)."""
    from ..mesh.topology import face_components
    sing = singular_faces(faces, normals, comb)
    listed = sing[:100]
    index = comb_index(faces[listed], normals, comb)
    e, deg = edge_turns(faces, normals, comb)
    sharp = (deg > TOL.comb_turn_deg) & beyond_first_loop(faces, len(points), sing, e)
    centre = points[faces[listed]].mean(axis=1)
    parts, part = face_components(faces, len(points))
    leans = (np.linalg.norm(comb[faces], axis=2) > 0).any(axis=1)        # per face: some corner leans
    return {"singular_points": int(len(sing)),
            "singular": [{"at": [round(float(c), 6) for c in x], "index": int(k)} for x, k in zip(centre, index)],
            "sharp_turns": int(sharp.sum()), "edges": int(len(e)),
            "max_lean": float(np.linalg.norm(comb, axis=1).max()) if len(comb) else 0.0,
            "parts": parts, "bare_parts": parts - len(np.unique(part[leans]))}


def length_from_map(mesh, img: np.ndarray) -> np.ndarray:
    """(n,) lengthScale in [0, 1] from a greyscale map over albedo st (its first channel)."""
    from .maps import sample_at_points
    return np.clip(sample_at_points(mesh, img)[:, 0], 0.0, 1.0)


def check_map(img: np.ndarray, path, what: str, channels: int) -> None:
    if img.shape[0] < 2 or img.shape[1] < 2:
        raise InputError(path, f"the {what} is {img.shape[1]}x{img.shape[0]} pixels; it needs at least 2x2")
    if img.shape[2] < channels:
        raise InputError(path, f"the {what} has {img.shape[2]} channel(s); it needs {channels} (R and G)")
