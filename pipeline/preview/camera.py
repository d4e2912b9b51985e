"""Cameras: automatic framing, orbit, and camera-relative matrices (column-vector convention)."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..mesh.vectors import unit


@dataclass(frozen=True)
class Camera:
    """A perspective camera; positions float64, in world units."""

    eye: np.ndarray
    target: np.ndarray
    up: np.ndarray
    fov_y: float = 30.0      # degrees
    near: float = 0.01
    far: float = 100.0

    def basis(self):
        f = unit(self.target - self.eye)
        r = unit(np.cross(f, self.up))
        if np.linalg.norm(r) < 1e-12:
            r = unit(np.cross(f, np.array([1.0, 0, 0])))
        u = np.cross(r, f)
        return r, u, f

    def view_rotation(self) -> np.ndarray:
        """(4, 4) view matrix of a camera at the origin: world is shifted by -eye first."""
        r, u, f = self.basis()
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = r, u, -f
        return m

    def projection(self, aspect: float) -> np.ndarray:
        t = 1.0 / np.tan(np.radians(self.fov_y) / 2)
        n, fa = self.near, self.far
        m = np.zeros((4, 4))
        m[0, 0], m[1, 1] = t / aspect, t
        m[2, 2] = (fa + n) / (n - fa)
        m[2, 3] = 2 * fa * n / (n - fa)
        m[3, 2] = -1.0
        return m

    def pixel_size(self, distance: float, height_px: float) -> float:
        """World size of one pixel of an image height_px tall, on a plane `distance` in front of
        the camera (the LOD measures, the strand reference and the close-up framing use it;
        viewer.js mirrors it as pixelSize)."""
        return 2.0 * distance * np.tan(np.radians(self.fov_y) / 2) / height_px

    def orbit(self, d_azimuth: float, d_elevation: float = 0.0) -> "Camera":
        """Rotate the eye about the target (degrees), around the up axis then the right axis."""
        off = self.eye - self.target
        up = unit(self.up)
        a = np.radians(d_azimuth)
        off = (off * np.cos(a) + np.cross(up, off) * np.sin(a) + up * np.dot(up, off) * (1 - np.cos(a)))
        r = unit(np.cross(off, up))
        e = np.radians(d_elevation)
        new = off * np.cos(e) + np.cross(r, off) * np.sin(e) + r * np.dot(r, off) * (1 - np.cos(e))
        if abs(np.dot(unit(new), up)) < 0.995:       # stop short of the poles
            off = new
        return replace(self, eye=self.target + off)

    def dolly(self, factor: float) -> "Camera":
        return replace(self, eye=self.target + (self.eye - self.target) * factor)


def frame_bounds(lo: np.ndarray, hi: np.ndarray, up_axis: str = "Y", azimuth: float = 35.0,
                 elevation: float = 15.0, fov_y: float = 30.0, margin: float = 1.15, distance: float = 1.0,
                 target: np.ndarray | None = None) -> Camera:
    """A camera that sees the whole box [lo, hi] from the given angles.

    distance : a multiple of that framing distance (0.5 comes twice as near); target : the point
    looked at (default: the box's centre). The clipping planes follow the camera's real distance,
    so a close-up is not cut by the near plane.
    """
    centre = (lo + hi) / 2 if target is None else np.asarray(target, np.float64)
    radius = max(np.linalg.norm(hi - lo) / 2, 1e-9) * margin
    dist = radius / np.sin(np.radians(min(max(fov_y, 1.0), 170.0)) / 2) * distance
    up = np.array([0, 0, 1.0]) if up_axis == "Z" else np.array([0, 1.0, 0])
    front = np.array([0, -1.0, 0]) if up_axis == "Z" else np.array([0, 0, 1.0])
    far = dist + 2.5 * radius + np.linalg.norm(centre - (lo + hi) / 2)
    cam = Camera(centre + front * dist, centre, up, fov_y, near=dist * 0.05, far=far)
    return cam.orbit(azimuth, elevation)
