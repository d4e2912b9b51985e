"""The asset on disk: find its root layer, open its stage, list its fur prims, read its textures.

Below convert, validate and preview, which all reach an asset through here. Textures are read
through Ar (so members of a usdz package work) with OpenImageIO, one reader for every
multi-part EXR of the contract; errors come back as data (`ImageRead.error`), and `require()`
turns them into an InputError for callers that cannot go on without the pixels.
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import furapi
from .errors import InputError, oiio_error, safe_message
from .fsutil import require_nameable


def resolve_asset(path: str | Path) -> Path:
    """The root layer of an asset given as a layer, a usdz, or the asset's folder."""
    p = Path(path)
    if p.is_dir():
        for c in (p / f"{p.name}.usda", p / f"{p.name}.usd", p / f"{p.name}.usdc"):
            if c.is_file():
                return c
        layers = sorted(p.glob("*.usd*"))
        if len(layers) == 1:
            return layers[0]
        raise InputError(p, "folder holds no root layer named after it (NAME/NAME.usda)")
    if not p.exists():
        raise InputError(p, "no such file")
    return p


def open_stage(path: str | Path):
    """A Usd.Stage of the root layer; InputError where USD cannot read it."""
    from pxr import Sdf, Tf, Usd
    path = require_nameable(path)
    if path.suffix.lower() == ".usdz":
        from .limits import check_usdz
        check_usdz(path)
    try:
        if Sdf.Layer.FindOrOpen(str(path)) is None:
            raise InputError(path, "not a USD layer USD can read")
        stage = Usd.Stage.Open(str(path))
    except Tf.ErrorException as e:
        raise InputError(path, f"not a readable USD layer ({safe_message(e, 'parse error')})") from None
    if stage is None:
        raise InputError(path, "not a readable USD layer")
    return stage


def open_asset(path: str | Path):
    """(root layer path, stage) of an asset given as a layer, a usdz or a folder."""
    root = resolve_asset(path)
    return root, open_stage(root)


def fur_prims(stage) -> list:
    """The Mesh prims with FurAPI applied, in stage order."""
    from pxr import Usd, UsdGeom
    return [p for p in Usd.PrimRange(stage.GetPseudoRoot()) if p.IsA(UsdGeom.Mesh) and furapi.has_fur(p)]


PROVENANCE_KEY = "furpipe"      # the root layer's customLayerData key convert records its inputs under


def provenance(stage) -> dict:
    """What furpipe convert recorded in the root layer (hair parameters, tile size, versions);
    {} for an asset it did not write, or a record that is not a JSON object."""
    import json
    raw = stage.GetRootLayer().customLayerData.get(PROVENANCE_KEY) or "{}"
    try:
        data = json.loads(raw)
    except (TypeError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def asset_root(stage) -> Path:
    """The asset's folder: where its root layer lives (for a usdz, where the package lives)."""
    p = stage.GetRootLayer().realPath or stage.GetRootLayer().identifier
    return Path(p.split("[")[0]).resolve().parent


# -- textures ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class ImageRead:
    """What one image file holds: parts, each (part name, channel names, pixels (H, W, C) float32,
    picture order), or the error that stopped the read."""

    path: str
    parts: list
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None

    def require(self) -> "ImageRead":
        if not self.ok:
            raise InputError(self.path, f"cannot read the texture ({self.error})")
        if not self.parts:
            raise InputError(self.path, "the texture holds no image")
        return self

    def channels(self, want) -> np.ndarray:
        """(parts, H, W, len(want)) float32, channels looked up by name (EXR sorts them); a
        missing channel reads as 1 (the albedo's A, where an image has none)."""
        out = []
        for _, names, px in self.parts:
            out.append(np.stack([px[..., names.index(c)] if c in names else np.ones(px.shape[:2], np.float32)
                                 for c in want], -1))
        if len({x.shape for x in out}) != 1:
            raise InputError(self.path, "the texture's parts differ in size")
        return np.stack(out)


def read_image(resolved: str) -> ImageRead:
    """Every part of an image, by its resolved path (a file, or a usdz member through Ar)."""
    if "[" in resolved and resolved.endswith("]"):          # a member of a usdz package
        from pxr import Ar
        asset = Ar.GetResolver().OpenAsset(Ar.ResolvedPath(resolved))
        if asset is None:
            return ImageRead(resolved, [], "cannot open the packaged file")
        with tempfile.TemporaryDirectory() as tmp:
            f = Path(tmp) / Path(resolved[resolved.rindex("[") + 1:-1]).name
            f.write_bytes(asset.GetBuffer())
            return _read_file(str(f), resolved)
    return _read_file(resolved, resolved)


def _read_file(path: str, label: str) -> ImageRead:
    import OpenImageIO as oiio
    inp = oiio.ImageInput.open(path)
    if inp is None:
        return ImageRead(label, [], oiio_error("unreadable"))
    parts = []
    try:
        k = 0
        while inp.seek_subimage(k, 0):
            spec = inp.spec()
            px = inp.read_image(oiio.FLOAT)
            if px is None:
                return ImageRead(label, parts, f"part {k}: {oiio_error('cannot read the pixels')}")
            px = np.asarray(px, np.float32).reshape(spec.height, spec.width, spec.nchannels)
            parts.append((spec.getattribute("name") or "", list(spec.channelnames), px))
            k += 1
    finally:
        inp.close()
    err = oiio_error("")
    if err and not parts:
        return ImageRead(label, [], err)
    return ImageRead(label, parts)


def read_fur_textures(prim) -> dict:
    """A fur prim's textures: shells (L, H, W, 8), fins (H, W, 7), albedo (H, W, 4), float32,
    picture order, channels in the contract's order. InputError where one cannot be read."""
    out = {}
    for name, want in furapi.CHANNELS.items():
        path = furapi.texture_path(prim, name)
        if not path:
            raise InputError(str(prim.GetPath()), f"{name} does not name a texture that resolves")
        out[name] = read_image(path).require().channels(want)
    return {"shells": out[furapi.SHELL_TEXTURE], "fins": out[furapi.FIN_TEXTURE][0],
            "albedo": out[furapi.ALBEDO_TEXTURE][0]}
