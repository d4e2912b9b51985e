"""`furpipe inspect`: what a mesh is and what cleaning would change, without writing anything."""
from __future__ import annotations

from dataclasses import asdict

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .clean import clean, degenerate_faces, face_components, orientation_conflicts
from .fins import build_fins
from ..mesh.data import MeshData
from .parameterize import st_quality
from ..mesh.topology import bbox_diagonal, unique_edges


def inspect_mesh(mesh: MeshData) -> dict:
    """Counts and defects of one mesh, as a JSON-ready dict."""
    f, n = mesh.faces, mesh.n_points
    out: dict = {"name": mesh.name, "source": mesh.source, "points": n, "faces": mesh.n_faces,
                 "bbox_diagonal": bbox_diagonal(mesh.points), "up_axis": mesh.up_axis,
                 "albedo": mesh.albedo or ("embedded" if mesh.albedo_data is not None else None)}
    if mesh.n_faces == 0:
        out.update(components=0, edges=0, boundary_edges=0, boundary_loops=0, nonmanifold_edges=0,
                   degenerate_faces=0, uv={"status": "none"}, fins=0, cleaning=[],
                   warnings=[f"convert will refuse this mesh: it has {mesh.n_points} point(s) and no faces "
                             "(fur grows on faces)"])
        return out
    edges, inv = unique_edges(f, n)
    cnt = np.bincount(inv, minlength=len(edges))
    b = edges[cnt == 1]
    loops = 0
    if len(b):
        g = coo_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])), shape=(n, n))
        _, lab = connected_components(g, directed=False)
        loops = len(np.unique(lab[b[:, 0]]))
    rep, zero = degenerate_faces(mesh.points, f)
    ncomp, _ = face_components(f, n)
    out.update(components=ncomp, edges=len(edges), boundary_edges=int(len(b)), boundary_loops=loops,
               nonmanifold_edges=int((cnt > 2).sum()), repeated_index_faces=int(rep.sum()),
               zero_area_faces=int(zero.sum()), orientation_conflicts=orientation_conflicts(f, n))
    if mesh.has_st:
        uv, valid, reason = st_quality(mesh)
        out["uv"] = {"status": "valid" if valid else "replaced by xatlas on convert", "reason": reason,
                     **{k: v for k, v in asdict(uv).items() if k not in ("source", "reason")}}
        out["fins_before_cleaning"] = build_fins(mesh.points, f, mesh.st, mesh.st_indices, 1.0).count
    else:
        out["uv"] = {"status": "none (xatlas will unwrap on convert)"}
    cleaned, crep = clean(mesh)
    out["cleaning"] = crep.as_dict()["changes"]
    out["orientable"] = crep.orientable
    e2, _ = unique_edges(cleaned.faces, cleaned.n_points) if cleaned.n_faces else (np.zeros((0, 2)), None)
    out["fins"] = int(len(e2))
    out["density"] = density_report(cleaned) if cleaned.n_faces else None
    out["warnings"] = ([] if cleaned.n_faces else
                       ["convert will refuse this mesh: no faces are left after cleaning (all degenerate)"])
    return out


def density_report(mesh: MeshData) -> dict:
    """How evenly each coordinate set would spread the fur (furpipe.mesh.quality.CoordQuality):
    the mesh's own st, and the fur coordinates convert would make (or 'st' where st is even)."""
    from ..mesh.quality import coordinate_quality
    from .furcoords import fur_coordinates
    from .stages import even_enough
    from ..params import FurCoordParams
    st = coordinate_quality(mesh.points, mesh.faces, mesh.st, mesh.st_indices, areas=mesh.face_areas,
                            signed=mesh.st_areas) if mesh.has_st else None
    if st is not None and even_enough(st, FurCoordParams()):
        return {"st": st.as_dict(), "fur coordinates": {"source": "st", **st.as_dict()}}
    fc = fur_coordinates(mesh.points, mesh.faces)
    return {"st": st.as_dict() if st else None, "fur coordinates": {"source": "fur coordinates", **fc.report()}}
