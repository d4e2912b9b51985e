"""The USD scene delegate: the only preview code that reads USD.

It answers the render index's questions (points, topology, fur parameters, fins, textures)
and turns USD change notices into dirty bits, like Hydra's UsdImaging scene delegate.
"""
from __future__ import annotations

import tempfile
from enum import IntFlag
from pathlib import Path

import numpy as np


class DirtyBits(IntFlag):
    CLEAN = 0
    POINTS = 1
    TOPOLOGY = 2
    FUR_PARAMS = 4
    TEXTURES = 8
    FINS = 16
    TRANSFORM = 32
    ALL = 63


PROPERTY_BITS = {
    "points": DirtyBits.POINTS,
    "faceVertexIndices": DirtyBits.TOPOLOGY, "faceVertexCounts": DirtyBits.TOPOLOGY,
    "primvars:st": DirtyBits.TOPOLOGY, "primvars:st:indices": DirtyBits.TOPOLOGY,
    "fur:length": DirtyBits.FUR_PARAMS, "fur:shellCount": DirtyBits.FUR_PARAMS,
    "fur:tiling": DirtyBits.FUR_PARAMS, "fur:density": DirtyBits.FUR_PARAMS,
    "fur:specularExponent": DirtyBits.FUR_PARAMS, "fur:hairRadius": DirtyBits.FUR_PARAMS,
    "fur:shellTexture": DirtyBits.TEXTURES, "fur:finTexture": DirtyBits.TEXTURES,
    "fur:albedoTexture": DirtyBits.TEXTURES,
    "fur:finTiling": DirtyBits.FINS, "fur:finEdges": DirtyBits.FINS, "fur:finFaces": DirtyBits.FINS,
    "fur:finSt": DirtyBits.FINS, "fur:finAlbedoDuDv": DirtyBits.FINS,
    "fur:gravity": DirtyBits.FUR_PARAMS, "fur:wind": DirtyBits.FUR_PARAMS,
    "fur:windGustiness": DirtyBits.FUR_PARAMS, "fur:windFrequency": DirtyBits.FUR_PARAMS,
    "primvars:fur:stiffness": DirtyBits.POINTS, "primvars:fur:normalOffset": DirtyBits.POINTS,
}
MOTION_ATTRS = ("fur:gravity", "fur:wind", "fur:windGustiness", "fur:windFrequency")


def _finite_or(v, default: float) -> float:
    """v as a float where finite and >= 0 (what the validator accepts), else the default."""
    try:
        v = float(v)
    except (TypeError, ValueError):
        return default
    return v if np.isfinite(v) and v >= 0 else default


def property_bits(name: str) -> DirtyBits:
    if name.startswith("xformOp"):
        return DirtyBits.TRANSFORM
    return PROPERTY_BITS.get(name, DirtyBits.CLEAN)


def _read_image_parts(resolved: str) -> list[tuple[list[str], np.ndarray]]:
    """(channel names, pixels (H, W, C) float32) per part; usdz members through Ar."""
    import OpenImageIO as oiio
    from pxr import Ar

    def read(path):
        inp = oiio.ImageInput.open(path)
        if inp is None:
            from ..errors import oiio_error
            raise RuntimeError(f"cannot read texture {resolved}: {oiio_error()}")
        parts = []
        try:
            while inp.seek_subimage(len(parts), 0):
                spec = inp.spec()
                px = np.asarray(inp.read_image(oiio.FLOAT), np.float32).reshape(spec.height, spec.width, spec.nchannels)
                parts.append((list(spec.channelnames), px))
        finally:
            inp.close()
        return parts

    if "[" in resolved and resolved.endswith("]"):
        asset = Ar.GetResolver().OpenAsset(Ar.ResolvedPath(resolved))
        with tempfile.TemporaryDirectory() as tmp:
            f = Path(tmp) / Path(resolved[resolved.rindex("[") + 1:-1]).name
            f.write_bytes(asset.GetBuffer())
            return read(str(f))
    return read(resolved)


def _channels(parts, want) -> np.ndarray:
    out = []
    for names, px in parts:
        out.append(np.stack([px[..., names.index(c)] if c in names else np.ones(px.shape[:2], np.float32)
                             for c in want], -1))
    return np.stack(out)


class UsdSceneDelegate:
    """Reads fur meshes from a USD stage; change notices become dirty bits per prim path."""

    def __init__(self, stage, time=None):
        from pxr import Tf, Usd
        self.stage = stage
        self.time = Usd.TimeCode.Default() if time is None else time
        self._dirty: dict[str, DirtyBits] = {}
        self._listener = Tf.Notice.Register(Usd.Notice.ObjectsChanged, self._on_changed, stage)

    # -- change tracking ------------------------------------------------------------------
    def _on_changed(self, notice, sender):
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
        for path in self.fur_meshes():
            p = self._prim(path)
            for name in ("points", "primvars:fur:normalOffset", "primvars:fur:stiffness", *MOTION_ATTRS):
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
        from pxr import Usd, UsdGeom
        return [str(p.GetPath()) for p in Usd.PrimRange(self.stage.GetPseudoRoot())
                if p.IsA(UsdGeom.Mesh) and "FurAPI" in p.GetAppliedSchemas()]

    def _prim(self, path):
        return self.stage.GetPrimAtPath(path)

    def get_points(self, path: str) -> np.ndarray:
        from pxr import UsdGeom
        return np.asarray(UsdGeom.Mesh(self._prim(path)).GetPointsAttr().Get(self.time), np.float64)

    def get_transform(self, path: str) -> np.ndarray:
        """(4, 4) float64 local-to-world, column-vector convention (M @ [x, 1])."""
        from pxr import UsdGeom
        m = UsdGeom.Xformable(self._prim(path)).ComputeLocalToWorldTransform(self.time)
        return np.array(m, np.float64).T

    def get_vertex_primvar(self, path: str, name: str, width: int):
        """A vertex-interpolated primvar as (n,) or (n, width) float64, or None."""
        from pxr import UsdGeom
        pv = UsdGeom.PrimvarsAPI(self._prim(path)).GetPrimvar(name)
        if not pv or not pv.HasValue():
            return None
        v = np.asarray(pv.ComputeFlattened(self.time), np.float64)
        return v.reshape(-1, width) if width > 1 else v.reshape(-1)

    def get_topology(self, path: str) -> dict:
        from pxr import UsdGeom

        from ..topology import triangulate_polygons
        mesh = UsdGeom.Mesh(self._prim(path))
        counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(), np.int64)
        idx = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(), np.int64)
        corners, _ = triangulate_polygons(counts, idx)
        pv = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
        st = np.asarray(pv.Get(), np.float64).reshape(-1, 2)
        sti = np.asarray(pv.GetIndices(), np.int64) if pv.IsIndexed() else np.arange(len(st))
        if pv.GetInterpolation() in ("vertex", "varying"):
            sti = sti[idx]
        return {"faces": idx[corners], "st": st, "st_indices": sti[corners]}

    def get_fur_params(self, path: str) -> dict:
        p = self._prim(path)
        g = lambda n, d=None: (p.GetAttribute(n).Get(self.time) if p.GetAttribute(n) else None) or d  # noqa: E731
        return {"length": float(g("fur:length", 0.02)), "shell_count": int(g("fur:shellCount", 16)),
                "tiling": float(g("fur:tiling", 8.0)), "density": float(p.GetAttribute("fur:density").Get(self.time)
                                                                         if p.GetAttribute("fur:density") else 1.0),
                "specular_exponent": float(g("fur:specularExponent", 40.0)),
                "gravity": tuple(g("fur:gravity", (0, 0, 0))), "wind": tuple(g("fur:wind", (0, 0, 0))),
                "gustiness": float(g("fur:windGustiness", 0.0)), "wind_frequency": float(g("fur:windFrequency", 1.0)),
                "hair_radius": _finite_or(g("fur:hairRadius", 0.0), 0.0)}

    def get_fins(self, path: str) -> dict:
        p = self._prim(path)
        g = lambda n: p.GetAttribute(n).Get(self.time)  # noqa: E731
        return {"edges": np.asarray(g("fur:finEdges"), np.int64).reshape(-1, 2),
                "faces": np.asarray(g("fur:finFaces"), np.int64).reshape(-1, 2),
                "st": np.asarray(g("fur:finSt"), np.float64).reshape(-1, 2),
                "dudv": np.asarray(g("fur:finAlbedoDuDv"), np.float64).reshape(-1, 2),
                "tiling": float(g("fur:finTiling"))}

    def get_textures(self, path: str) -> dict:
        """shells (L, H, W, 8), fins (H, W, 7), albedo (H, W, 4): float32, picture order."""
        from ..furtex.raster import FIN_CHANNELS, SHELL_CHANNELS
        p = self._prim(path)
        res = lambda n: p.GetAttribute(n).Get().resolvedPath  # noqa: E731
        return {"shells": _channels(_read_image_parts(res("fur:shellTexture")), SHELL_CHANNELS),
                "fins": _channels(_read_image_parts(res("fur:finTexture")), FIN_CHANNELS)[0],
                "albedo": _channels(_read_image_parts(res("fur:albedoTexture")), ("R", "G", "B", "A"))[0]}
