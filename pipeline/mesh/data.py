"""`MeshData`: the one array type the geometry stages pass along."""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class MeshData:
    """A triangle mesh with optional face-varying texture coordinates.

    Attributes
    ----------
    points : (n, 3) float64
        Positions in stage units (any transform already applied).
    faces : (m, 3) int64
        Point indices per triangle, counter-clockwise seen from outside.
    st : (k, 2) float64 or None
        Texture coordinates, USD convention (t = 0 at the bottom of the picture).
    st_indices : (m, 3) int64 or None
        Per-corner index into `st`; seams are corners of one point with different st.
    normals : (n, 3) float64 or None
        Normals read from the file (informative; extrusion normals are recomputed).
    albedo : str or None
        Path of the albedo (base colour) texture, absolute.
    name : str
        A USD-safe prim name.
    source : str
        Where it came from: the file, and the prim path for USD input.
    up_axis : str
        "Y" or "Z".
    meters_per_unit : float
    albedo_data : bytes or None
        An embedded albedo image (glTF buffers), when there is no file.
    points_samples : (times (T,) float64 seconds, points (T, n, 3) float64) or None
        A deforming or skinned mesh's animation, baked.
    vertex_source : (n,) int64 or None
        For each point, the input point it came from (cleaning welds and reorders points).
    notes : tuple of str
        What the reader noticed and worked around, for the report.
    """

    points: np.ndarray
    faces: np.ndarray
    st: np.ndarray | None = None
    st_indices: np.ndarray | None = None
    normals: np.ndarray | None = None
    albedo: str | None = None
    name: str = "mesh"
    source: str = ""
    up_axis: str = "Y"
    meters_per_unit: float = 0.01
    albedo_data: bytes | None = field(default=None, compare=False, repr=False)
    points_samples: tuple | None = field(default=None, compare=False, repr=False)
    vertex_source: np.ndarray | None = field(default=None, compare=False, repr=False)
    notes: tuple = ()

    def __post_init__(self):
        check_mesh_arrays(self)

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    @property
    def has_st(self) -> bool:
        return self.st is not None and self.st_indices is not None

    def with_(self, **changes) -> "MeshData":
        return replace(self, **changes)

    def without_geometry(self) -> "MeshData":
        """This mesh's names, albedo, units and time samples, with no points or faces: what convert
        keeps of an input while the geometry stages hold their own (cleaned) arrays."""
        return replace(self, points=np.zeros((0, 3)), faces=np.zeros((0, 3), np.int64), st=None,
                       st_indices=None, normals=None, vertex_source=None)

    def take_measures(self, face_areas: np.ndarray, st_areas: np.ndarray | None) -> None:
        """Keep face_areas and st_areas as this mesh's own, where a caller measured them by the
        same functions on arrays equal to this mesh's (so the same bits): they are not measured
        again. Like the cached properties below, this fills the mesh's cache and changes no field."""
        for name, a in (("face_areas", face_areas), ("st_areas", st_areas)):
            if a is not None:
                a = np.asarray(a)
                a.flags.writeable = False
                self.__dict__[name] = a

    # measured once per MeshData (a new one, from with_, measures again): convert's quality
    # checks, st tiling and the report each read them
    @cached_property
    def face_areas(self) -> np.ndarray:
        """(m,) float64 read-only: each face's area."""
        from .topology import face_areas_doubled
        a = 0.5 * face_areas_doubled(self.points, self.faces)
        a.flags.writeable = False
        return a

    @cached_property
    def st_areas(self) -> np.ndarray | None:
        """(m,) float64 read-only: each face's signed area in st (None without st)."""
        if not self.has_st:
            return None
        from .quality import signed_areas
        a = signed_areas(self.st, self.st_indices)
        a.flags.writeable = False
        return a


def check_mesh_arrays(m: MeshData) -> None:
    """Raise InputError naming the source if the arrays are not a usable mesh."""
    src = m.source or m.name
    p, f = m.points, m.faces
    if p.ndim != 2 or p.shape[1] != 3 or p.dtype != np.float64:
        raise InputError(src, f"points must be (n, 3) float64, got {p.shape} {p.dtype}")
    if f.ndim != 2 or f.shape[1] != 3 or f.dtype.kind not in "iu":
        raise InputError(src, f"faces must be (m, 3) int, got {f.shape} {f.dtype}")
    if not np.isfinite(p).all():
        bad = int((~np.isfinite(p)).any(axis=1).sum())
        raise InputError(src, f"{bad} point(s) have NaN or Inf coordinates")
    if f.size and (f.min() < 0 or f.max() >= len(p)):
        raise InputError(src, f"face index out of range: indices span {f.min()}..{f.max()}, "
                              f"but there are {len(p)} points")
    if (m.st is None) != (m.st_indices is None):
        raise InputError(src, "st and st_indices must be given together")
    if m.st is not None:
        st, si = m.st, m.st_indices
        if st.ndim != 2 or st.shape[1] != 2:
            raise InputError(src, f"st must be (k, 2), got {st.shape}")
        if si.shape != f.shape:
            raise InputError(src, f"st_indices must be {f.shape} like faces, got {si.shape}")
        if not np.isfinite(st).all():
            bad = int((~np.isfinite(st)).any(axis=1).sum())
            raise InputError(src, f"{bad} texture coordinate(s) are NaN or Inf")
        if si.size and (si.min() < 0 or si.max() >= len(st)):
            raise InputError(src, f"texture coordinate index out of range: {si.min()}..{si.max()}"
                                  f" for {len(st)} coordinates")
