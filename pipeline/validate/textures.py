"""The validation run's texture cache: each resolved texture is read once (furpipe.asset's
reader, through Ar, errors as data), however many rules look at it."""
from __future__ import annotations

import os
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
        """The image read once per run; keyed by the file's size and time as well, since a
        checker that loads furpipe's rules as a plugin never clears the cache between assets."""
        try:
            st = os.stat(resolved.split("[")[0])
            key = (resolved, st.st_mtime_ns, st.st_size)
        except OSError:
            key = (resolved, None, None)
        with self._lock:
            if key not in self._data:
                self._data[key] = read_image(resolved)
            return self._data[key]
