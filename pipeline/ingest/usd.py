"""USD input: every Mesh prim under the default prim, world-space, with its albedo texture."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..mesh.data import MeshData
from ..mesh.topology import triangulate_polygons


def _albedo_of(prim) -> str | None:
    """File of the UsdUVTexture feeding the bound UsdPreviewSurface's diffuseColor."""
    from pxr import UsdShade
    mat, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    if not mat:
        return None
    shader = mat.ComputeSurfaceSource()[0]
    if not shader:
        return None
    inp = shader.GetInput("diffuseColor")
    if not inp:
        return None
    src = inp.GetConnectedSource()
    if not src:
        return None
    tex = UsdShade.Shader(src[0].GetPrim())
    f = tex.GetInput("file")
    if not f:
        return None
    val = f.Get()
    if val is None:
        return None
    resolved = val.resolvedPath or ""
    return resolved or None


def _st_primvar(mesh):
    from pxr import Sdf, UsdGeom
    api = UsdGeom.PrimvarsAPI(mesh.GetPrim())
    pv = api.GetPrimvar("st")
    if not pv or not pv.HasValue():
        for cand in api.GetPrimvars():
            if cand.GetTypeName() in (Sdf.ValueTypeNames.TexCoord2fArray, Sdf.ValueTypeNames.Float2Array,
                                      Sdf.ValueTypeNames.TexCoord2dArray) and cand.HasValue():
                pv = cand
                break
        else:
            return None
    return pv


def _bake_skel(stage) -> None:
    """UsdSkel input: bake skinning into time-sampled points, in the stage's session layer only
    (the input files are never written). The meshes then read as deforming meshes."""
    from pxr import Usd, UsdSkel
    roots = [p for p in stage.Traverse() if p.IsA(UsdSkel.Root)]
    if not roots:
        return
    stage.SetEditTarget(Usd.EditTarget(stage.GetSessionLayer()))
    for r in roots:
        UsdSkel.BakeSkinning(Usd.PrimRange(r))


def read_usd_meshes(path: Path, prims: str | None = None) -> list[MeshData]:
    """Every selected Mesh prim as MeshData; data of the wrong type or shape is bad input."""
    try:
        return _read_usd_meshes(path, prims)
    except InputError:
        raise
    except (TypeError, ValueError, IndexError, OverflowError) as e:
        raise InputError(path, f"malformed mesh data ({type(e).__name__}: {str(e)[:120]})") from None


def _read_usd_meshes(path: Path, prims: str | None = None) -> list[MeshData]:
    from pxr import Tf, Usd, UsdGeom
    from ..errors import safe_message
    try:
        stage = Usd.Stage.Open(str(path))
    except Tf.ErrorException as e:
        raise InputError(path, f"not a readable USD layer ({safe_message(e)})") from None
    if stage is None:
        raise InputError(path, "not a readable USD layer")
    root = stage.GetDefaultPrim() or stage.GetPseudoRoot()
    _bake_skel(stage)
    up = UsdGeom.GetStageUpAxis(stage)
    mpu = UsdGeom.GetStageMetersPerUnit(stage)
    pat = re.compile(prims) if prims else None
    cache = UsdGeom.XformCache()
    out = []
    for prim in Usd.PrimRange(root):
        if not prim.IsA(UsdGeom.Mesh):
            continue
        ppath = str(prim.GetPath())
        if pat and not pat.search(ppath):
            continue
        mesh = UsdGeom.Mesh(prim)
        pattr = mesh.GetPointsAttr()
        times = pattr.GetTimeSamples()
        t0 = Usd.TimeCode(times[0]) if times else Usd.TimeCode.Default()
        got = pattr.Get(t0)
        pts = np.array(got if got is not None else [], dtype=np.float64).reshape(-1, 3)
        counts = np.array(mesh.GetFaceVertexCountsAttr().Get() or [], dtype=np.int64)
        idx = np.array(mesh.GetFaceVertexIndicesAttr().Get() or [], dtype=np.int64)
        if counts.sum() != idx.size:
            raise InputError(f"{path}:{ppath}", f"faceVertexCounts sum to {counts.sum()} but there are "
                                                f"{idx.size} faceVertexIndices")
        corners, poly = triangulate_polygons(counts, idx)
        if mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded:
            corners = corners[:, ::-1]
        faces = idx[corners]
        cache.SetTime(t0)
        xf = np.array(cache.GetLocalToWorldTransform(prim), dtype=np.float64)  # row-vector convention
        pts_w = pts @ xf[:3, :3] + xf[3, :3]
        samples = None
        # a deforming or moving mesh: its points' samples and its (ancestors') transforms'
        all_times = set(times)
        q = prim
        while q and not q.IsPseudoRoot():
            if q.IsA(UsdGeom.Xformable):
                all_times |= set(UsdGeom.Xformable(q).GetTimeSamples())
            q = q.GetParent()
        if len(all_times) > 1:
            frames = []
            for t in sorted(all_times):
                v = np.array(pattr.Get(Usd.TimeCode(t)), np.float64).reshape(-1, 3)
                if v.shape != pts.shape:
                    frames = None
                    break
                cache.SetTime(Usd.TimeCode(t))
                x = np.array(cache.GetLocalToWorldTransform(prim), np.float64)
                frames.append(v @ x[:3, :3] + x[3, :3])
            if frames is not None:
                ts = np.array(sorted(all_times), np.float64)
                samples = ((ts - ts[0]) / stage.GetTimeCodesPerSecond(), np.stack(frames))
        st = st_idx = None
        pv = _st_primvar(mesh)
        if pv is not None:
            vals = np.array(pv.Get(), dtype=np.float64).reshape(-1, 2)
            interp = pv.GetInterpolation()
            ind = np.array(pv.GetIndices() or [], dtype=np.int64) if pv.IsIndexed() else None
            if interp == UsdGeom.Tokens.faceVarying:
                per_corner = ind if ind is not None else np.arange(len(vals), dtype=np.int64)
                if per_corner.size == idx.size:
                    st, st_idx = vals, per_corner[corners]
            elif interp in (UsdGeom.Tokens.vertex, UsdGeom.Tokens.varying):
                per_point = ind if ind is not None else np.arange(len(vals), dtype=np.int64)
                if per_point.size == len(pts):
                    st, st_idx = vals, per_point[faces]
            elif interp == UsdGeom.Tokens.uniform:
                per_face = ind if ind is not None else np.arange(len(vals), dtype=np.int64)
                if per_face.size == len(counts):
                    st, st_idx = vals, np.repeat(per_face[poly][:, None], 3, axis=1)
        albedo = _albedo_of(prim)
        out.append(MeshData(points=pts_w, faces=faces, st=st, st_indices=st_idx, albedo=albedo,
                            name=prim.GetName(), source=f"{path}:{ppath}",
                            up_axis=str(up), meters_per_unit=float(mpu),
                            points_samples=samples))
    return out
