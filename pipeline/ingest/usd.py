"""USD input: every Mesh prim under the default prim, world-space, with its albedo texture."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..mesh.data import MeshData
from .. import furapi as fa
from ..mesh.usd import first_texcoord_name, motion_times, read_mesh, read_primvar, texcoords, world_point_samples, world_transform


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
    from pxr import Usd, UsdGeom

    from ..asset import open_stage
    stage = open_stage(path)
    root = stage.GetDefaultPrim() or stage.GetPseudoRoot()
    _bake_skel(stage)
    pat = re.compile(prims) if prims else None
    out = []
    for prim in Usd.PrimRange(root):
        if prim.IsA(UsdGeom.Mesh) and not (pat and not pat.search(str(prim.GetPath()))):
            out.append(_mesh_data(path, stage, prim))
    return out


def _mesh_data(path: Path, stage, prim) -> MeshData:
    """One Mesh prim as world-space MeshData at its first time sample, with its motion."""
    from pxr import Usd, UsdGeom
    where = f"{path}:{prim.GetPath()}"
    times = UsdGeom.Mesh(prim).GetPointsAttr().GetTimeSamples()
    t0 = Usd.TimeCode(times[0]) if times else Usd.TimeCode.Default()
    m = read_mesh(prim, t0)
    if m.corners is None:
        n_idx = 0 if m.indices is None else m.indices.size
        n_sum = 0 if m.counts is None else int(m.counts.sum())
        raise InputError(where, f"faceVertexCounts sum to {n_sum} but there are {n_idx} faceVertexIndices")
    pts = m.points if m.points is not None else np.zeros((0, 3))
    xf = world_transform(prim, t0)
    samples = None
    all_times = motion_times(prim)
    if len(all_times) > 1:
        frames = world_point_samples(prim, all_times)
        if frames is not None and frames.shape[1] == len(pts):
            ts = np.array(all_times, np.float64)
            samples = ((ts - ts[0]) / stage.GetTimeCodesPerSecond(), frames)
    name = fa.ST if read_primvar(prim, fa.ST) is not None else first_texcoord_name(prim)
    got = texcoords(prim, name, m, t0) if name else None
    st, st_idx = got if got is not None else (None, None)
    return MeshData(points=pts @ xf[:3, :3] + xf[3, :3], faces=m.faces, st=st, st_indices=st_idx,
                    albedo=_albedo_of(prim), name=prim.GetName(), source=where,
                    up_axis=str(UsdGeom.GetStageUpAxis(stage)), meters_per_unit=float(UsdGeom.GetStageMetersPerUnit(stage)),
                    points_samples=samples)
