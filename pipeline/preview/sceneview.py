"""An asset opened for drawing, whatever draws it: the stage, the scene delegate, a render index
over a render delegate, and the framing every view starts from. No GL here: the headless
renderer, the window and the browser viewer's exporter share it."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..asset import open_asset, provenance
from ..errors import InputError
from ..mesh.topology import bounds, default_tile_size
from .camera import Camera, frame_bounds
from .index import RenderIndex
from .scene import UsdSceneDelegate


class SceneView:
    """delegate : a callable giving the render delegate, called once the asset has opened."""

    def __init__(self, asset: str | Path, delegate):
        self.root, self.stage = open_asset(asset)
        self.scene = UsdSceneDelegate(self.stage)
        if not self.scene.fur_meshes():
            raise InputError(self.root, "no Mesh with FurAPI to draw")
        self.delegate = delegate()
        self.index = RenderIndex(self.scene, self.delegate)
        self.index.sync()

    @property
    def up_axis(self) -> str:
        from pxr import UsdGeom
        return str(UsdGeom.GetStageUpAxis(self.stage))

    def bounds(self, with_fur: bool = True) -> tuple[np.ndarray, np.ndarray]:
        los, his = [], []
        for p in self.index.prims.values():
            w = p.points @ p.transform[:3, :3].T + p.transform[:3, 3]
            pad = p.params.length if with_fur else 0.0
            lo, hi = bounds(w)
            los.append(lo - pad)
            his.append(hi + pad)
        return np.min(los, axis=0), np.max(his, axis=0)

    def default_camera(self, azimuth: float = 35.0, elevation: float = 15.0, distance: float = 1.0,
                       target=None, fov: float = 30.0) -> Camera:
        """The framing camera (see frame_bounds): target a point (3,) or a prim path."""
        lo, hi = self.bounds()
        if isinstance(target, str):
            target = self.prim_centre(target)
        return frame_bounds(lo, hi, self.up_axis, azimuth, elevation, fov_y=fov, distance=distance, target=target)

    def prim_centre(self, path: str) -> np.ndarray:
        """The world centre of a prim's bounds (InputError where there is no such prim)."""
        from pxr import Usd, UsdGeom
        prim = self.stage.GetPrimAtPath(path) if path.startswith("/") else None
        if not prim:
            raise InputError(self.root, f"--target {path}: no such prim (a prim path like /spot/mesh, or 'x y z')")
        box = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_]).ComputeWorldBound(prim)
        r = box.ComputeAlignedRange()
        if r.IsEmpty():
            raise InputError(self.root, f"--target {path}: the prim has no extent to look at")
        return (np.array(r.GetMin(), np.float64) + np.array(r.GetMax(), np.float64)) * 0.5

    def close_up(self, azimuth: float = 35.0, elevation: float = 15.0, tiles: float = 3.0) -> Camera:
        """A close-up where about `tiles` fur tiles fill the frame: looking from the default
        camera's direction at the surface point nearest that camera (so it faces the view)."""
        far = self.default_camera(azimuth, elevation)
        best, best_d, tile = None, np.inf, np.inf
        for p in self.index.prims.values():
            w = p.points @ p.transform[:3, :3].T + p.transform[:3, 3]
            d = np.linalg.norm(w - far.eye, axis=1)
            i = int(np.argmin(d))
            if d[i] < best_d:
                best, best_d = w[i], d[i]
            scale = float(np.linalg.norm(p.transform[:3, :3], axis=0).max())
            tile = min(tile, scale / max(p.params.tiling, 1e-12) if p.topo.has_fur_st else np.inf)
        if not np.isfinite(tile):       # v1: a tile per 1/tiling of st; its world size from the asset's record
            tile = self.tile_size()
        lo, hi = self.bounds()
        framing = np.linalg.norm(far.eye - far.target)
        want = tiles * tile / far.pixel_size(1.0, 1.0)       # the distance at which the view is that tall
        return frame_bounds(lo, hi, self.up_axis, azimuth, elevation, fov_y=far.fov_y,
                            distance=float(np.clip(want / max(framing, 1e-12), 1e-4, 1.0)), target=best)

    def tile_size(self) -> float:
        """The fur tile's world size the asset records (furpipe convert), else convert's default
        for these bounds."""
        data = provenance(self.stage)
        lo, hi = self.bounds(with_fur=False)
        return float(data.get("tile_size") or default_tile_size(np.stack([lo, hi])))

    def set_time(self, time_code: float) -> None:
        """Move the stage's time: animated points, tweened normals and motion follow."""
        self.scene.set_time(time_code)
