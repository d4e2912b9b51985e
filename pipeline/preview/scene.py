"""The USD scene delegate: the only preview code that reads USD.

It answers the render index's questions (points, topology, fur parameters, fins, textures)
and turns USD change notices into dirty bits, like Hydra's UsdImaging scene delegate.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntFlag

import numpy as np

from .. import furapi as fa
from ..asset import fur_prims, read_fur_textures
from ..errors import InputError
from ..mesh.usd import point_values, read_mesh, read_primvar, texcoords, world_transform


@dataclass(frozen=True)
class Topology:
    """A fur mesh's triangles and coordinates, per triangle corner.

    faces (m, 3) int64; st (k, 2) float64 + st_indices (m, 3) int64, the albedo's (one (0, 0)
    where the mesh has none: its albedo is uniform); fur_st + fur_st_indices, the fur's (st where
    the asset has no primvars:fur:st, as v1 assets); has_fur_st.
    """

    faces: np.ndarray
    st: np.ndarray
    st_indices: np.ndarray
    fur_st: np.ndarray
    fur_st_indices: np.ndarray
    has_fur_st: bool


@dataclass(frozen=True)
class Fins:
    """A fur mesh's fins as the renderer draws them: edges (k, 2) int64, faces (k, 2) int64,
    st (2k, 2) float64, dudv (k, 2) float64 (FUR-SCHEMA.md's fin arrays), tiling fur:finTiling."""

    edges: np.ndarray
    faces: np.ndarray
    st: np.ndarray
    dudv: np.ndarray
    tiling: float | None


@dataclass(frozen=True)
class Lod:
    """A coarser level of a fur mesh: corners (3k,) int64 into its triangles' corners, error
    (object space), and its own fins."""

    corners: np.ndarray
    error: float
    fins: Fins


def fin_defect(f: Fins, n_points: int, n_faces: int) -> tuple[str, str] | None:
    """(attribute, why) where fin arrays cannot be drawn over a mesh of n_points and n_faces,
    else None."""
    k = len(f.edges)
    if k == 0:
        return None
    for name, got, want in ((fa.FIN_FACES, f.faces, k), (fa.FIN_ST, f.st, 2 * k), (fa.FIN_ALBEDO_DUDV, f.dudv, k)):
        if len(got) != want:
            return name, f"has {len(got)} entries for {k} fins (needs {want})"
    if f.edges.min() < 0 or f.edges.max() >= n_points:
        return fa.FIN_EDGES, f"names points outside the mesh's {n_points}"
    if f.faces[:, 0].min() < 0 or f.faces.max() >= n_faces or f.faces[:, 1].min() < -1:
        return fa.FIN_FACES, f"names faces outside the mesh's {n_faces}"
    for name, got in ((fa.FIN_ST, f.st), (fa.FIN_ALBEDO_DUDV, f.dudv)):
        if not np.isfinite(got).all():
            return name, "holds NaN or Inf"
    return None


class DirtyBits(IntFlag):
    CLEAN = 0
    POINTS = 1
    TOPOLOGY = 2
    FUR_PARAMS = 4
    TEXTURES = 8
    FINS = 16
    TRANSFORM = 32
    ALL = 63


_P = fa.primvar_attr
PROPERTY_BITS = {
    "points": DirtyBits.POINTS,
    "faceVertexIndices": DirtyBits.TOPOLOGY, "faceVertexCounts": DirtyBits.TOPOLOGY,
    _P(fa.ST): DirtyBits.TOPOLOGY, _P(fa.ST) + ":indices": DirtyBits.TOPOLOGY,
    _P(fa.FUR_ST): DirtyBits.TOPOLOGY, _P(fa.FUR_ST) + ":indices": DirtyBits.TOPOLOGY,
    **{n: DirtyBits.FUR_PARAMS for n in fa.ATTRIBUTE_OF.values()},
    fa.FIN_TILING: DirtyBits.FINS,       # the fins' texture u: a vertex array, not a uniform
    **{n: DirtyBits.TEXTURES for n in fa.TEXTURES},
    **{n: DirtyBits.FINS for n in fa.FIN_ARRAYS},
    _P(fa.STIFFNESS): DirtyBits.POINTS, _P(fa.NORMAL_OFFSET): DirtyBits.POINTS,
    _P(fa.COMB): DirtyBits.POINTS, _P(fa.LENGTH_SCALE): DirtyBits.POINTS,
}
# what can vary over time and must be re-read when the time moves
TIME_VARYING = ("points", _P(fa.NORMAL_OFFSET), _P(fa.STIFFNESS), *fa.MOTION)


def property_bits(name: str) -> DirtyBits:
    if name.startswith("xformOp"):
        return DirtyBits.TRANSFORM
    return PROPERTY_BITS.get(name, DirtyBits.CLEAN)


class UsdSceneDelegate:
    """Reads fur meshes from a USD stage; change notices become dirty bits per prim path."""

    def __init__(self, stage, time=None):
        from pxr import Tf, Usd
        self.stage = stage
        self.time = Usd.TimeCode.Default() if time is None else time
        self._dirty: dict[str, DirtyBits] = {}
        self._meshes: dict[str, object] = {}      # read_mesh at self.time, until a notice or a time move
        self._listener = Tf.Notice.Register(Usd.Notice.ObjectsChanged, self._on_changed, stage)

    # -- change tracking ------------------------------------------------------------------
    def _on_changed(self, notice, sender):
        self._meshes.clear()
        for p in notice.GetResyncedPaths():
            for path in self.fur_meshes():
                if path == str(p) or path.startswith(str(p).rstrip("/") + "/") or str(p) == "/":
                    self._mark(path, DirtyBits.ALL)
            if p.IsPropertyPath():
                self._mark(str(p.GetPrimPath()), property_bits(p.name) or DirtyBits.ALL)
        for p in notice.GetChangedInfoOnlyPaths():
            if p.IsPropertyPath():
                self._mark(str(p.GetPrimPath()), property_bits(p.name))

    def _mark(self, path: str, bits: DirtyBits) -> None:
        if bits:
            self._dirty[path] = self._dirty.get(path, DirtyBits.CLEAN) | bits

    def take_dirty(self) -> dict[str, DirtyBits]:
        d, self._dirty = self._dirty, {}
        return d

    def set_time(self, time) -> None:
        """Move to another time code: prims with animated points, tweened normals or animated
        motion attributes get the matching dirty bits."""
        from pxr import Usd
        self.time = Usd.TimeCode(time)
        self._meshes.clear()
        for path in self.fur_meshes():
            p = self._prim(path)
            for name in TIME_VARYING:
                a = p.GetAttribute(name)
                if a and a.ValueMightBeTimeVarying():
                    self._mark(path, property_bits(name))

    def time_seconds(self) -> float:
        t = self.time.GetValue() if not self.time.IsDefault() else self.stage.GetStartTimeCode()
        return float(t) / max(self.stage.GetTimeCodesPerSecond(), 1e-9)

    def time_range(self) -> tuple[float, float, float]:
        """(start, end, time codes per second) of the stage."""
        return (self.stage.GetStartTimeCode(), self.stage.GetEndTimeCode(), self.stage.GetTimeCodesPerSecond())

    # -- queries --------------------------------------------------------------------------
    def fur_meshes(self) -> list[str]:
        return [str(p.GetPath()) for p in fur_prims(self.stage)]

    def _prim(self, path):
        return self.stage.GetPrimAtPath(path)

    def _mesh(self, path: str):
        """The prim's MeshArrays at the current time, read once until a change notice or a move
        in time (a sync asks for it for topology, fins, levels, points and every per-point
        primvar). Its arrays are read-only: they are shared."""
        m = self._meshes.get(path)
        if m is None:
            m = read_mesh(self._prim(path), self.time)
            for a in (m.points, m.counts, m.indices, m.corners, m.poly):
                if a is not None:
                    a.flags.writeable = False
            self._meshes[path] = m
        return m

    def get_points(self, path: str) -> np.ndarray:
        return self._mesh(path).points

    def get_transform(self, path: str) -> np.ndarray:
        """(4, 4) float64 local-to-world, column-vector convention (M @ [x, 1])."""
        return world_transform(self._prim(path), self.time).T

    def get_vertex_primvar(self, path: str, name: str, width: int):
        """A per-point primvar as (n,) or (n, width) float64, or None."""
        return point_values(self._prim(path), name, self._mesh(path).n_points, width, self.time)

    def get_topology(self, path: str) -> Topology:
        """Triangles (orientation honoured) and both coordinate sets per triangle corner."""
        prim, mesh = self._prim(path), self._mesh(path)
        if mesh.corners is None:
            raise InputError(path, "faceVertexCounts disagree with faceVertexIndices (furpipe validate names the defect)")
        st = self._coordinates(prim, mesh, fa.ST)
        if st is None:
            st = (np.zeros((1, 2)), np.zeros_like(mesh.faces))
        fst = self._coordinates(prim, mesh, fa.FUR_ST)
        return Topology(mesh.faces, *st, *(fst or st), fst is not None)

    def _coordinates(self, prim, mesh, name: str):
        """(values (k, 2), per-corner indices (m, 3)) of a texCoord primvar, None where absent;
        InputError where it does not give every corner a finite coordinate."""
        if read_primvar(prim, name, self.time) is None:
            return None
        got = texcoords(prim, name, mesh, self.time)
        v, ind = got if got is not None else (None, None)
        if got is None or (ind.size and (ind.min() < 0 or ind.max() >= len(v))) or not np.isfinite(v).all():
            raise InputError(f"{prim.GetPath()}.{fa.primvar_attr(name)}", "does not give every face corner a finite "
                                                                         "coordinate (furpipe validate names the defect)")
        return v, ind

    def get_fur_params(self, path: str) -> fa.FurParams:
        """The prim's FurParams at the current time (schema fallbacks where unauthored)."""
        return fa.FurParams.read(self._prim(path), self.time)

    def get_fins(self, path: str) -> Fins:
        """Fin arrays (empty where unauthored) and fur:finTiling; InputError where they cannot be
        drawn (arrays of other lengths, indices past the mesh, NaN, no finTiling for the fins)."""
        p = self._prim(path)
        a = fa.FinArrays.read(p, self.time)
        z = lambda v, dt: np.zeros((0, 2), dt) if v is None else v  # noqa: E731
        out = Fins(z(a.edges, np.int64), z(a.faces, np.int64), z(a.st, np.float64), z(a.dudv, np.float64),
                   fa.FurParams.read(p, self.time).fin_tiling)
        k = len(out.edges)
        if k == 0:
            return out
        mesh = self._mesh(path)
        n_points, n_faces = mesh.n_points, 0 if mesh.counts is None else len(mesh.counts)
        bad = fin_defect(out, n_points, n_faces)
        if bad:
            name, why = bad
            raise InputError(f"{path}.{name}", f"{why} (furpipe validate names the defect)")
        if out.tiling is None or not np.isfinite(out.tiling):
            raise InputError(f"{path}.{fa.FIN_TILING}", "is not authored or not a number: the fins' texture needs it "
                                                        "(furpipe validate names the defect)")
        return out

    def get_lods(self, path: str, fins: Fins) -> list[Lod]:
        """The levels of detail a renderer can draw (FUR-SCHEMA v3, schemas/README.md), finest
        first: up to the first that is broken (the validator names it), none where the mesh's
        faces are not all triangles (a level's corners index its triangles)."""
        p, mesh = self._prim(path), self._mesh(path)
        if mesh.counts is None or (np.asarray(mesh.counts) != 3).any():
            return []
        m, out = len(mesh.counts), []
        for lv in fa.read_lods(p, self.time):
            c, f = lv.corners, lv.fins
            if not (c.size and c.size % 3 == 0 and c.min() >= 0 and c.max() < 3 * m and np.isfinite(lv.error)
                    and lv.error >= 0) or any(a is None for a in (f.edges, f.faces, f.st, f.dudv)):
                break
            level = Fins(f.edges, f.faces, f.st, f.dudv, fins.tiling)
            if fin_defect(level, mesh.n_points, c.size // 3):
                break
            out.append(Lod(c, float(lv.error), level))
        return out

    def get_textures(self, path: str) -> dict:
        """shells (L, H, W, 8), fins (H, W, 7), albedo (H, W, 4): float32, picture order."""
        return read_fur_textures(self._prim(path))
