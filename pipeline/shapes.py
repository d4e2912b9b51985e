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
