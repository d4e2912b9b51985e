"""Generated meshes for tests, benchmarks and samples (vectorized, deterministic)."""
from __future__ import annotations

import numpy as np

from .meshdata import MeshData


def torus(nu: int = 48, nv: int = 24, R: float = 1.0, r: float = 0.35, name: str = "torus") -> MeshData:
    """A closed torus with a face-varying st grid (seams at u = 0 and v = 0).

    nu x nv quads, 2 nu nv triangles, wound outward; st spans [0, 1]^2.
    """
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    u = 2 * np.pi * i / nu
    v = 2 * np.pi * j / nv
    pts = np.stack([(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)], -1)
    pts = pts.reshape(-1, 3).astype(np.float64)
    a = (i * nv + j).ravel()
    b = (((i + 1) % nu) * nv + j).ravel()
    c = (((i + 1) % nu) * nv + (j + 1) % nv).ravel()
    d = (i * nv + (j + 1) % nv).ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]).astype(np.int64)
    # st on an (nu+1) x (nv+1) lattice: the last row/column duplicates the first (the seams)
    si, sj = np.meshgrid(np.arange(nu + 1), np.arange(nv + 1), indexing="ij")
    st = np.stack([si.ravel() / nu, sj.ravel() / nv], 1).astype(np.float64)
    ii, jj = i.ravel(), j.ravel()
    sa = ii * (nv + 1) + jj
    sb = (ii + 1) * (nv + 1) + jj
    sc = (ii + 1) * (nv + 1) + jj + 1
    sd = ii * (nv + 1) + jj + 1
    st_idx = np.concatenate([np.stack([sa, sb, sc], 1), np.stack([sa, sc, sd], 1)]).astype(np.int64)
    return MeshData(pts, faces, st, st_idx, name=name, source=f"generated torus {nu}x{nv}",
                    up_axis="Z", meters_per_unit=1.0)


def torus_with_faces(n_faces: int, **kw) -> MeshData:
    """A torus with about `n_faces` triangles (aspect nu = 2 nv)."""
    nv = max(3, int(round(np.sqrt(n_faces / 4))))
    return torus(2 * nv, nv, **kw)


def blob(level: int, seed: int = 0, name: str = "blob") -> MeshData:
    """An organic closed surface without st: an icosphere subdivided `level` times (20 x 4^level
    faces) displaced by seeded bumps of several sizes. Not a height field: no one chart holds it.
    """
    from .topology import unique_edges
    t = (1 + 5 ** 0.5) / 2
    p = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                  [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], np.float64)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
                  [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
                  [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], np.int64)
    for _ in range(level):          # midpoint subdivision, vectorized
        e, inv = unique_edges(f, len(p))
        n = len(p)
        p = np.concatenate([p, 0.5 * (p[e[:, 0]] + p[e[:, 1]])])
        a = inv.reshape(-1, 3) + n
        f = np.concatenate([np.stack([f[:, 0], a[:, 0], a[:, 2]], 1), np.stack([f[:, 1], a[:, 1], a[:, 0]], 1),
                            np.stack([f[:, 2], a[:, 2], a[:, 1]], 1), a])
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    rng = np.random.default_rng(seed)
    r = np.ones(len(p))
    for freq, amp in ((1.5, 0.25), (4.0, 0.08), (9.0, 0.025)):
        k = rng.normal(size=(8, 3)) * freq
        r += amp * np.sin(p @ k.T + rng.uniform(0, 2 * np.pi, 8)).sum(axis=1) / 8 ** 0.5
    return MeshData(points=p * r[:, None], faces=f, name=name, source=f"blob(level={level}, seed={seed})")


def write_obj(mesh: MeshData, path) -> None:
    """Write points, st and faces as OBJ (v, vt, f v/vt), vectorized formatting."""
    with open(path, "w") as f:
        np.savetxt(f, mesh.points, fmt="v %.9g %.9g %.9g")
        if mesh.has_st:
            np.savetxt(f, mesh.st, fmt="vt %.9g %.9g")
            fv = np.stack([mesh.faces + 1, mesh.st_indices + 1], -1).reshape(-1, 6)
            np.savetxt(f, fv, fmt="f %d/%d %d/%d %d/%d")
        else:
            np.savetxt(f, mesh.faces + 1, fmt="f %d %d %d")
