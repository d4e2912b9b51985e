"""Painted maps over the albedo's st (stiffness, length, comb): read once, sampled per point."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError


def read_map(path: str | Path, what: str) -> np.ndarray:
    """(H, W, C) float32 picture order (row 0 = top): an image OIIO reads, every pixel finite."""
    from ..colour import _read
    img, _ = _read(Path(path))
    if not np.isfinite(img).all():
        raise InputError(path, f"the {what} has NaN or Inf pixels")
    return img


def require_st(mesh, path, what: str) -> None:
    if not mesh.has_st:
        raise InputError(path, f"the {what} is painted over texture coordinates, and {mesh.source or mesh.name} "
                               "has none (give the mesh UVs, or unwrap it with --xatlas)")


def sample_at_points(mesh, img: np.ndarray) -> np.ndarray:
    """(n, C) the map at each point's st (nearest; a point on a seam takes one of its corners).

    mesh : MeshData with st; img : (H, W, C), picture order (st t = 1 is row 0)."""
    h, w = img.shape[:2]
    st = np.zeros((mesh.n_points, 2))
    st[mesh.faces.reshape(-1)] = mesh.st[mesh.st_indices.reshape(-1)]
    col = np.clip((st[:, 0] * w).astype(np.int64), 0, w - 1)
    row = np.clip(((1 - st[:, 1]) * h).astype(np.int64), 0, h - 1)
    return img[row, col]


def length_from_map(mesh, img: np.ndarray) -> np.ndarray:
    """(n,) lengthScale in [0, 1] from a greyscale map over albedo st (its first channel)."""
    return np.clip(sample_at_points(mesh, img)[:, 0], 0.0, 1.0)


def check_map(img: np.ndarray, path, what: str, channels: int) -> None:
    if img.shape[0] < 2 or img.shape[1] < 2:
        raise InputError(path, f"the {what} is {img.shape[1]}x{img.shape[0]} pixels; it needs at least 2x2")
    if img.shape[2] < channels:
        raise InputError(path, f"the {what} has {img.shape[2]} channel(s); it needs {channels} (R and G)")
