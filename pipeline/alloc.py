"""The process's allocator, set for a batch tool: big numpy temporaries reused, not returned.

glibc serves a block over its mmap threshold (128 KiB at first, rising with what is freed, to at
most 32 MiB) from a fresh mmap and unmaps it on free, so each of a convert's many million-row
temporaries is faulted in and zeroed again. The threshold at its ceiling and a trim threshold
far above it keep blocks up to 32 MiB in the heap for the next. Larger ones (a file's byte
masks) still come and go by mmap: taking those into the heap too (M_MMAP_MAX 0) was faster
again, but raised the 1.31M-face blob's peak by a quarter (docs/benchmarks/furcoords.md).
"""
from __future__ import annotations

import ctypes
import os

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3      # glibc's mallopt parameters
MMAP_THRESHOLD = 32 << 20                        # glibc's ceiling for it on 64-bit machines
TRIM_THRESHOLD = 2**31 - 1                       # mallopt's largest (an int): 2 GiB


def _glibc():
    """The C library where it is glibc (its mallopt and malloc_trim), else None."""
    try:
        if not os.confstr("CS_GNU_LIBC_VERSION").startswith("glibc"):
            return None
    except (ValueError, OSError, AttributeError):       # no such name: not glibc
        return None
    try:
        return ctypes.CDLL(None)
    except OSError:
        return None


def tune_allocator() -> bool:
    """Set glibc's thresholds for this process (the command line and each batch task's process
    call it once, first). Returns whether they were set: False where the C library is not glibc,
    which is left as it is."""
    libc = _glibc()
    mallopt = getattr(libc, "mallopt", None)
    if mallopt is None:
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    # set, neither moves any more as blocks are freed (glibc raises both on its own otherwise)
    return bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD)) and bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD))


def release_free() -> bool:
    """Give the free blocks of every arena back to the system (glibc's malloc_trim(0)); False
    where the C library is not glibc. For after a burst of work in a second thread: glibc gives
    that thread an arena of its own, and what it frees there stays resident for that arena's
    next blocks alone, beside the blocks the main thread keeps (the OBJ reader's v records left a
    1M-face convert 46 MiB higher at its peak; after this, the same peak)."""
    trim = getattr(_glibc(), "malloc_trim", None)
    if trim is None:
        return False
    trim.argtypes, trim.restype = [ctypes.c_size_t], ctypes.c_int
    trim(0)
    return True
