"""Build samples/good and samples/bad: one small bad asset per rule, each failing only its rule.

    python -m furpipe.samplegen [SAMPLES_DIR]

Every sample is a tiny torus asset made by `furpipe convert`, then (for bad ones) changed in
one way. samples/bad/EXPECTED.json maps each bad sample to the rule it must fail.
"""
from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from . import furapi as fa

TINY = {"hairs": 300, "resolution": 16, "shells": 4, "fin_width": 16, "fin_height": 8}


def _convert(src: Path, out: Path, name: str, usdz: bool = False) -> Path:
    from .convert import ConvertOptions, convert
    rep = convert(src, out, ConvertOptions(name=name, overrides=TINY, usdz=usdz, fur_color=(0.6, 0.45, 0.3)))
    return rep.asset


def _fur_prim(asset: Path):
    from pxr import Sdf
    layer = Sdf.Layer.FindOrOpen(str(asset / "fur.usda"))
    prim = [p for p in layer.rootPrims[0].nameChildren][0]
    return layer, prim


def _set_attr(asset: Path, name: str, value, typ=None):
    from pxr import Sdf
    layer, prim = _fur_prim(asset)
    spec = prim.attributes.get(name)
    if value is None:
        if spec:
            prim.RemoveProperty(spec)
    else:
        if spec is None:
            spec = Sdf.AttributeSpec(prim, name, typ or Sdf.ValueTypeNames.Float)
        spec.default = value
    layer.Save()


def _get_attr(asset: Path, name: str):
    _, prim = _fur_prim(asset)
    return prim.attributes[name].default


def _rewrite_texture(path: Path, fn) -> None:
    """Read every part (furpipe.asset's reader), change them with fn, write them back."""
    import OpenImageIO as oiio

    from .asset import read_image
    parts = []
    for name, chans, px in read_image(str(path)).require().parts:
        spec = oiio.ImageSpec(px.shape[1], px.shape[0], px.shape[2], oiio.HALF)
        spec.channelnames = tuple(chans)
        spec.attribute("compression", "zip")
        if name:
            spec.attribute("name", name)
        parts.append((spec, px))
    parts = fn(parts)
    for spec, _ in parts:
        spec.attribute("DateTime", "")      # same input, same bytes
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), [s for s, _ in parts])
    for i, (s, px) in enumerate(parts):
        if i:
            out.open(str(path), s, "AppendSubimage")
        out.write_image(np.ascontiguousarray(px, np.float32))
    out.close()


def _mutations():
    """name -> (rule it must fail, function(asset folder))."""
    from pxr import Gf, Sdf, Vt

    def api_on_xform(a):
        from pxr import Sdf
        layer, prim = _fur_prim(a)
        top = layer.rootPrims[0]
        top.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=[fa.API]))
        layer.Save()

    def truncate(a):
        p = a / "textures" / "shells.exr"
        data = p.read_bytes()
        p.write_bytes(data[: len(data) // 2])

    def drop_channel(a):
        def fn(parts):
            out = []
            for s, px in parts:
                names = list(s.channelnames)
                keep = [i for i, n in enumerate(names) if n != "src.u"]
                import OpenImageIO as oiio
                ns = oiio.ImageSpec(s.width, s.height, len(keep), oiio.HALF)
                ns.channelnames = tuple(names[i] for i in keep)
                out.append((ns, px[..., keep]))
            return out
        _rewrite_texture(a / "textures" / "fins.exr", fn)

    def nan_texture(a):
        def fn(parts):
            s, px = parts[1]
            px = px.copy()
            px[3, 3, 0] = np.nan
            return [parts[0], (s, px), *parts[2:]]
        _rewrite_texture(a / "textures" / "shells.exr", fn)

    def fin_past_last_point(a):
        e = np.array(_get_attr(a, fa.FIN_EDGES))
        e[5, 1] = 100000
        _set_attr(a, fa.FIN_EDGES, Vt.Vec2iArray.FromNumpy(e.astype(np.int32)))

    def wrong_fin_face(a):
        f = np.array(_get_attr(a, fa.FIN_FACES))
        f[7, 0] = (f[7, 0] + 40) % len(f)        # a face that does not hold fin 7's edge
        _set_attr(a, fa.FIN_FACES, Vt.Vec2iArray.FromNumpy(f.astype(np.int32)))

    def short_dudv(a):
        d = np.array(_get_attr(a, fa.FIN_ALBEDO_DUDV))[:-1]
        _set_attr(a, fa.FIN_ALBEDO_DUDV, Vt.Vec2fArray.FromNumpy(d.astype(np.float32)))

    def nan_fin_st(a):
        s = np.array(_get_attr(a, fa.FIN_ST))
        s[4, 0] = np.nan
        _set_attr(a, fa.FIN_ST, Vt.Vec2fArray.FromNumpy(s.astype(np.float32)))

    def wrong_dudv(a):
        d = np.array(_get_attr(a, fa.FIN_ALBEDO_DUDV))
        d[3] = d[3] * 2 + 0.01
        _set_attr(a, fa.FIN_ALBEDO_DUDV, Vt.Vec2fArray.FromNumpy(d.astype(np.float32)))

    def edit_primvar(a, name, values=None, indices=None, interpolation=None):
        """Override a coordinate primvar in fur.usda: values(v) / indices(i) return new arrays."""
        from pxr import Usd, UsdGeom
        stage = Usd.Stage.Open(str(a / f"{a.name}.usda"))
        mesh = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)][0]
        stage.SetEditTarget(Usd.EditTarget(Sdf.Layer.FindOrOpen(str(a / "fur.usda"))))
        pv = UsdGeom.PrimvarsAPI(mesh).GetPrimvar(name)
        if values:
            pv.Set(Vt.Vec2fArray.FromNumpy(values(np.array(pv.Get(), np.float64)).astype(np.float32)))
        if indices:
            pv.SetIndices(Vt.IntArray.FromNumpy(indices(np.array(pv.GetIndices())).astype(np.int32)))
        if interpolation:
            pv.SetInterpolation(interpolation)
        stage.GetEditTarget().GetLayer().Save()

    def with_nan(v):
        v[0, 0] = np.nan
        return v

    def past_the_end(i):
        i[5] = 100000
        return i

    def nan_st(a):
        edit_primvar(a, fa.ST, values=with_nan)

    def collapse_one_ring(a):
        """All faces around point 0 degenerate; fin du/dv and the fur coordinates recomputed so
        only the normals are wrong."""
        from pxr import Usd, UsdGeom
        stage = Usd.Stage.Open(str(a / f"{a.name}.usda"))
        mesh = UsdGeom.Mesh([p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)][0])
        pts = np.array(mesh.GetPointsAttr().Get(), np.float64)
        f = np.array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
        ring = np.unique(f[(f == 0).any(axis=1)])
        pts[ring] = pts[0]
        stage.SetEditTarget(Usd.EditTarget(Sdf.Layer.FindOrOpen(str(a / "fur.usda"))))
        mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(pts.astype(np.float32)))
        p32 = pts.astype(np.float32).astype(np.float64)
        fins = fa.FinArrays.read(mesh.GetPrim())
        e, s = fins.edges, fins.st.reshape(-1, 2, 2)
        ft = fa.authored(mesh.GetPrim(), fa.FIN_TILING)
        length = np.linalg.norm(p32[e[:, 1]] - p32[e[:, 0]], axis=1)
        d = np.zeros((len(e), 2))
        ok = length > 0
        d[ok] = (s[ok, 1] - s[ok, 0]) / (length[ok, None] * ft)
        mesh.GetPrim().GetAttribute(fa.FIN_ALBEDO_DUDV).Set(Vt.Vec2fArray.FromNumpy(d.astype(np.float32)))
        from .furcoords import fur_coordinates
        fc = fur_coordinates(p32, f)
        pv = UsdGeom.PrimvarsAPI(mesh).GetPrimvar(fa.FUR_ST)
        pv.Set(Vt.Vec2fArray.FromNumpy(fc.st.astype(np.float32)))
        pv.SetIndices(Vt.IntArray.FromNumpy(fc.st_indices.reshape(-1).astype(np.int32)))
        ext = np.stack([pts.min(axis=0), pts.max(axis=0)]).astype(np.float32)
        mesh.GetExtentAttr().Set(Vt.Vec3fArray.FromNumpy(ext))
        stage.GetEditTarget().GetLayer().Save()

    def escaping_path(a):
        outside = a.parent / "outside_fins.exr"
        shutil.copyfile(a / "textures" / "fins.exr", outside)
        _set_attr(a, fa.FIN_TEXTURE, Sdf.AssetPath("../outside_fins.exr"), Sdf.ValueTypeNames.Asset)

    def missing_texture(a):
        _set_attr(a, fa.FIN_TEXTURE, Sdf.AssetPath("./textures/missing.exr"), Sdf.ValueTypeNames.Asset)

    def no_up_axis(a):
        layer = Sdf.Layer.FindOrOpen(str(a / f"{a.name}.usda"))
        layer.pseudoRoot.ClearInfo("upAxis")
        layer.Save()

    def broken_layer(a):
        (a / "fur.usda").write_text("#usda 1.0\n(\n  this is not usda {{{\n")

    def negative_stiffness(a):
        from pxr import Usd, UsdGeom
        stage = Usd.Stage.Open(str(a / f"{a.name}.usda"))
        mesh = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)][0]
        stage.SetEditTarget(Usd.EditTarget(Sdf.Layer.FindOrOpen(str(a / "fur.usda"))))
        n = len(mesh.GetAttribute("points").Get())
        stiff = np.full(n, 0.3, np.float32)
        stiff[2] = -0.5
        UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(fa.STIFFNESS, Sdf.ValueTypeNames.FloatArray,
                                                UsdGeom.Tokens.vertex).Set(Vt.FloatArray.FromNumpy(stiff))
        stage.GetEditTarget().GetLayer().Save()

    def set_vertex_primvar(a, name, make, typ):
        """Author a vertex primvar in fur.usda from make(points (n, 3), normals (n, 3))."""
        from pxr import Usd, UsdGeom

        from .normals import vertex_normals
        stage = Usd.Stage.Open(str(a / f"{a.name}.usda"))
        mesh = UsdGeom.Mesh([p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)][0])
        stage.SetEditTarget(Usd.EditTarget(Sdf.Layer.FindOrOpen(str(a / "fur.usda"))))
        pts = np.array(mesh.GetPointsAttr().Get(), np.float64)
        f = np.array(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
        v = make(pts, vertex_normals(pts, f)).astype(np.float32)
        vt = Vt.Vec3fArray if v.ndim == 2 else Vt.FloatArray
        UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(name, typ, UsdGeom.Tokens.vertex).Set(vt.FromNumpy(v))
        stage.GetEditTarget().GetLayer().Save()

    def along(pts, n):
        from .groom import comb_from_direction
        return comb_from_direction(n, [0.0, 0.0, 1.0], 0.5)

    v3 = Sdf.ValueTypeNames.Vector3fArray
    f32 = Sdf.ValueTypeNames.Float
    i32 = Sdf.ValueTypeNames.Int
    return {
        "api_on_xform": ("furpipe:FurApiOnMesh", api_on_xform),
        "missing_fin_tiling": ("furpipe:AttributesPresent", lambda a: _set_attr(a, fa.FIN_TILING, None)),
        "nan_tiling": ("furpipe:AttributesFinite", lambda a: _set_attr(a, fa.TILING, float("nan"), f32)),
        "negative_length": ("furpipe:AttributeRanges", lambda a: _set_attr(a, fa.LENGTH, -0.01, f32)),
        "shell_count_mismatch": ("furpipe:ShellCountMatchesTexture", lambda a: _set_attr(a, fa.SHELL_COUNT, 5, i32)),
        "truncated_shells": ("furpipe:TextureReadable", truncate),
        "fins_missing_channel": ("furpipe:TextureChannels", drop_channel),
        "nan_in_shells": ("furpipe:TextureFinite", nan_texture),
        "fin_past_last_point": ("furpipe:FinEdgesValid", fin_past_last_point),
        "wrong_fin_face": ("furpipe:FinFacesConsistent", wrong_fin_face),
        "short_dudv": ("furpipe:FinArrayLengths", short_dudv),
        "nan_fin_st": ("furpipe:FinDataFinite", nan_fin_st),
        "wrong_dudv": ("furpipe:FinDuDvFormula", wrong_dudv),
        "nan_st": ("furpipe:StPresent", nan_st),
        "nan_fur_st": ("furpipe:FurStValid", lambda a: edit_primvar(a, fa.FUR_ST, values=with_nan)),
        "fur_st_past_the_end": ("furpipe:FurStValid", lambda a: edit_primvar(a, fa.FUR_ST, indices=past_the_end)),
        "fur_st_uniform": ("furpipe:FurStValid", lambda a: edit_primvar(a, fa.FUR_ST, interpolation="uniform")),
        # s^3 squeezes the fur towards one side of every chart: density varies by far more than 2x
        "uneven_fur_density": ("furpipe:FurDensity", lambda a: edit_primvar(
            a, fa.FUR_ST, values=lambda v: np.stack([np.sign(v[:, 0]) * np.abs(v[:, 0] / 0.3) ** 3 * 0.3, v[:, 1]], 1))),
        "degenerate_normals": ("furpipe:ExtrusionNormals", collapse_one_ring),
        "escaping_path": ("furpipe:AssetPathInsidePackage", escaping_path),
        "missing_texture": ("usdUtilsValidators:MissingReferenceValidator", missing_texture),
        "no_up_axis": ("usdGeomValidators:StageMetadataChecker", no_up_axis),
        "broken_layer": ("furpipe:LayersParse", broken_layer),
        "nan_wind": ("furpipe:MotionParams", lambda a: _set_attr(a, fa.WIND, Gf.Vec3f(float("nan"), 0, 0),
                                                                Sdf.ValueTypeNames.Vector3f)),
        "negative_stiffness": ("furpipe:MotionParams", negative_stiffness),
        "comb_along_normals": ("furpipe:CombValid", lambda a: set_vertex_primvar(a, fa.COMB, lambda p, n: 0.5 * n, v3)),
        "comb_past_the_bend_limit": ("furpipe:CombValid", lambda a: set_vertex_primvar(
            a, fa.COMB, lambda p, n: along(p, n) * 4.0, v3)),
        "nan_comb": ("furpipe:CombValid", lambda a: set_vertex_primvar(
            a, fa.COMB, lambda p, n: np.where(np.arange(len(p))[:, None] == 3, np.nan, along(p, n)), v3)),
        "short_length_scale": ("furpipe:LengthScaleValid", lambda a: set_vertex_primvar(
            a, fa.LENGTH_SCALE, lambda p, n: np.ones(len(p) - 1), Sdf.ValueTypeNames.FloatArray)),
        "length_scale_above_one": ("furpipe:LengthScaleValid", lambda a: set_vertex_primvar(
            a, fa.LENGTH_SCALE, lambda p, n: np.full(len(p), 1.5), Sdf.ValueTypeNames.FloatArray)),
    }


def build(samples: Path) -> dict:
    from .shapes import torus, write_obj
    samples = Path(samples)
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "torus.obj"
        write_obj(torus(12, 6, name="torus"), src)
        good = samples / "good"
        bad = samples / "bad"
        for d in (good, bad):
            if d.exists():
                shutil.rmtree(d)
            d.mkdir(parents=True)
        _convert(src, good, "torus")
        usdz_asset = _convert(src, Path(tmp) / "z", "torus_usdz", usdz=True)
        (good / "torus_usdz.usdz").write_bytes((usdz_asset / "torus_usdz.usdz").read_bytes())
        expected = {}
        for name, (rid, fn) in _mutations().items():
            asset = _convert(src, bad, name)
            fn(asset)
            expected[name] = rid
        (bad / "EXPECTED.json").write_text(json.dumps(expected, indent=2, sort_keys=True) + "\n")
    return expected


if __name__ == "__main__":
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "samples"
    for k, v in build(root).items():
        print(f"{k}: {v}")
