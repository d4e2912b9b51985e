"""The albedo's coordinates: keep the input st (the albedo was painted for it), or unwrap with
xatlas when asked; report their quality. The fur's own coordinates are furpipe.convert.furcoords'."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..mesh.data import MeshData
from ..params import TOL
from ..mesh.quality import angle_distortion
from ..mesh.topology import bbox_diagonal, box_centre, zero_area


@dataclass(frozen=True)
class UVReport:
    """How st was obtained and how good it is.

    area_ratio_spread : p95 / p5 of (st area / 3D area) over faces (1 = no area distortion).
    angle_distortion_deg : mean |3D corner angle - st corner angle|, degrees.
    """

    source: str                 # "input" or "xatlas"
    reason: str                 # why input st was kept or replaced
    charts: int
    degenerate_share: float
    flipped_share: float
    mirrored_charts: int
    area_ratio_spread: float
    angle_distortion_deg: float


def st_quality(mesh: MeshData, welded: bool = False) -> tuple[UVReport, bool, str]:
    """Measure the mesh's st. Returns (report with source 'input', valid?, reason).
    welded : the st is welded already (clean does it), so islands are counted as they are."""
    from .clean import face_components
    from ..mesh.topology import weld_st
    # count islands on welded st: one st per face corner (as some exporters write) is no seam
    st, si = (mesh.st, mesh.st_indices) if welded else weld_st(mesh.points, mesh.faces, mesh.st, mesh.st_indices)[:2]
    m = mesh.n_faces
    sa = mesh.st_areas        # welding keeps every corner's value, so the areas are the mesh's
    deg = np.abs(sa) <= TOL.uv_zero_area
    ncharts, lab = face_components(si, len(st), ordered=False)
    pos = np.bincount(lab, weights=(sa > 0) & ~deg, minlength=ncharts)
    neg = np.bincount(lab, weights=(sa < 0) & ~deg, minlength=ncharts)
    mirrored = int((neg > pos).sum())
    major = np.where(neg > pos, -1.0, 1.0)[lab]
    flipped = (~deg) & (np.sign(sa) != major)
    a3 = mesh.face_areas
    good = ~deg & (a3 > zero_area(mesh.points))
    if good.sum() >= 1:
        ratio = np.abs(sa[good]) / a3[good]
        p5, p95 = np.percentile(ratio, [5, 95])
        spread = float(p95 / p5) if p5 > 0 else float("inf")
        angle = angle_distortion(mesh.points, mesh.faces, st, si, good)
    else:
        spread, angle = float("inf"), 90.0
    deg_share = float(deg.mean()) if m else 0.0
    flip_share = float(flipped.mean()) if m else 0.0
    reason = "input st kept"
    valid = True
    if deg_share + flip_share > TOL.uv_bad_share:
        valid, reason = False, (f"{deg_share:.1%} degenerate and {flip_share:.1%} flipped st triangles "
                                f"(more than {TOL.uv_bad_share:.0%})")
    elif not spread <= TOL.uv_ratio_spread:
        valid, reason = False, f"st area / 3D area varies {spread:.3g}x across faces (limit {TOL.uv_ratio_spread:g}x)"
    rep = UVReport("input", reason, ncharts, deg_share, flip_share, mirrored,
                   min(spread, 1e300), angle)
    return rep, valid, reason


_XATLAS_CHILD = """
import sys, numpy as np, xatlas
d = np.load(sys.argv[1])
vmap, idx, uvs = xatlas.parametrize(d["p"], d["f"])
np.savez(sys.argv[2], vmap=vmap, idx=idx, uvs=uvs)
"""


def xatlas_timeout() -> float:
    """Seconds an unwrap may take (FURPIPE_XATLAS_TIMEOUT; default 900: skull's 100k faces take ~25)."""
    import os
    try:
        return float(os.environ.get("FURPIPE_XATLAS_TIMEOUT", "900"))
    except ValueError:
        return 900.0


def unwrap_xatlas(mesh: MeshData) -> MeshData:
    """xatlas unwrap written as face-varying st on the original topology (no points duplicated).

    xatlas works in float32, so points are recentred and scaled to a unit box first; st is
    invariant to that similarity transform. It runs in a child process with a time limit:
    fuzzing found meshes (one point 1e7 away from the rest) on which it spins in native code.
    """
    import subprocess
    import sys
    import tempfile
    from pathlib import Path
    p = mesh.points
    c = box_centre(p)
    s = max(bbox_diagonal(p), TOL.tiny)
    pos = ((p - c) / s).astype(np.float32)
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "in.npz", Path(tmp) / "out.npz"
        np.savez(src, p=pos, f=mesh.faces.astype(np.uint32))
        limit = xatlas_timeout()
        try:
            r = subprocess.run([sys.executable, "-c", _XATLAS_CHILD, str(src), str(dst)], capture_output=True,
                               text=True, errors="replace", timeout=limit)
        except subprocess.TimeoutExpired:
            raise InputError(mesh.source, f"xatlas did not finish unwrapping in {limit:g} s (raise "
                                          "FURPIPE_XATLAS_TIMEOUT, or give the mesh valid st)") from None
        if r.returncode != 0 or not dst.is_file():
            raise InputError(mesh.source, f"xatlas failed to unwrap this mesh (exit {r.returncode})")
        with np.load(dst) as z:
            vmap, idx, uvs = z["vmap"], z["idx"].astype(np.int64), z["uvs"]
    if idx.shape != mesh.faces.shape or not (vmap[idx] == mesh.faces).all():
        raise RuntimeError("xatlas changed the face list; cannot map its st to the original topology")
    if not np.isfinite(uvs).all():
        raise InputError(mesh.source, "xatlas could not unwrap this mesh (its st came back NaN): it may be "
                                      "degenerate or span extreme scales (one point far from the rest?)")
    return mesh.with_(st=uvs.astype(np.float64), st_indices=idx)


def parameterize(mesh: MeshData, force_xatlas: bool = False, welded: bool = False) -> tuple[MeshData, UVReport]:
    """The albedo's st: the input's, whatever its quality (the albedo was painted for it; the
    fur no longer depends on it), or xatlas's when forced. A mesh without st keeps none.
    welded : clean has welded the st (st_quality). Returns (mesh, report)."""
    if mesh.n_faces == 0:
        return mesh, UVReport("none", "no faces", 0, 0.0, 0.0, 0, 1.0, 0.0)
    if mesh.has_st and not force_xatlas:
        rep, valid, reason = st_quality(mesh, welded)
        reason = "input st kept" if valid else f"input st kept for the albedo ({reason})"
        return mesh, UVReport("input", reason, rep.charts, rep.degenerate_share, rep.flipped_share,
                              rep.mirrored_charts, rep.area_ratio_spread, rep.angle_distortion_deg)
    if not force_xatlas:
        return mesh, UVReport("none", "input has no st (the fur has its own coordinates)", 0, 0.0, 0.0, 0, 1.0, 0.0)
    out = unwrap_xatlas(mesh)
    rep, _, _ = st_quality(out)
    return out, UVReport("xatlas", "xatlas: forced by option", rep.charts, rep.degenerate_share,
                         rep.flipped_share, rep.mirrored_charts, rep.area_ratio_spread,
                         rep.angle_distortion_deg)


def st_tiling(mesh: MeshData, tile_size: float) -> float:
    """Repeats of the fur tile per st unit so one tile spans `tile_size` stage units, where the
    fur uses st itself (v1): the world length of one st unit is sqrt(3D area / st area)."""
    a3 = float(mesh.face_areas.sum())
    ast = float(np.abs(mesh.st_areas).sum())
    if not (a3 > 0 and ast > 0 and tile_size > 0):
        return 1.0
    return float(np.sqrt(a3 / ast) / tile_size)
