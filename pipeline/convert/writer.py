"""Write the fur asset of FUR-SCHEMA.md: root layer, geometry.usdc, fur.usda (the FurAPI
opinions, small and diffable) over fins.usdc (the fin arrays, in crate: FUR-SCHEMA v3), textures/."""
from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import furapi as fa
from ..asset import PROVENANCE_KEY
from ..colour import Albedo, write_albedo
from ..furtex import FurTextures
from ..furtex.io import write_fins, write_shells
from .fallback import LAYER, layers_kept, write_cutouts, write_fallback
from .stages import GeometryResult
from ..mesh.topology import bbox_diagonal, bounds, box_centre

FINS_LAYER = "fins.usdc"   # the fin arrays: bulk data, in crate (sublayered by fur.usda)
GEOMETRY_LAYER = "geometry.usdc"   # the skins: points, topology, st, fur:st, per-point primvars
FAR_ORIGIN = 100.0      # recentre a mesh whose centre is farther than this x its diagonal from the origin


FPS = 24.0      # time codes per second of assets with baked animation


@dataclass(frozen=True)
class AssetMesh:
    geometry: GeometryResult
    albedo: Albedo
    name: str
    points_samples: tuple | None = None     # (times (T,) seconds, points (T, n, 3)) of a deforming mesh
    stiffness: np.ndarray | None = None     # (n,) primvars:fur:stiffness
    comb: np.ndarray | None = None          # (n, 3) primvars:fur:comb (v2)
    length_scale: np.ndarray | None = None  # (n,) primvars:fur:lengthScale (v2)


@dataclass
class AssetInfo:
    root: Path
    files: list[str] = field(default_factory=list)


def _local_origin(points: np.ndarray) -> np.ndarray | None:
    """The offset to write in a double translate, or None when float32 points are precise enough."""
    c = box_centre(points)
    d = bbox_diagonal(points)
    return c if np.linalg.norm(c) > FAR_ORIGIN * max(d, 1e-300) else None


def _define_mesh(stage, path: str, am: AssetMesh, albedo_file: str, looks: str):
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt
    g = am.geometry
    m = g.mesh
    mesh = UsdGeom.Mesh.Define(stage, path)
    origin = _local_origin(m.points)
    pts = m.points - origin if origin is not None else m.points
    p32 = pts.astype(np.float32)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(p32))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(m.n_faces, 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(m.faces.reshape(-1).astype(np.int32)))
    mesh.CreateExtentAttr(Vt.Vec3fArray.FromNumpy(np.stack(bounds(p32))))
    if am.points_samples is not None:
        times, frames = am.points_samples
        ext = mesh.GetExtentAttr()
        for t, fr in zip(times, frames):   # one write per frame (tens), each a whole array
            q = (fr - origin if origin is not None else fr).astype(np.float32)
            tc = Usd.TimeCode(round(float(t) * FPS, 6))
            mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(q), tc)
            ext.Set(Vt.Vec3fArray.FromNumpy(np.stack(bounds(q))), tc)
    api = UsdGeom.PrimvarsAPI(mesh)
    for name, values, typ in ((fa.STIFFNESS, am.stiffness, Sdf.ValueTypeNames.FloatArray),
                              (fa.COMB, am.comb, Sdf.ValueTypeNames.Vector3fArray),
                              (fa.LENGTH_SCALE, am.length_scale, Sdf.ValueTypeNames.FloatArray)):
        if values is not None:
            vt = Vt.Vec3fArray if values.ndim == 2 else Vt.FloatArray
            api.CreatePrimvar(name, typ, UsdGeom.Tokens.vertex).Set(vt.FromNumpy(values.astype(np.float32)))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)   # polygonal: fur sits on these triangles
    if origin is not None:
        mesh.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*map(float, origin)))
    coords = [(fa.ST, m.st, m.st_indices)] if m.has_st else []
    if g.fur_st is not None:
        coords.append((fa.FUR_ST, g.fur_st.st, g.fur_st.st_indices))
    for name, st, idx in coords:
        pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(name, Sdf.ValueTypeNames.TexCoord2fArray,
                                                     UsdGeom.Tokens.faceVarying)
        pv.Set(Vt.Vec2fArray.FromNumpy(st.astype(np.float32)))
        pv.SetIndices(Vt.IntArray.FromNumpy(idx.reshape(-1).astype(np.int32)))

    mat = UsdShade.Material.Define(stage, f"{looks}/{am.name}_albedo")
    surf = UsdShade.Shader.Define(stage, f"{mat.GetPath()}/PreviewSurface")
    surf.CreateIdAttr("UsdPreviewSurface")
    surf.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.8)
    reader = UsdShade.Shader.Define(stage, f"{mat.GetPath()}/StReader")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set(fa.ST)
    tex = UsdShade.Shader.Define(stage, f"{mat.GetPath()}/Albedo")
    tex.CreateIdAttr("UsdUVTexture")
    f = tex.CreateInput("file", Sdf.ValueTypeNames.Asset)
    f.Set(Sdf.AssetPath(albedo_file))
    f.GetAttr().SetColorSpace(am.albedo.colour_space)
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw")   # already linear
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
    rgb = tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    surf.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(rgb)
    mat.CreateSurfaceOutput().ConnectToSource(surf.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)
    return mesh


def _author_fur(prim, am: AssetMesh, fur: fa.FurParams, albedo_file: str) -> None:
    """FurAPI, its attributes (values equal to the schema's fallback are not written) and the
    texture paths."""
    prim.AddAppliedSchema(fa.API)
    g = am.geometry
    replace(fur, tiling=float(g.tiling), fin_tiling=float(g.fin_tiling)).write(prim)
    fa.write_textures(prim, "./textures/shells.exr", "./textures/fins.exr", albedo_file, am.albedo.colour_space)


def _author_fins(prim, am: AssetMesh) -> None:
    """The fin arrays and the levels of detail (the edit target: fins.usdc)."""
    f = am.geometry.fins
    fa.FinArrays(f.edges, f.faces, f.st, f.albedo_dudv).write(prim)
    for k, level in enumerate(am.geometry.levels, 1):
        level.write(prim, k)


def write_asset(folder: Path, name: str, meshes: list[AssetMesh], tex: FurTextures, fur: fa.FurParams,
                up_axis: str, meters_per_unit: float, provenance: dict, fallback_shells: int = 0) -> AssetInfo:
    """Write the whole asset into `folder` (a fresh, empty folder: the caller stages it), with
    `fallback_shells` shells for viewers without FurAPI (convert.fallback; 0: none).

    Returns the root layer path and the files written (relative to `folder`).
    """
    from pxr import Kind, Sdf, Usd, UsdGeom

    folder = Path(folder)
    (folder / "textures").mkdir(parents=True, exist_ok=True)
    write_shells(folder / "textures" / "shells.exr", tex.shells)
    write_fins(folder / "textures" / "fins.exr", tex.fins)
    albedo_files = []
    for am in meshes:
        fn = "albedo.exr" if len(meshes) == 1 else f"albedo_{am.name}.exr"
        write_albedo(folder / "textures" / fn, am.albedo)
        albedo_files.append(f"./textures/{fn}")

    root_path = folder / f"{name}.usda"
    geo = Sdf.Layer.CreateNew(str(folder / GEOMETRY_LAYER))
    furl = Sdf.Layer.CreateNew(str(folder / "fur.usda"))
    fins = Sdf.Layer.CreateNew(str(folder / FINS_LAYER))
    furl.subLayerPaths.append("./" + FINS_LAYER)
    root = Sdf.Layer.CreateNew(str(root_path))
    root.subLayerPaths.append("./fur.usda")
    root.subLayerPaths.append("./" + GEOMETRY_LAYER)
    stage = Usd.Stage.Open(root)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z if up_axis.upper() == "Z" else UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, float(meters_per_unit))
    root.customLayerData = {PROVENANCE_KEY: json.dumps(provenance, sort_keys=True, default=str)}

    # geometry.usdc stands alone too: its own metadata and a def of the model
    stage.SetEditTarget(Usd.EditTarget(geo))
    top = UsdGeom.Xform.Define(stage, f"/{name}")
    looks = f"/{name}/Looks"
    stage.DefinePrim(looks, "Scope")
    prims = [_define_mesh(stage, f"/{name}/{am.name}", am, albedo_files[i], looks)
             for i, am in enumerate(meshes)]
    geo.defaultPrim = name
    geo.pseudoRoot.SetInfo("upAxis", "Z" if up_axis.upper() == "Z" else "Y")
    geo.pseudoRoot.SetInfo("metersPerUnit", float(meters_per_unit))

    stage.SetEditTarget(Usd.EditTarget(furl))
    for am, mesh, alb in zip(meshes, prims, albedo_files):
        _author_fur(stage.OverridePrim(mesh.GetPath()), am, fur, alb)
    furl.defaultPrim = name

    kept = layers_kept(fur.shell_count, fallback_shells)
    if kept:
        fb = Sdf.Layer.CreateNew(str(folder / LAYER))
        root.subLayerPaths.append("./" + LAYER)
        stage.SetEditTarget(Usd.EditTarget(fb))
        write_fallback(stage, f"/{name}", [(am.name, str(m.GetPath()), am) for am, m in zip(meshes, prims)],
                       fur, write_cutouts(folder, tex.shells, kept), kept, albedo_files, "./" + GEOMETRY_LAYER)
        fb.defaultPrim = name
        fb.Save()

    stage.SetEditTarget(Usd.EditTarget(root))
    root.defaultPrim = name
    anim = [am.points_samples[0] for am in meshes if am.points_samples is not None]
    if anim:
        stage.SetTimeCodesPerSecond(FPS)
        stage.SetStartTimeCode(0.0)
        stage.SetEndTimeCode(round(max(float(t[-1]) for t in anim) * FPS, 6))
    Usd.ModelAPI(stage.DefinePrim(f"/{name}", "Xform")).SetKind(Kind.Tokens.component)
    del top
    geo.Save()
    # last: the levels of detail may still be being built (convert.stages, build_geometry's pool)
    stage.SetEditTarget(Usd.EditTarget(fins))
    for am, mesh in zip(meshes, prims):
        _author_fins(stage.OverridePrim(mesh.GetPath()), am)
    fins.defaultPrim = name
    for layer in (fins, furl, root):
        layer.Save()
    files = sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())
    return AssetInfo(root_path, files)


USDZ_TIME = 946684800      # 2000-01-01: the members' time in a usdz (SOURCE_DATE_EPOCH overrides it)


def package_usdz(root: Path, usdz: Path) -> None:
    """Package the asset with UsdUtils (all dependencies, relative paths kept). The zip records
    each member's file time, so the files are stamped with one fixed time while it packages
    (then given theirs back): the same asset gives the same usdz bytes."""
    import os

    from pxr import Sdf, UsdUtils
    stamp = int(os.environ.get("SOURCE_DATE_EPOCH") or USDZ_TIME)
    files = [p for p in Path(root).parent.rglob("*") if p.is_file() and p != Path(usdz)]
    times = [(p, p.stat()) for p in files]
    try:
        for p in files:
            os.utime(p, (stamp, stamp))
        if not UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(root)), str(usdz)):
            raise RuntimeError(f"UsdUtils could not package {root} into {usdz}")
    finally:
        for p, st in times:
            os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns))
