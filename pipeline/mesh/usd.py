"""The one reader of Mesh prims from USD: ingest, the scene delegate, the validator and the sample
builder all read topology, texture coordinates and per-point primvars here.

Triangles honour `orientation = leftHanded` (their corners are reversed, so every consumer sees
the same right-handed winding), and a texCoord primvar in any interpolation USD allows
(constant, uniform, varying, vertex, faceVarying; indexed or not) is spread to the triangles'
corners. Nothing here raises on malformed data: counts that disagree with the indices give no
triangles, a primvar that does not fit gives None, and each caller decides what that means
(ingest and the preview refuse it, the validator reports it).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .topology import triangulate_polygons


def _array(v, dtype) -> np.ndarray | None:
    return None if v is None else np.asarray(v, dtype)


@dataclass(frozen=True)
class MeshArrays:
    """A Mesh prim's arrays at one time, as authored, and its triangles.

    points : (n, 3) float64 or None; counts : (f,) int64 or None; indices : (k,) int64 or None
    (faceVertexCounts and faceVertexIndices); corners : (m, 3) int64, each triangle's positions
    in `indices` (the face-vertex list), leftHanded winding reversed; None where counts and
    indices disagree; poly : (m,) int64, the polygon each triangle came from.
    """

    points: np.ndarray | None
    counts: np.ndarray | None
    indices: np.ndarray | None
    corners: np.ndarray | None
    poly: np.ndarray | None
    left_handed: bool

    @property
    def faces(self) -> np.ndarray | None:
        """(m, 3) int64 point indices of the triangles, or None."""
        return None if self.corners is None else self.indices[self.corners]

    @property
    def n_points(self) -> int:
        return 0 if self.points is None else len(self.points)


def read_mesh(prim, time=None) -> MeshArrays:
    """MeshArrays of a Mesh prim at `time` (a Usd.TimeCode; None: the default time)."""
    from pxr import UsdGeom
    t = _timecode(time)
    m = UsdGeom.Mesh(prim)
    pts = _array(m.GetPointsAttr().Get(t), np.float64)
    counts = _array(m.GetFaceVertexCountsAttr().Get(t), np.int64)
    idx = _array(m.GetFaceVertexIndicesAttr().Get(t), np.int64)
    left = m.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded
    corners = poly = None
    if counts is not None and idx is not None and counts.sum() == idx.size and (counts >= 0).all():
        corners, poly = triangulate_polygons(counts, idx)
        if left:
            corners = corners[:, ::-1]
    if pts is not None:
        pts = pts.reshape(-1, 3)
    return MeshArrays(pts, counts, idx, corners, poly, bool(left))


@dataclass(frozen=True)
class Primvar:
    """A primvar's values as authored: values (k, ...) float64, indices (j,) int64 or None
    where it is not indexed, interpolation a token string."""

    values: np.ndarray
    indices: np.ndarray | None
    interpolation: str

    def element_indices(self) -> np.ndarray:
        """(j,) int64: one value index per element (the indices, or 0..k-1)."""
        return self.indices if self.indices is not None else np.arange(len(self.values), dtype=np.int64)


def _timecode(time):
    from pxr import Usd
    return Usd.TimeCode.Default() if time is None else time


def _authored_primvar(prim, name: str):
    """The UsdGeom.Primvar `name` (no `primvars:` namespace), or None where it has no value."""
    from pxr import UsdGeom
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar(name)
    return pv if pv and pv.HasValue() else None


def read_primvar(prim, name: str, time=None) -> Primvar | None:
    """The primvar `name` (without its `primvars:` namespace), or None where it has no value."""
    t = _timecode(time)
    pv = _authored_primvar(prim, name)
    if pv is None:
        return None
    v = pv.Get(t)
    if v is None:
        return None
    ind = _array(pv.GetIndices(t), np.int64) if pv.IsIndexed() else None
    return Primvar(np.asarray(v, np.float64), ind, str(pv.GetInterpolation()))


def corner_indices(mesh: MeshArrays, pv: Primvar) -> np.ndarray | None:
    """(m, 3) int64: the value index at each triangle corner, from any interpolation; None where
    the primvar has the wrong number of elements for it. Indices are not range-checked: each
    caller says what an index past the values means."""
    if mesh.corners is None:
        return None
    ind = pv.element_indices()
    interp = pv.interpolation
    if interp == "faceVarying":
        out = ind[mesh.corners] if len(ind) == mesh.indices.size else None
    elif interp in ("vertex", "varying"):
        faces = mesh.faces
        out = ind[faces] if len(ind) == mesh.n_points and (faces.size == 0 or faces.max() < mesh.n_points) else None
    elif interp == "uniform":
        out = np.repeat(ind[mesh.poly][:, None], 3, axis=1) if len(ind) == len(mesh.counts) else None
    elif interp == "constant":
        out = np.zeros_like(mesh.corners) if len(pv.values) >= 1 else None
    else:
        out = None
    return out


def texcoords(prim, name: str, mesh: MeshArrays, time=None):
    """(values (k, 2) float64, per-corner indices (m, 3) int64) of a texCoord primvar, or None
    where it is absent, not two-wide or does not fit the mesh (see corner_indices)."""
    pv = read_primvar(prim, name, time)
    if pv is None or pv.values.size == 0 or pv.values.ndim != 2 or pv.values.shape[1] != 2:
        return None
    ci = corner_indices(mesh, pv)
    return None if ci is None else (pv.values, ci)


def first_texcoord_name(prim) -> str | None:
    """The name of the first texCoord2 primvar with a value (for input whose st is named otherwise)."""
    from pxr import Sdf, UsdGeom
    kinds = (Sdf.ValueTypeNames.TexCoord2fArray, Sdf.ValueTypeNames.Float2Array, Sdf.ValueTypeNames.TexCoord2dArray)
    for pv in UsdGeom.PrimvarsAPI(prim).GetPrimvars():
        if pv.GetTypeName() in kinds and pv.HasValue():
            return pv.GetPrimvarName()
    return None


def point_values(prim, name: str, n_points: int, width: int, time=None) -> np.ndarray | None:
    """A per-point primvar flattened as (n,) or (n, width) float64: vertex or varying with one
    value per point, a constant spread to every point; None otherwise (absent or another shape)."""
    from pxr import UsdGeom
    pv = _authored_primvar(prim, name)
    if pv is None:
        return None
    got = pv.ComputeFlattened(_timecode(time))
    if got is None:
        return None
    v = np.asarray(got, np.float64)
    if pv.GetInterpolation() == UsdGeom.Tokens.constant and v.size == width:
        v = np.broadcast_to(v.reshape(1, -1), (n_points, width)).copy()
    elif pv.GetInterpolation() not in (UsdGeom.Tokens.vertex, UsdGeom.Tokens.varying):
        return None
    v = v.reshape(-1, width) if width > 1 else v.reshape(-1)
    return v if len(v) == n_points else None


def world_transform(prim, time=None) -> np.ndarray:
    """(4, 4) float64 local-to-world in USD's row-vector convention (p_world = [p, 1] @ M)."""
    from pxr import UsdGeom
    return np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(_timecode(time)), np.float64)


def motion_times(prim) -> list[float]:
    """Sorted time codes at which the prim's points or any ancestor's transform are sampled."""
    from pxr import UsdGeom
    times = set(UsdGeom.Mesh(prim).GetPointsAttr().GetTimeSamples())
    q = prim
    while q and not q.IsPseudoRoot():
        if q.IsA(UsdGeom.Xformable):
            times |= set(UsdGeom.Xformable(q).GetTimeSamples())
        q = q.GetParent()
    return sorted(times)


def world_point_samples(prim, times: list[float]) -> np.ndarray | None:
    """(t, n, 3) float64 world points at each time code, or None where the point count changes."""
    from pxr import Usd, UsdGeom
    pattr = UsdGeom.Mesh(prim).GetPointsAttr()
    cache = UsdGeom.XformCache()
    frames, n = [], None
    for t in times:
        v = np.array(pattr.Get(Usd.TimeCode(t)), np.float64).reshape(-1, 3)
        if n is not None and len(v) != n:
            return None
        n = len(v)
        cache.SetTime(Usd.TimeCode(t))
        x = np.array(cache.GetLocalToWorldTransform(prim), np.float64)
        frames.append(v @ x[:3, :3] + x[3, :3])
    return np.stack(frames)
