"""furpipe's validation rules, registered with USD's validation framework (keyword `furpipe`).

One function per rule; its docstring's first line is the rule's doc. Prim rules run on prims
with FurAPI applied (schemaTypes = the generated TfType); layer rules on every used layer.
Each returns findings as (message, site) pairs, turned into UsdValidation.ValidationError
values: errors are data, never exceptions. Rules skip what an earlier rule already reports
(an unreadable texture is not also "missing channels"), so one defect gives one finding.

Meshes and primvars are read through mesh.usd, as every other stage reads them. The contract's
formulas (finAlbedoDuDv, finFaces, the coordinate checks) are recomputed here on purpose, from
the stored arrays and independently of convert's fins and writer: an independent check of what
convert wrote, so a bug in one is not hidden by the same bug in the other.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import furapi as fa
from ..mesh.usd import read_mesh, texcoords
from ..params import TOL
from .textures import TextureCache

KEYWORD = "furpipe"


@dataclass(frozen=True)
class Rule:
    name: str
    kind: str            # "prim" or "layer"
    severity: str        # "error" or "warning"
    fn: object

    @property
    def doc(self) -> str:
        return (self.fn.__doc__ or "").strip().splitlines()[0]


RULES: list[Rule] = []
CACHE = TextureCache()


def rule(name: str, kind: str = "prim", severity: str = "error"):
    def deco(fn):
        RULES.append(Rule(f"{KEYWORD}:{name}", kind, severity, fn))
        return fn
    return deco


# -- helpers ---------------------------------------------------------------------------------

_get = fa.authored


def _np(v, dtype=np.float64):
    return None if v is None else np.asarray(v, dtype)


def _mesh_arrays(prim):
    """(points, counts, indices, triangles): mesh.usd's reader (leftHanded honoured); None where
    absent, triangles None where counts and indices disagree."""
    m = read_mesh(prim)
    return m.points, m.counts, m.indices, m.faces


def _fins(prim):
    a = fa.FinArrays.read(prim)
    return a.edges, a.faces, a.st, a.dudv


def _valid_edges(prim, e):
    """(k,) bool: fins whose edge is in point range with distinct ends (others are FinEdgesValid's)."""
    pts, _, _, _ = _mesh_arrays(prim)
    n = 0 if pts is None else len(pts)
    return (e >= 0).all(axis=1) & (e < n).all(axis=1) & (e[:, 0] != e[:, 1])


_resolved = fa.texture_path


def _at(prim, name: str, text: str):
    """A finding on the property `name` of prim: its message starts with the property's path."""
    return f"{prim.GetPath()}.{name}{text}", prim.GetPath().AppendProperty(name)


def _readable(prim, names):
    """(name, resolved path, TextureCache entry) of each texture in names that reads whole
    (TextureReadable reports the others)."""
    for n in names:
        r = _resolved(prim, n)
        t = CACHE.get(r) if r else None
        if t is not None and t.ok:
            yield n, r, t


# -- rules -----------------------------------------------------------------------------------

@rule("FurApiOnMesh")
def fur_api_on_mesh(prim):
    """FurAPI is applied only to Mesh prims."""
    if prim.GetTypeName() != "Mesh":
        return [(f"FurAPI is applied to {prim.GetTypeName() or 'a typeless prim'} {prim.GetPath()}; "
                 "it can only apply to Mesh", prim.GetPath())]
    return []


@rule("AttributesPresent")
def attributes_present(prim):
    """Every contract attribute has a value (authored, or the schema's fallback)."""
    if prim.GetTypeName() != "Mesh":
        return []
    missing = [n for n in fa.SCALARS + fa.TEXTURES + fa.FIN_ARRAYS if _get(prim, n) is None]
    return [(f"{prim.GetPath()}: {n} has no value (expected by the fur contract)", prim.GetPath().AppendProperty(n))
            for n in missing]


@rule("AttributesFinite")
def attributes_finite(prim):
    """Scalar fur attributes are finite numbers."""
    if prim.GetTypeName() != "Mesh":
        return []
    out = []
    for n in fa.SCALARS + fa.OPTIONAL_SCALARS:
        v = _get(prim, n)
        if v is not None and not math.isfinite(float(v)):
            out.append(_at(prim, n, f" = {v}: expected a finite number"))
    return out


@rule("AttributeRanges")
def attribute_ranges(prim):
    """length > 0, shellCount in 1..256, tilings > 0, density >= 0, specularExponent > 0, hairRadius >= 0."""
    if prim.GetTypeName() != "Mesh":
        return []
    ranges = {fa.LENGTH: (lambda v: v > 0, "> 0"), fa.SHELL_COUNT: (lambda v: 1 <= v <= 256, "in 1..256"),
              fa.TILING: (lambda v: v > 0, "> 0"), fa.FIN_TILING: (lambda v: v > 0, "> 0"),
              fa.DENSITY: (lambda v: v >= 0, ">= 0"), fa.SPECULAR_EXPONENT: (lambda v: v > 0, "> 0"),
              fa.HAIR_RADIUS: (lambda v: v >= 0, ">= 0")}
    out = []
    for n, (ok, want) in ranges.items():
        v = _get(prim, n)
        if v is not None and math.isfinite(float(v)) and not ok(v):
            out.append(_at(prim, n, f" = {v}: expected {want}"))
    return out


@rule("TextureReadable")
def texture_readable(prim):
    """Each fur texture is an image OpenImageIO can read whole."""
    out = []
    for n in fa.TEXTURES:
        r = _resolved(prim, n)
        if r:
            t = CACHE.get(r)
            if not t.ok:
                out.append(_at(prim, n, f": {r} cannot be read ({t.error})"))
    return out


@rule("TextureChannels")
def texture_channels(prim):
    """Each fur texture (every part of shells.exr) has the contract's channels."""
    out = []
    for n, _, t in _readable(prim, fa.CHANNELS):
        want = fa.CHANNELS[n]
        for i, (pname, chans, _) in enumerate(t.parts):
            miss = [c for c in want if c not in chans and not (n == fa.ALBEDO_TEXTURE and c == "A")]
            if n == fa.ALBEDO_TEXTURE and not {"R", "G", "B"} <= set(chans):
                miss = ["R", "G", "B"]
            if miss:
                out.append(_at(prim, n, f": part {pname or i} lacks channel(s) {', '.join(miss)} "
                            f"(has {', '.join(chans)})"))
    return out


@rule("TextureFinite")
def texture_finite(prim):
    """Fur textures hold no NaN or Inf."""
    out = []
    for n, _, t in _readable(prim, fa.TEXTURES):
        bad = sum(int((~np.isfinite(px)).sum()) for _, _, px in t.parts)
        if bad:
            out.append(_at(prim, n, f": {bad} value(s) are NaN or Inf"))
    return out


@rule("ShellCountMatchesTexture")
def shell_count_matches(prim):
    """fur:shellCount equals the number of parts in shells.exr."""
    n = _get(prim, fa.SHELL_COUNT)
    for _, r, t in _readable(prim, [fa.SHELL_TEXTURE]):
        if n is None or len(t.parts) == n:
            return []
        return [(f"{prim.GetPath()}.{fa.SHELL_COUNT} = {n}, but {Path(r).name} has {len(t.parts)} part(s)",
                 prim.GetPath().AppendProperty(fa.SHELL_COUNT))]
    return []


@rule("FinArrayLengths")
def fin_array_lengths(prim):
    """finFaces and finAlbedoDuDv have one entry per fin, finSt two."""
    e, f, s, d = _fins(prim)
    if e is None:
        return []
    k = len(e)
    out = []
    for n, arr, want in ((fa.FIN_FACES, f, k), (fa.FIN_ST, s, 2 * k), (fa.FIN_ALBEDO_DUDV, d, k)):
        if arr is not None and len(arr) != want:
            out.append(_at(prim, n, f" has {len(arr)} entries, expected {want} for {k} fins"))
    return out


@rule("FinEdgesValid")
def fin_edges_valid(prim):
    """finEdges index existing points, with two distinct ends, and each edge appears once."""
    e, _, _, _ = _fins(prim)
    if e is None or len(e) == 0:
        return []
    ok = _valid_edges(prim, e)
    out = []
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        pts, _, _, _ = _mesh_arrays(prim)
        out.append((f"{prim.GetPath()}.{fa.FIN_EDGES}: {int((~ok).sum())} fin(s) index past the last point or "
                    f"repeat a point (first: fin {i} = {tuple(e[i])}, {0 if pts is None else len(pts)} points)",
                    prim.GetPath().AppendProperty(fa.FIN_EDGES)))
    from ..mesh.topology import edge_keys
    lo = int(e.min())                    # keys over the indices' own range: out-of-range ones too
    _, counts = np.unique(edge_keys(e[:, 0] - lo, e[:, 1] - lo, int(e.max()) - lo + 1), return_counts=True)
    if (counts > 1).any():
        out.append((f"{prim.GetPath()}.{fa.FIN_EDGES}: {int((counts > 1).sum())} edge(s) appear more than once",
                    prim.GetPath().AppendProperty(fa.FIN_EDGES)))
    return out


@rule("FinFacesConsistent")
def fin_faces_consistent(prim):
    """finFaces name the faces on each side of each fin's edge (-1 only on boundaries)."""
    from ..mesh.topology import edge_keys, unique_edges
    e, f, _, _ = _fins(prim)
    pts, _, _, tris = _mesh_arrays(prim)
    if e is None or f is None or tris is None or pts is None or len(f) != len(e) or len(e) == 0:
        return []
    ok_e = _valid_edges(prim, e)
    m = len(tris)
    in_range = ((f[:, 0] >= 0) & (f[:, 0] < m)) & ((f[:, 1] == -1) | ((f[:, 1] >= 0) & (f[:, 1] < m)))
    bad = ok_e & ~in_range
    chk = ok_e & in_range

    def holds(face_ids, sel):
        t = tris[face_ids[sel]]
        ee = e[sel]
        return (t == ee[:, :1]).any(axis=1) & (t == ee[:, 1:]).any(axis=1)

    bad[chk] |= ~holds(f[:, 0], chk)
    two = chk & (f[:, 1] >= 0)
    bad[two] |= ~holds(f[:, 1], two)
    # -1 only where the edge really is a boundary (one face)
    edges, inv = unique_edges(tris, len(pts))
    cnt = np.bincount(inv, minlength=len(edges))
    key = edge_keys(e[:, 0], e[:, 1], len(pts))
    ukey = edge_keys(edges[:, 0], edges[:, 1], len(pts))
    pos = np.clip(np.searchsorted(ukey, key), 0, len(ukey) - 1)
    found = ukey[pos] == key
    nfaces = np.where(found, cnt[pos], 0)
    bad |= ok_e & in_range & (f[:, 1] == -1) & (nfaces >= 2)
    bad |= ok_e & ~found
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        return [(f"{prim.GetPath()}.{fa.FIN_FACES}: {int(bad.sum())} fin(s) name faces that do not hold their edge "
                 f"(first: fin {i}, edge {tuple(e[i])}, faces {tuple(f[i])})",
                 prim.GetPath().AppendProperty(fa.FIN_FACES))]
    return []


@rule("FinDataFinite")
def fin_data_finite(prim):
    """finSt and finAlbedoDuDv are finite."""
    _, _, s, d = _fins(prim)
    out = []
    for n, arr in ((fa.FIN_ST, s), (fa.FIN_ALBEDO_DUDV, d)):
        if arr is not None and not np.isfinite(arr).all():
            out.append(_at(prim, n, f": {int((~np.isfinite(arr)).any(axis=-1).sum())} entries are NaN or Inf"))
    return out


@rule("LodValid")
def lod_valid(prim):
    """Levels of detail (fur:lodK:*) name whole triangles, a finite error >= 0 and fins that fit.

    Each level (schemas/README.md) lists corners of the mesh's own triangles, so it reuses its
    points, and carries fin arrays of its own over its faces."""
    levels = fa.read_lods(prim)
    if not levels:
        return []
    _, counts, indices, _ = _mesh_arrays(prim)
    out = []
    if counts is None or (np.asarray(counts) != 3).any():
        return [_at(prim, fa.lod_attr(1, "corners"), ": levels of detail need a mesh of triangles")]
    m, n_points = len(counts), int(np.asarray(indices).max(initial=-1)) + 1
    for k, lv in enumerate(levels, 1):
        c, f = lv.corners, lv.fins
        if c.size == 0 or c.size % 3 or c.min() < 0 or c.max() >= 3 * m:
            out.append(_at(prim, fa.lod_attr(k, "corners"), f": {c.size} corners, not whole triangles of the mesh's "
                                                            f"{3 * m} corners"))
            continue
        if not (np.isfinite(lv.error) and lv.error >= 0):
            out.append(_at(prim, fa.lod_attr(k, "error"), f" is {lv.error}: needs a finite value >= 0"))
        if any(a is None for a in (f.edges, f.faces, f.st, f.dudv)):
            out.append(_at(prim, fa.lod_attr(k, "finEdges"), ": the level's four fin arrays are not all authored"))
            continue
        e = len(f.edges)
        if len(f.faces) != e or len(f.st) != 2 * e or len(f.dudv) != e:
            out.append(_at(prim, fa.lod_attr(k, "finFaces"), f": fin arrays of {len(f.faces)}, {len(f.st)} and "
                                                             f"{len(f.dudv)} entries for {e} fins"))
        elif e and (f.edges.min() < 0 or f.edges.max() >= n_points or f.faces.max() >= c.size // 3
                    or f.faces[:, 0].min() < 0 or f.faces[:, 1].min() < -1):
            out.append(_at(prim, fa.lod_attr(k, "finEdges"), ": fins name points or faces outside the level"))
        elif not (np.isfinite(f.st).all() and np.isfinite(f.dudv).all()):
            out.append(_at(prim, fa.lod_attr(k, "finSt"), ": fin coordinates hold NaN or Inf"))
    return out


@rule("FinDuDvFormula")
def fin_dudv_formula(prim):
    """finAlbedoDuDv = (finSt[2i+1] - finSt[2i]) / (edge length * fur:finTiling)."""
    e, _, s, d = _fins(prim)
    ft = _get(prim, fa.FIN_TILING)
    pts, _, _, _ = _mesh_arrays(prim)
    if e is None or s is None or d is None or ft is None or pts is None or len(s) != 2 * len(e) \
            or len(d) != len(e) or not (math.isfinite(ft) and ft > 0):
        return []
    ok = _valid_edges(prim, e) & np.isfinite(d).all(axis=1) & np.isfinite(s.reshape(-1, 4)).all(axis=1)
    ee = np.where(ok[:, None], e, 0)
    s2 = s.reshape(-1, 2, 2)
    expect, length = fa.fin_albedo_dudv(pts, ee[:, 0], ee[:, 1], s2[:, 0], s2[:, 1], ft)
    ok &= length > 0                      # zero-length edges: the formula has no value
    expect = expect[ok]
    # stored as float32: allow its rounding on top of the formula's tolerance
    tol = np.maximum(np.abs(expect) * TOL.dudv_stored_rtol,
                     TOL.float32_eps * np.abs(s2[ok]).max(axis=(1, 2))[:, None] / (length[ok, None] * ft))
    bad = (np.abs(d[ok] - expect) > tol).any(axis=1)
    if bad.any():
        i = int(np.flatnonzero(ok)[np.flatnonzero(bad)[0]])
        return [(f"{prim.GetPath()}.{fa.FIN_ALBEDO_DUDV}: {int(bad.sum())} fin(s) disagree with the formula "
                 f"(first: fin {i}, {tuple(d[i])} stored)", prim.GetPath().AppendProperty(fa.FIN_ALBEDO_DUDV))]
    return []


def _coordinate_problems(prim, name: str) -> list[str]:
    """What is wrong with a texCoord primvar as the contract reads it: faceVarying (or vertex)
    interpolation, one index per face corner, indices in range, finite values."""
    from pxr import UsdGeom
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar(name)
    _, counts, idx, _ = _mesh_arrays(prim)
    corners = int(counts.sum()) if counts is not None else 0
    npts = int(idx.max()) + 1 if idx is not None and idx.size else 0
    interp = pv.GetInterpolation()
    v = _np(pv.Get())
    out = []
    if interp not in (UsdGeom.Tokens.faceVarying, UsdGeom.Tokens.vertex):
        out.append(f"interpolation is {interp}, expected faceVarying (or vertex)")
    if v is None or v.ndim != 2 or v.shape[-1] != 2:
        return out + ["holds no (s, t) values"]
    if not np.isfinite(v).all():
        out.append(f"{int((~np.isfinite(v)).any(axis=1).sum())} value(s) are NaN or Inf")
    ind = _np(pv.GetIndices(), np.int64) if pv.IsIndexed() else np.arange(len(v))
    want = corners if interp == UsdGeom.Tokens.faceVarying else npts
    if interp in (UsdGeom.Tokens.faceVarying, UsdGeom.Tokens.vertex) and len(ind) != want:
        out.append(f"has {len(ind)} {'indices' if pv.IsIndexed() else 'values'} for {want} "
                   f"{'face corners' if interp == UsdGeom.Tokens.faceVarying else 'points'}")
    elif ind.size and (ind.min() < 0 or ind.max() >= len(v)):
        out.append(f"indices span {ind.min()}..{ind.max()} for {len(v)} values")
    return out


def _has_primvar(prim, name: str) -> bool:
    from pxr import UsdGeom
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar(name)
    return bool(pv) and pv.HasValue()


@rule("StPresent")
def st_present(prim):
    """The albedo's primvars:st is well formed; an asset with its own fur:st may have none."""
    if prim.GetTypeName() != "Mesh":
        return []
    site = prim.GetPath().AppendProperty(fa.primvar_attr(fa.ST))
    if not _has_primvar(prim, fa.ST):
        if _has_primvar(prim, fa.FUR_ST):
            return []                   # no albedo coordinates: a uniform albedo
        return [(f"{prim.GetPath()} has no primvars:st (fur tiling and albedo need it)", prim.GetPath())]
    return [(f"{site}: {p}", site) for p in _coordinate_problems(prim, fa.ST)]


@rule("FurStValid")
def fur_st_valid(prim):
    """primvars:fur:st, where present, is faceVarying, indexed per face corner, in range, finite."""
    if prim.GetTypeName() != "Mesh" or not _has_primvar(prim, fa.FUR_ST):
        return []
    site = prim.GetPath().AppendProperty(fa.primvar_attr(fa.FUR_ST))
    return [(f"{site}: {p}", site) for p in _coordinate_problems(prim, fa.FUR_ST)]


@rule("FurDensity", severity="warning")
def fur_density(prim):
    """Hair density is even: the fur's coordinates (fur:st, else st) spread it within bounds."""
    from ..mesh.quality import coordinate_quality
    if prim.GetTypeName() != "Mesh":
        return []
    name = fa.FUR_ST if _has_primvar(prim, fa.FUR_ST) else fa.ST
    if not _has_primvar(prim, name) or _coordinate_problems(prim, name):
        return []                       # StPresent / FurStValid report those
    mesh = read_mesh(prim)
    pts, tris = mesh.points, mesh.faces
    if pts is None or tris is None or len(tris) == 0 or not np.isfinite(pts).all() or tris.max() >= len(pts):
        return []
    got = texcoords(prim, name, mesh)
    if got is None:
        return []
    q = coordinate_quality(pts, tris, *got)
    if q.spread > TOL.density_spread or q.off_2x > TOL.density_off_2x:
        site = prim.GetPath().AppendProperty(fa.primvar_attr(name))
        return [(f"{site}: hair density varies {q.spread:.3g}x (p95/p5) and is off its mean by more than 2x on "
                 f"{q.off_2x:.1%} of the surface (bounds {TOL.density_spread:g}x, {TOL.density_off_2x:.0%}); "
                 "convert without --fur-coords st gives the fur even coordinates of its own", site)]
    return []


def _per_point(prim, name: str, width: int):
    """(site, values (n, width) or (n,), problem) of a per-point primvar: values None where the
    prim has none; a problem where it is not vertex-interpolated with one value per point."""
    from pxr import UsdGeom
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar(name)
    site = prim.GetPath().AppendProperty(fa.primvar_attr(name))
    if not pv or not pv.HasValue():
        return site, None, None
    v = _np(pv.ComputeFlattened())
    pts, _, _, _ = _mesh_arrays(prim)
    n = 0 if pts is None else len(pts)
    want = (n, width) if width > 1 else (n,)
    if pv.GetInterpolation() != UsdGeom.Tokens.vertex or v.shape != want:
        return site, v, (f"{site}: expected {'a vector3f' if width > 1 else 'a float'} per point, vertex "
                         f"interpolation ({n} points); got {pv.GetInterpolation()} with {len(v)} value(s)")
    return site, v, None


@rule("CombValid")
def comb_valid(prim):
    """primvars:fur:comb, where present: a finite vector per point, in its tangent plane, the lean within the bend limit."""
    from ..motion import MAX_BEND
    from ..mesh.normals import vertex_normals
    site, c, problem = _per_point(prim, fa.COMB, 3)
    if c is None or problem:
        return [(problem, site)] if problem else []
    if not np.isfinite(c).all():
        return [(f"{site}: {int((~np.isfinite(c)).any(axis=1).sum())} vector(s) are NaN or Inf", site)]
    out = []
    lean = np.linalg.norm(c, axis=1)
    over = lean > MAX_BEND * (1 + TOL.float32_eps * 10)
    if over.any():
        out.append((f"{site}: {int(over.sum())} point(s) lean more than the bend limit {MAX_BEND} rad "
                    f"(up to {lean.max():.3g})", site))
    pts, _, _, tris = _mesh_arrays(prim)
    if tris is not None and len(tris) and np.isfinite(pts).all() and tris.max() < len(pts):
        off = np.abs(np.einsum("ij,ij->i", c, vertex_normals(pts, tris)))
        bad = off > TOL.comb_normal_share * lean + TOL.float32_eps
        if bad.any():
            out.append((f"{site}: {int(bad.sum())} vector(s) leave the tangent plane (the normal part is up to "
                        f"{(off / np.maximum(lean, 1e-300))[bad].max():.0%} of the lean; at most "
                        f"{TOL.comb_normal_share:.0%})", site))
    return out


@rule("LengthScaleValid")
def length_scale_valid(prim):
    """primvars:fur:lengthScale, where present: one value per point, each in 0..1."""
    site, v, problem = _per_point(prim, fa.LENGTH_SCALE, 1)
    if v is None or problem:
        return [(problem, site)] if problem else []
    bad = ~np.isfinite(v) | (v < 0) | (v > 1)
    if bad.any():
        return [(f"{site}: {int(bad.sum())} value(s) outside 0..1 or not finite", site)]
    return []


@rule("ExtrusionNormals", severity="warning")
def extrusion_normals(prim):
    """Every point used by a face has a non-zero angle-weighted extrusion normal."""
    from ..mesh.normals import vertex_normals
    pts, _, _, tris = _mesh_arrays(prim)
    if pts is None or tris is None or len(tris) == 0 or not np.isfinite(pts).all() or tris.max() >= len(pts):
        return []
    _, fallback = vertex_normals(pts, tris, return_fallback=True)
    used = np.zeros(len(pts), bool)
    used[tris.reshape(-1)] = True
    n = int((fallback & used).sum())
    if n:
        return [(f"{prim.GetPath()}: {n} point(s) have no extrusion normal (all their faces are degenerate); "
                 "they take a fallback direction", prim.GetPath().AppendProperty("points"))]
    return []


@rule("MotionParams")
def motion_params(prim):
    """Motion attributes are finite, gustiness in 0..1, frequency >= 0, stiffness in 0..1."""
    from pxr import UsdGeom

    from ..motion import check_motion_values
    if prim.GetTypeName() != "Mesh":
        return []
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar(fa.STIFFNESS)
    stiff = pv.Get() if pv and pv.HasValue() else None
    g, w = _get(prim, fa.GRAVITY), _get(prim, fa.WIND)
    msgs = check_motion_values(None if g is None else tuple(g), None if w is None else tuple(w),
                               _get(prim, fa.WIND_GUSTINESS), _get(prim, fa.WIND_FREQUENCY),
                               None if stiff is None else np.asarray(stiff))
    return [(f"{prim.GetPath()}: {m}", prim.GetPath()) for m in msgs]


@rule("AssetPathInsidePackage", kind="layer")
def asset_path_inside_package(layer):
    """Every asset path in the asset's layers is relative and stays inside the asset's folder."""
    from pxr import Sdf
    real = layer.realPath or ""
    if not real or "[" in real:
        return []       # anonymous, or inside a usdz: USD's own package validators judge those
    here = Path(real).resolve().parent
    root = RUN.get("root") or here
    out = []
    for path in sorted(set(_layer_asset_paths(layer))):
        p = Path(path)
        if p.is_absolute():
            out.append((f"{layer.identifier}: asset path @{path}@ is absolute (the asset must be relocatable)",
                        Sdf.Path.absoluteRootPath))
            continue
        try:
            (here / p).resolve().relative_to(root)
        except ValueError:
            out.append((f"{layer.identifier}: asset path @{path}@ leaves the asset's folder {root}",
                        Sdf.Path.absoluteRootPath))
    return out


RUN: dict = {}   # per validation run: "root", the asset's folder


def _layer_asset_paths(layer, attributes: bool = True) -> list[str]:
    """Every asset path a layer names: sublayers, references, payloads and, with attributes,
    asset-valued attributes (without: the layer-valued paths only)."""
    from pxr import Sdf
    paths = list(layer.subLayerPaths)

    def visit(path):
        spec = layer.GetObjectAtPath(path)
        if isinstance(spec, Sdf.PrimSpec):
            for lst in (spec.referenceList, spec.payloadList):
                paths.extend(i.assetPath for i in lst.GetAddedOrExplicitItems() if i.assetPath)
        elif attributes and isinstance(spec, Sdf.AttributeSpec):
            v = spec.default
            if isinstance(v, Sdf.AssetPath):
                paths.append(v.path)
            elif v is not None and hasattr(v, "__iter__") and spec.typeName == Sdf.ValueTypeNames.AssetArray:
                paths.extend(a.path for a in v)
    layer.Traverse(Sdf.Path.absoluteRootPath, visit)
    return paths


def broken_layers(root_layer) -> list[tuple[str, str]]:
    """(path, reason) of every layer under the root (sublayers, references, payloads) that fails
    to open; checked before any validator runs, since USD's raise on such a layer."""
    from pxr import Sdf, Tf
    out, seen, todo = [], set(), [root_layer]
    while todo:
        layer = todo.pop()
        for path in _layer_asset_paths(layer, attributes=False):
            full = layer.ComputeAbsolutePath(path)
            if full in seen or "[" in full:
                continue
            seen.add(full)
            try:
                sub = Sdf.Layer.FindOrOpen(full)
            except Tf.ErrorException as e:
                from ..errors import safe_message
                out.append((path, safe_message(e, "cannot be parsed").strip("'")))
                continue
            if sub is not None:
                todo.append(sub)
    return out
