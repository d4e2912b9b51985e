"""The validation run's texture cache: each resolved texture is read once (furpipe.asset's
reader, through Ar, errors as data), however many rules look at it."""
from __future__ import annotations

import threading

from ..asset import ImageRead, read_image


class TextureCache:
    """Read each resolved texture once per validation run (several rules look at the same file)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._data: dict[str, ImageRead] = {}

    def clear(self) -> None:
        with self._lock:
            self._data.clear()

    def get(self, resolved: str) -> ImageRead:
        with self._lock:
            if resolved not in self._data:
                self._data[resolved] = read_image(resolved)
            return self._data[resolved]
