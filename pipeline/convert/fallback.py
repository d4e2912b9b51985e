"""A fallback for viewers without FurAPI (FUR-SCHEMA.md v3): alpha-cutout shell meshes that any USD
consumer draws with UsdPreviewSurface alone, so usdview, Blender or a review tool shows fur and
not a bald mesh.

`fallback.usdc` (sublayered by the root layer) holds a variant set `furFallback` on the model
prim. Its `shells` selection, the default, holds `FurFallback`: N meshes, one per kept shell
layer, each its fur mesh's points pushed out along the extrusion normals to that layer's
height. The `none` selection holds nothing: a FurAPI-aware consumer selects it to skip the
fallback. furpipe's renderers draw only FurAPI meshes and its rules judge only FurAPI prims,
and these carry no FurAPI.
- Each mesh references its skin's own prim in geometry.usdc, so the topology and coordinates are
  stored once and each shell costs its points.
- Their material takes the albedo through `st` as the skin does. It takes the cutout from
  the layer's opacity through `fur:st` (or st) times fur:tiling, with opacityThreshold CUTOUT (0.2).
  Inner layers are darkened as the preview darkens them.

Left out: the comb's lean and gravity (the shells are pushed along the normals only), and the
density map (a preview surface multiplies no two textures). The measured look is in
docs/benchmarks/fallback.md.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import furapi as fa
from ..mesh.topology import bounds

VARIANT_SET = "furFallback"
SHELLS, NONE = "shells", "none"
LAYER = "fallback.usdc"
DARKEST = 0.6            # the innermost fallback shell's albedo scale (the preview's skin_darken)
CUTOUT = 0.2             # opacityThreshold: a texel of a hair's cross-section with this coverage is hair


def fallback_file(relative: str) -> bool:
    """Whether an asset's file (relative path) belongs to the fallback."""
    return relative == LAYER or Path(relative).name.startswith("fallback_shell_")


def layers_kept(shell_count: int, n: int) -> list[int]:
    """The shell layers (0-based) the n fallback shells stand for: the middle of each of n even
    slabs of the fur (the outermost layers hold only thin tips)."""
    n = max(0, min(int(n), shell_count))
    return [int((k + 0.5) * shell_count / n) for k in range(n)] if n else []


def write_cutouts(folder: Path, shells: np.ndarray, kept: list[int]) -> list[str]:
    """One 8-bit grey PNG per kept layer: its opacity (picture order, as shells.exr). Returns
    the paths, relative to the asset."""
    import OpenImageIO as oiio

    from ..furapi import SHELL_CHANNELS
    op = SHELL_CHANNELS.index("opacity")
    out = []
    for k in kept:
        rel = f"textures/fallback_shell_{k:02d}.png"
        img = (np.clip(shells[k][..., op], 0, 1) * 255 + 0.5).astype(np.uint8)
        spec = oiio.ImageSpec(img.shape[1], img.shape[0], 1, oiio.UINT8)
        spec.attribute("DateTime", "")
        buf = oiio.ImageBuf(spec)
        buf.set_pixels(oiio.ROI(), np.ascontiguousarray(img[..., None]))
        if not buf.write(str(Path(folder) / rel)):
            raise OSError(f"{folder / rel}: cannot write ({buf.geterror()})")
        out.append("./" + rel)
    return out


def _material(stage, path: str, albedo_file: str, cutout: str, coords: str, tiling: float, darken: float):
    from pxr import Sdf, UsdShade
    mat = UsdShade.Material.Define(stage, path)
    surf = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    surf.CreateIdAttr("UsdPreviewSurface")
    surf.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.9)
    surf.CreateInput("opacityThreshold", Sdf.ValueTypeNames.Float).Set(CUTOUT)

    def reader(name: str, varname: str):
        r = UsdShade.Shader.Define(stage, f"{path}/{name}")
        r.CreateIdAttr("UsdPrimvarReader_float2")
        r.CreateInput("varname", Sdf.ValueTypeNames.String).Set(varname)
        return r.CreateOutput("result", Sdf.ValueTypeNames.Float2)

    def texture(name: str, file: str, st, space: str):
        t = UsdShade.Shader.Define(stage, f"{path}/{name}")
        t.CreateIdAttr("UsdUVTexture")
        t.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(file))
        t.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set(space)
        t.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
        t.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
        t.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(st)
        return t

    alb = texture("Albedo", albedo_file, reader("StReader", fa.ST), "raw")
    alb.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set((darken, darken, darken, 1.0))
    surf.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        alb.CreateOutput("rgb", Sdf.ValueTypeNames.Float3))
    tile = UsdShade.Shader.Define(stage, f"{path}/FurTile")
    tile.CreateIdAttr("UsdTransform2d")
    tile.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(reader("FurStReader", coords))
    tile.CreateInput("scale", Sdf.ValueTypeNames.Float2).Set((tiling, tiling))
    cut = texture("Cutout", cutout, tile.CreateOutput("result", Sdf.ValueTypeNames.Float2), "raw")
    surf.CreateInput("opacity", Sdf.ValueTypeNames.Float).ConnectToSource(cut.CreateOutput("r", Sdf.ValueTypeNames.Float))
    mat.CreateSurfaceOutput().ConnectToSource(surf.ConnectableAPI(), "surface")
    return mat


def write_fallback(stage, model: str, meshes: list, fur: "fa.FurParams", cutouts: list[str], kept: list[int],
                   albedo_files: list[str], geometry_layer: str) -> None:
    """Author the fallback into the stage's edit target (fallback.usdc): meshes is a list of
    (name, mesh path, AssetMesh) of the fur meshes, whose skins `geometry_layer` (a path relative
    to the edit target) holds."""
    from pxr import UsdGeom, UsdShade, Vt
    prim = stage.OverridePrim(model)
    vs = prim.GetVariantSets().AddVariantSet(VARIANT_SET)
    vs.AddVariant(NONE)
    vs.AddVariant(SHELLS)
    vs.SetVariantSelection(SHELLS)
    with vs.GetVariantEditContext():
        UsdGeom.Scope.Define(stage, f"{model}/FurFallback")
        for (name, mesh_path, am), albedo in zip(meshes, albedo_files):
            g = am.geometry
            src = UsdGeom.Mesh(stage.GetPrimAtPath(mesh_path))
            coords = fa.FUR_ST if g.fur_st is not None else fa.ST
            pts = np.asarray(src.GetPointsAttr().Get(), np.float64)
            scale = am.length_scale if am.length_scale is not None else 1.0
            n = g.normals
            for i, k in enumerate(kept):
                h = fur.length * (k + 1) / max(fur.shell_count, 1)
                shell = UsdGeom.Mesh.Define(stage, f"{model}/FurFallback/{name}_shell_{k:02d}")
                # the skin's own prim in the geometry layer alone (not its FurAPI in fur.usda): its
                # topology, st, fur:st and a far mesh's local origin, stored once; a shell adds its points
                shell.GetPrim().GetReferences().AddReference(geometry_layer, mesh_path)
                p = (pts + n * (h * np.asarray(scale, np.float64))[..., None] if np.ndim(scale) else
                     pts + n * h).astype(np.float32)
                shell.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(p))
                shell.CreateExtentAttr(Vt.Vec3fArray.FromNumpy(np.stack(bounds(p))))
                darken = DARKEST + (1.0 - DARKEST) * (i + 1) / len(kept)
                mat = _material(stage, f"{model}/FurFallback/Looks/{name}_shell_{k:02d}", albedo, cutouts[i],
                                coords, float(g.tiling), darken)
                # binding explicitly replaces the skin's (whose material lies outside the reference)
                UsdShade.MaterialBindingAPI.Apply(shell.GetPrim()).Bind(mat)
