"""Tolerances and defaults, in one place (units in comments).

Every threshold a stage compares against lives here, so a TD can see and change them
together; no function hides a magic number.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    # Geometry, relative to the bounding-box diagonal (so results do not change with scale).
    weld_relative: float = 1e-6          # weld vertices closer than this x diagonal
    zero_area_relative: float = 1e-12    # a face with area < this x diagonal^2 is zero-area
    # Texture coordinates.
    uv_zero_area: float = 1e-12          # st triangle area (st units^2) below this is degenerate
    uv_bad_share: float = 0.02           # tolerated share of degenerate or flipped st triangles
    uv_ratio_spread: float = 1e3         # tolerated p95/p5 of st-area / 3D-area over faces
    stat_sample: int = 100_000           # faces sampled (even stride) for report-only statistics
    # hair density (coordinate area / surface area) the validator tolerates before it warns
    density_spread: float = 2.0          # p95 / p5 over the surface
    density_off_2x: float = 0.05         # share of the surface off the mean by more than 2x
    # Division guard for unit vectors: a vector shorter than this (relative to its scale) has no
    # direction and takes a documented fallback instead of being normalized.
    tiny: float = 1e-300
    # du/dv agreement with its formula (relative): as computed (float64), and as stored in an
    # asset (float32 arrays, against the formula from float32 points and st).
    dudv_rtol: float = 1e-6
    dudv_stored_rtol: float = 1e-4
    float32_eps: float = 1e-6            # float32 rounding, relative to the magnitude rounded
    comb_normal_share: float = 0.05      # a comb's part along the normal, as a share of its length
    # a smooth comb turns less than this across an edge beyond its singular points' first loops
    # (mesh.tangent.beyond_first_loop)
    comb_turn_deg: float = 30.0
    tiles_per_diagonal: float = 20.0     # the default fur tile: this many across the bounding-box diagonal


TOL = Tolerances()


@dataclass(frozen=True)
class FurCoordParams:
    """The fur coordinates' charts (furpipe.convert.furcoords); defaults from docs/benchmarks."""

    cone_deg: float = 70.0        # a chart's faces stay within this angle of its mean normal ...
    cone_share: float = 0.05      # ... all but this share of its area
    chart_faces: int = 4096       # seeds are spaced for charts of about this many faces (docs/benchmarks)
    bend_penalty: float = 20.0    # growing across a fold costs (1 + this x (1 - cos)) x distance
    max_rounds: int = 40          # splitting rounds (each a graph search over the bad charts only)
    solve_vertices: int = 50_000  # chart vertices per sparse solve: bounds fill-in and memory
    flat_deg: float = 30.0        # a chart keeps its projection (no solve) where no face tilts more than
    flat_angle_deg: float = 1.5   # ... this from its plane and the angles move by at most this on average
    density_ratio: float = 1.3    # after flattening, a chart splits where more than density_share
    density_share: float = 0.02   # ... of its area has a density off its mean by more than this
    density_rounds: int = 4
    # input st good enough to be the fur's coordinates too (the bounds fur coordinates meet)
    accept_off_2x: float = 0.01   # share of the area with density off the mean by > 2x
    accept_spread: float = 1.5    # p95 / p5 of density
    accept_angle_deg: float = 3.0  # mean angle distortion


@dataclass(frozen=True)
class GeometryParams:
    """Options of the geometry half of the pipeline (ingest .. fins)."""

    clean: bool = True
    weld_relative: float = TOL.weld_relative
    tile_size: float | None = None        # world size of one fur tile (stage units); None: 1/20 of the diagonal
    force_xatlas: bool = False            # ignore input st and unwrap anyway
    fur_coords: FurCoordParams = FurCoordParams()
    fur_on_st: bool = False               # the fur uses the albedo st (v1 assets), even where uneven
    lod_levels: int = 2                   # coarser face sets written (convert.lod)
