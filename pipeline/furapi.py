"""The FurAPI in Python: the contract's names, its fallbacks and one typed parameter object.

This is the one module that spells the contract's attribute and primvar names (FUR-SCHEMA.md
and schemas/README.md); every other module imports them from here. Fallbacks and attribute
types are read from the registered, generated schema (furpipe.schema), never copied, so the
schema file stays the single source of truth. A value equal to 0 is a value: only an
unauthored attribute takes its fallback.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np

from .errors import InputError
from .schema import SCHEMA_NAME as API

# -- attributes (FUR-SCHEMA.md v1) -------------------------------------------------------------
LENGTH = "fur:length"
SHELL_COUNT = "fur:shellCount"
TILING = "fur:tiling"
FIN_TILING = "fur:finTiling"
DENSITY = "fur:density"
SPECULAR_EXPONENT = "fur:specularExponent"
SHELL_TEXTURE = "fur:shellTexture"
FIN_TEXTURE = "fur:finTexture"
ALBEDO_TEXTURE = "fur:albedoTexture"
FIN_EDGES = "fur:finEdges"
FIN_FACES = "fur:finFaces"
FIN_ST = "fur:finSt"
FIN_ALBEDO_DUDV = "fur:finAlbedoDuDv"
# -- additions (schemas/README.md) --------------------------------------------------------------
HAIR_RADIUS = "fur:hairRadius"
GRAVITY = "fur:gravity"
WIND = "fur:wind"
WIND_GUSTINESS = "fur:windGustiness"
WIND_FREQUENCY = "fur:windFrequency"

# -- primvars (names as UsdGeom.PrimvarsAPI takes them, without "primvars:") --------------------
ST = "st"                          # the albedo's texture coordinates
FUR_ST = "fur:st"                  # v2: the fur's own coordinates
COMB = "fur:comb"                  # v2: lean direction x angle, per point
LENGTH_SCALE = "fur:lengthScale"   # v2: local length factor, per point
STIFFNESS = "fur:stiffness"        # motion: 1 stands still
NORMAL_OFFSET = "fur:normalOffset"  # motion: vertex tweening


def primvar_attr(name: str) -> str:
    """The attribute name of a primvar ('st' -> 'primvars:st')."""
    return "primvars:" + name


# texture channels (EXR sorts channel names: always look them up by name)
SHELL_CHANNELS = ("dir.x", "dir.y", "dir.z", "opacity", "src.s", "src.t", "thinning", "coverage")
FIN_CHANNELS = ("dir.x", "dir.y", "dir.z", "opacity", "src.u", "thinning", "coverage")
ALBEDO_CHANNELS = ("R", "G", "B", "A")

SCALARS = (LENGTH, SHELL_COUNT, TILING, FIN_TILING, DENSITY, SPECULAR_EXPONENT)
OPTIONAL_SCALARS = (HAIR_RADIUS,)
TEXTURES = (SHELL_TEXTURE, FIN_TEXTURE, ALBEDO_TEXTURE)
FIN_ARRAYS = (FIN_EDGES, FIN_FACES, FIN_ST, FIN_ALBEDO_DUDV)
MOTION = (GRAVITY, WIND, WIND_GUSTINESS, WIND_FREQUENCY)
VECTORS = (GRAVITY, WIND)
CHANNELS = {SHELL_TEXTURE: SHELL_CHANNELS, FIN_TEXTURE: FIN_CHANNELS, ALBEDO_TEXTURE: ALBEDO_CHANNELS}


@lru_cache(maxsize=1)
def _definition():
    from pxr import Usd

    from .schema import require_schema
    require_schema()        # a clear error where USD's registry was built before furpipe registered
    return Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(API)


def fallback(name: str):
    """The schema's fallback of an attribute (None where it has none): floats, ints, tuples."""
    v = _definition().GetAttributeDefinition(name).GetFallbackValue()
    if v is None or isinstance(v, (int, float)):
        return v
    return tuple(float(x) for x in v)


def type_name(name: str):
    """The attribute's Sdf value type, from the schema."""
    return _definition().GetAttributeDefinition(name).GetTypeName()


def has_fur(prim) -> bool:
    """The prim has FurAPI applied (whatever its type: the validator judges that)."""
    return API in prim.GetAppliedSchemas()


def authored(prim, name: str, time=None):
    """The attribute's value where it has one (authored or the schema's fallback), else None."""
    from pxr import Usd
    a = prim.GetAttribute(name)
    if not a or not a.HasValue():
        return None
    return a.Get(Usd.TimeCode.Default() if time is None else time)


@dataclass(frozen=True)
class FurParams:
    """The scalar and vector fur attributes of one prim, in stage units.

    Build it with `FurParams.defaults(**values)` (schema fallbacks for the rest) or
    `FurParams.read(prim, time)`; `write(prim)` authors only values that differ from the
    fallbacks.
    """

    length: float
    shell_count: int
    tiling: float
    fin_tiling: float | None
    density: float
    specular_exponent: float
    hair_radius: float
    gravity: tuple
    wind: tuple
    wind_gustiness: float
    wind_frequency: float

    @classmethod
    def defaults(cls, **values) -> "FurParams":
        base = {f: fallback(a) for f, a in ATTRIBUTE_OF.items()}
        return cls(**{**base, **values})

    @classmethod
    def read(cls, prim, time=None) -> "FurParams":
        """The prim's values at `time` (default time if None); fallbacks where unauthored.

        Raises InputError naming the attribute where a value is not a number.
        """
        out = {}
        for f, name in ATTRIBUTE_OF.items():
            v = authored(prim, name, time)
            out[f] = fallback(name) if v is None else _coerce(v, f, prim, name)
        return cls(**out)

    def finite(self) -> "FurParams":
        """These values with each NaN or Inf (a value the validator flags) replaced by its
        fallback: what a renderer draws, so no non-finite number reaches a uniform."""
        from dataclasses import replace
        bad = {f: fallback(ATTRIBUTE_OF[f]) for f in ATTRIBUTE_OF
               if getattr(self, f) is not None and not np.isfinite(np.asarray(getattr(self, f), np.float64)).all()}
        return replace(self, **bad) if bad else self

    def write(self, prim) -> None:
        """Author every value that differs from its fallback (values without one always)."""
        for f, name in ATTRIBUTE_OF.items():
            v = getattr(self, f)
            if v is None:
                continue
            fb = fallback(name)
            if fb is not None and np.allclose(np.asarray(v, np.float64), np.asarray(fb, np.float64),
                                              rtol=1e-7, atol=0.0):
                continue
            value = tuple(float(x) for x in v) if name in VECTORS else (int(v) if f == "shell_count" else float(v))
            prim.CreateAttribute(name, type_name(name), custom=False).Set(value)


def _coerce(v, field: str, prim, name: str):
    try:
        if name in VECTORS:
            t = tuple(float(x) for x in v)
            if len(t) != 3:
                raise ValueError
            return t
        return int(v) if field == "shell_count" else float(v)
    except (TypeError, ValueError):
        raise InputError(str(prim.GetPath()), f"{name} = {v!r} is not a number") from None


# field -> attribute, in the order `write` authors them (the order assets have always had)
ATTRIBUTE_OF = {"length": LENGTH, "shell_count": SHELL_COUNT, "tiling": TILING, "fin_tiling": FIN_TILING,
                "density": DENSITY, "specular_exponent": SPECULAR_EXPONENT, "wind_gustiness": WIND_GUSTINESS,
                "wind_frequency": WIND_FREQUENCY, "hair_radius": HAIR_RADIUS, "gravity": GRAVITY, "wind": WIND}
assert set(ATTRIBUTE_OF) == {f.name for f in fields(FurParams)}


def fin_albedo_dudv(points: np.ndarray, a: np.ndarray, b: np.ndarray, s0: np.ndarray, s1: np.ndarray,
                    fin_tiling: float) -> tuple[np.ndarray, np.ndarray]:
    """The contract's fur:finAlbedoDuDv, (finSt[2i+1] - finSt[2i]) / (edge length x fur:finTiling),
    of fins over edges a -> b ((e,) int, valid indices into points (n, 3) float) whose ends have
    albedo st s0, s1 ((e, 2) float): (e, 2) float64, 0 where the edge has no length (or the
    product is not finite); and the (e,) edge lengths. It takes the columns apart, not the
    (e, 2) and (2e, 2) arrays: on their strided columns build_fins took 20% longer (1M fins)."""
    d = np.take(points, b, axis=0)
    d -= np.take(points, a, axis=0)
    length = np.sqrt(np.einsum("ij,ij->i", d, d))
    denom = length * float(fin_tiling)
    ok = (denom > 0) & np.isfinite(denom)
    inv = np.divide(1.0, denom, out=np.zeros(len(length)), where=ok)
    dudv = np.subtract(s1, s0, dtype=np.float64)
    dudv *= inv[:, None]
    return dudv, length


@dataclass(frozen=True)
class FinArrays:
    """fur:finEdges (e, 2) int64, finFaces (e, 2) int64, finSt (2e, 2) float64,
    finAlbedoDuDv (e, 2) float64; None where the prim has no value."""

    edges: np.ndarray | None
    faces: np.ndarray | None
    st: np.ndarray | None
    dudv: np.ndarray | None

    @classmethod
    def read(cls, prim, time=None, attr=lambda name: name) -> "FinArrays":
        """attr: the attribute each array is read from, by its name in the schema (a level of
        detail's: lod_attr)."""
        def arr(name, dtype):
            v = authored(prim, attr(name), time)
            return None if v is None else np.asarray(v, dtype).reshape(-1, 2)
        return cls(arr(FIN_EDGES, np.int64), arr(FIN_FACES, np.int64), arr(FIN_ST, np.float64),
                   arr(FIN_ALBEDO_DUDV, np.float64))

    def write(self, prim, attr=lambda name: name) -> None:
        """attr as in read; an attribute the schema does not declare is custom, of its array's type."""
        from pxr import Vt
        for name, a, vt, dt in ((FIN_EDGES, self.edges, Vt.Vec2iArray, np.int32),
                                (FIN_FACES, self.faces, Vt.Vec2iArray, np.int32),
                                (FIN_ST, self.st, Vt.Vec2fArray, np.float32),
                                (FIN_ALBEDO_DUDV, self.dudv, Vt.Vec2fArray, np.float32)):
            prim.CreateAttribute(attr(name), type_name(name), custom=attr(name) != name).Set(
                vt.FromNumpy(np.ascontiguousarray(a, dt)))


LOD_PREFIX = "fur:lod"      # levels of detail (schemas/README.md, v3): fur:lod1:corners, ...
LOD_MAX = 8


def lod_attr(level: int, name: str) -> str:
    """The attribute `name` (corners, error, finEdges or fur:finEdges, ...) of level `level` (1 =
    the first coarser): fur:lod1:finEdges."""
    return f"{LOD_PREFIX}{int(level)}:{name.removeprefix('fur:')}"


@dataclass(frozen=True)
class LodLevel:
    """One coarser level of a fur mesh, over its own points: corners (3k,) int64, each a corner
    of the mesh's triangles (an index into faceVertexIndices: its point, st and fur:st come with
    it); error, how far (object space) its surface strays from the mesh's; fins, its fin arrays."""

    corners: np.ndarray
    error: float
    fins: FinArrays

    def write(self, prim, level: int) -> None:
        from pxr import Sdf, Vt
        prim.CreateAttribute(lod_attr(level, "corners"), Sdf.ValueTypeNames.IntArray).Set(
            Vt.IntArray.FromNumpy(np.ascontiguousarray(self.corners, np.int32)))
        prim.CreateAttribute(lod_attr(level, "error"), Sdf.ValueTypeNames.Float).Set(float(self.error))
        self.fins.write(prim, lambda name: lod_attr(level, name))


def read_lods(prim, time=None) -> list[LodLevel]:
    """The levels authored on a prim, 1, 2, ... up to the first missing (raw: readers check them)."""
    out = []
    for k in range(1, LOD_MAX + 1):
        corners = authored(prim, lod_attr(k, "corners"), time)
        if corners is None:
            break
        err = authored(prim, lod_attr(k, "error"), time)
        out.append(LodLevel(np.asarray(corners, np.int64).reshape(-1), float("nan") if err is None else float(err),
                            FinArrays.read(prim, time, lambda name, k=k: lod_attr(k, name))))
    return out


def write_textures(prim, shells: str, fins: str, albedo: str, albedo_colour_space: str) -> None:
    """The three texture asset paths (relative to the layer), the albedo's colour space as metadata."""
    from pxr import Sdf
    for name, path in ((SHELL_TEXTURE, shells), (FIN_TEXTURE, fins), (ALBEDO_TEXTURE, albedo)):
        a = prim.CreateAttribute(name, type_name(name), custom=False)
        a.Set(Sdf.AssetPath(path))
        if name == ALBEDO_TEXTURE:
            a.SetColorSpace(albedo_colour_space)


def texture_path(prim, name: str) -> str | None:
    """A texture attribute's resolved path ('' where it does not resolve, None where unset)."""
    v = authored(prim, name)
    return None if v is None else (v.resolvedPath or "")
