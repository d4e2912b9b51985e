"""Tangent fields on a mesh (a comb: one vector per point in its tangent plane), measured with
the least rotation between point normals as the connection: transport, how far a field turns
across an edge, its index per face and its singular points, and the summary convert reports.
convert's field solver, the preview's comb overlay and the benchmarks share these."""
from __future__ import annotations

import numpy as np

from ..params import TOL
from .vectors import cross3, unit_rows
from .topology import edge_hops, face_components, normal_frames, unique_edges


def transport(v: np.ndarray, n_from: np.ndarray, n_to: np.ndarray) -> np.ndarray:
    """(k, 3): vectors v carried from the tangent planes of n_from to those of n_to by the least
    rotation (about n_from x n_to); unchanged where the normals agree, reversed where they are
    opposite (no axis: the plane is the same)."""
    k = cross3(n_from, n_to)
    ku, sn = unit_rows(k)
    th = np.arctan2(sn, np.einsum("ij,ij->i", n_from, n_to))[:, None]
    return (np.cos(th) * v + np.sin(th) * cross3(ku, v)
            + (1.0 - np.cos(th)) * ku * np.einsum("ij,ij->i", ku, v)[:, None])


def frame_rotations(normals: np.ndarray, T: np.ndarray, B: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(k,) complex of modulus 1: r carrying a vector's complex coordinate in point j's frame
    (topology.normal_frames) into point i's, by the least rotation between their normals."""
    tj = transport(T[j], normals[j], normals[i])
    r = np.einsum("ij,ij->i", tj, T[i]) + 1j * np.einsum("ij,ij->i", tj, B[i])
    return np.divide(r, np.abs(r), out=np.ones_like(r), where=np.abs(r) > TOL.tiny)


def turns(normals: np.ndarray, T: np.ndarray, B: np.ndarray, z: np.ndarray, e: np.ndarray) -> np.ndarray:
    """(k,) radians in [-pi, pi]: how far the field of complex coordinates z (n,) in the frames
    (T, B) turns from e[:, 0] to e[:, 1] (e: (k, 2)), after the least rotation of the normals;
    0 where either end has no lean."""
    r = frame_rotations(normals, T, B, e[:, 0], e[:, 1])
    return np.angle(r * z[e[:, 1]] * np.conj(z[e[:, 0]]))


def frame_coords(normals: np.ndarray, comb: np.ndarray):
    """(T, B, z): the points' tangent frames (topology.normal_frames) and the comb's complex
    coordinates in them, (n,) complex."""
    T, B = normal_frames(normals)
    return T, B, np.einsum("ij,ij->i", comb, T) + 1j * np.einsum("ij,ij->i", comb, B)


def comb_index(faces: np.ndarray, normals: np.ndarray, comb: np.ndarray) -> np.ndarray:
    """(m,) int64: the comb field's index in each face, +1 where it leaves or meets a point or
    circles it, -1 at a saddle, 0 elsewhere; on a closed surface they sum to its Euler
    characteristic. Measured with the connection the field is solved and judged with: the turn
    between corners after the least rotation of their normals, less the face's holonomy (the
    rotation that transport gathers around it); docs/benchmarks/groom.md says why not the
    face's plane."""
    T, B, z = frame_coords(normals, comb)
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


def edgeturns(faces: np.ndarray, normals: np.ndarray, comb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(edges (e, 2) int64, degrees (e,)): how far the comb turns across each edge after the
    least rotation of the normals (the connection comb_index and the field solves use); 0 where
    either end has no lean."""
    T, B, z = frame_coords(normals, comb)
    e, _ = unique_edges(faces, len(comb))
    return e, np.degrees(np.abs(turns(normals, T, B, z, e)))


def beyond_first_loop(faces: np.ndarray, n_points: int, sing: np.ndarray, e: np.ndarray) -> np.ndarray:
    """(k,) bool: the edges e (k, 2) whose ends are both two or more edges from every corner of
    the singular faces sing: beyond each singular point's first loop (the ring through its
    corners' neighbours). Inside it the turn is forced: round a point of index k the first loop
    turns by 360 k degrees less the curvature it holds, over only 8-12 edges, so some edge there
    turns by more than TOL.comb_turn_deg on any mesh (docs/benchmarks/groom.md gives spot's).
    Beyond it a smooth comb need not."""
    return singular_rings(faces, n_points, sing, e, 2) >= 2


def singular_rings(faces: np.ndarray, n_points: int, sing: np.ndarray, e: np.ndarray, depth: int) -> np.ndarray:
    """(k,) int64: the rings each edge of e (k, 2) lies out from the corners of the singular
    faces sing (0: it touches one), counted up to depth (depth + 1 beyond; topology.edge_hops)."""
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
    sing = singular_faces(faces, normals, comb)
    listed = sing[:100]
    index = comb_index(faces[listed], normals, comb)
    e, deg = edgeturns(faces, normals, comb)
    sharp = (deg > TOL.comb_turn_deg) & beyond_first_loop(faces, len(points), sing, e)
    centre = points[faces[listed]].mean(axis=1)
    parts, part = face_components(faces, len(points))
    leans = (np.linalg.norm(comb[faces], axis=2) > 0).any(axis=1)        # per face: some corner leans
    return {"singular_points": int(len(sing)),
            "singular": [{"at": [round(float(c), 6) for c in x], "index": int(k)} for x, k in zip(centre, index)],
            "sharp_turns": int(sharp.sum()), "edges": int(len(e)),
            "max_lean": float(np.linalg.norm(comb, axis=1).max()) if len(comb) else 0.0,
            "parts": parts, "bare_parts": parts - len(np.unique(part[leans]))}
