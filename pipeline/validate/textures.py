"""Reading an asset's textures for validation: through Ar, so usdz members work too."""
from __future__ import annotations

import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class TextureRead:
    """What one texture file holds: parts (list of (name, channel names, pixels or None)) or an error."""

    path: str
    parts: list
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


class TextureCache:
    """Read each resolved texture once per validation run (several rules look at the same file)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._data: dict[str, TextureRead] = {}

    def clear(self) -> None:
        with self._lock:
            self._data.clear()

    def get(self, resolved: str) -> TextureRead:
        with self._lock:
            if resolved not in self._data:
                self._data[resolved] = _read(resolved)
            return self._data[resolved]


def _bytes(resolved: str) -> bytes | None:
    from pxr import Ar
    asset = Ar.GetResolver().OpenAsset(Ar.ResolvedPath(resolved))
    return asset.GetBuffer() if asset else None


def _read(resolved: str) -> TextureRead:
    import OpenImageIO as oiio
    if "[" in resolved and resolved.endswith("]"):          # a member of a usdz package
        data = _bytes(resolved)
        if data is None:
            return TextureRead(resolved, [], "cannot open the packaged file")
        with tempfile.TemporaryDirectory() as tmp:
            f = Path(tmp) / Path(resolved[resolved.rindex("[") + 1:-1]).name
            f.write_bytes(data)
            return _read_file(str(f), resolved, oiio)
    return _read_file(resolved, resolved, oiio)


def _read_file(path: str, label: str, oiio) -> TextureRead:
    from ..errors import oiio_error
    inp = oiio.ImageInput.open(path)
    if inp is None:
        return TextureRead(label, [], oiio_error("unreadable"))
    parts = []
    try:
        k = 0
        while inp.seek_subimage(k, 0):
            spec = inp.spec()
            px = inp.read_image(oiio.FLOAT)
            if px is None:
                return TextureRead(label, parts, f"part {k}: {oiio_error('cannot read the pixels')}")
            px = np.asarray(px, np.float32).reshape(spec.height, spec.width, spec.nchannels)
            parts.append((spec.getattribute("name") or "", list(spec.channelnames), px))
            k += 1
    finally:
        inp.close()
    err = oiio_error("")
    if err and not parts:
        return TextureRead(label, [], err)
    return TextureRead(label, parts)
