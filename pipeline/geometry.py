"""The geometry half of the pipeline: ingest -> clean -> normals -> parameterize -> fins."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .clean import CleanReport, clean
from .errors import InputError
from .fins import FinData, build_fins
from .meshdata import MeshData
from .normals import vertex_normals
from .params import GeometryParams
from .parameterize import UVReport, fur_tiling, parameterize
from .topology import bbox_diagonal


@dataclass
class GeometryResult:
    """A fur-ready mesh: cleaned, with st, extrusion normals and fins."""

    mesh: MeshData
    normals: np.ndarray          # (n, 3) float64 unit
    fins: FinData
    tiling: float                # fur:tiling, repeats per st unit
    fin_tiling: float            # fur:finTiling, repeats per stage unit
    tile_size: float             # stage units
    clean_report: CleanReport
    uv_report: UVReport
    timings: dict = field(default_factory=dict)


def default_tile_size(mesh: MeshData) -> float:
    """One fur tile spans 1/20 of the bounding-box diagonal unless the user says otherwise."""
    return bbox_diagonal(mesh.points) / 20.0


def build_geometry(mesh: MeshData, params: GeometryParams = GeometryParams(), progress=None) -> GeometryResult:
    """Run clean, normals, parameterize and fins on one mesh.

    progress : optional callable(stage_name) called as each stage starts.
    """
    tick = progress or (lambda name: None)
    t = {}

    def timed(name, fn, *a, **k):
        tick(name)
        t0 = time.perf_counter()
        r = fn(*a, **k)
        t[name] = time.perf_counter() - t0
        return r

    if mesh.n_faces == 0:
        raise InputError(mesh.source, "the mesh has no faces")
    if params.clean:
        mesh, rep = timed("clean", clean, mesh, params.weld_relative)
    else:
        rep = CleanReport()
    if mesh.n_faces == 0:
        raise InputError(mesh.source, "no faces are left after cleaning (all degenerate)")
    nrm = timed("normals", vertex_normals, mesh.points, mesh.faces, mesh.up_axis)
    mesh, uvrep = timed("parameterize", parameterize, mesh, params.force_xatlas)
    tile = params.tile_size if params.tile_size else default_tile_size(mesh)
    if not (tile > 0 and np.isfinite(tile)):
        raise InputError(mesh.source, f"tile size must be a positive number, got {tile}")
    tiling = fur_tiling(mesh, tile)
    fin_tiling = 1.0 / tile
    fins = timed("fins", build_fins, mesh.points, mesh.faces, mesh.st, mesh.st_indices, fin_tiling)
    return GeometryResult(mesh, nrm, fins, tiling, fin_tiling, tile, rep, uvrep, t)
