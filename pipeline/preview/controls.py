"""The viewers' controls, one set for both: `furpipe view`'s window calls these functions, and
the browser viewer (view --web) gets the same constants in asset.js and mirrors the functions in
viewer.js, so a drag, a wheel notch or a key does the same in each (tests check both)."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .camera import Camera


@dataclass(frozen=True)
class Controls:
    orbit_deg_per_px: float = 0.4      # drag: grab the model (right turns it right, down tips its top to you)
    zoom_per_notch: float = 0.9        # a wheel notch away from you brings the camera this much nearer
    page_pixels_per_notch: float = 100.0  # a browser wheel event's deltaY per notch (Chromium, Firefox)
    min_zoom: float = 1e-3             # the camera's distance stays within these multiples of the first
    max_zoom: float = 100.0            # view's (never onto the target); the clipping planes follow it
    length_step: float = 1.15          # Up/Down multiply or divide the fur length by this


CONTROLS = Controls()


def drag(camera: Camera, dx: float, dy: float, c: Controls = CONTROLS) -> Camera:
    """The camera after the pointer moved (dx, dy) pixels (y down, as screens count) while held."""
    return camera.orbit(-dx * c.orbit_deg_per_px, dy * c.orbit_deg_per_px)


def zoom(camera: Camera, first: Camera, notches: float, c: Controls = CONTROLS) -> Camera:
    """The camera after `notches` wheel notches away from the user (negative: towards), its
    distance clamped to [min_zoom, max_zoom] x the first view's and its clipping planes moved."""
    off = camera.eye - camera.target
    d = float(np.linalg.norm(off))
    d0 = max(float(np.linalg.norm(first.eye - first.target)), 1e-300)
    want = float(np.clip(d * c.zoom_per_notch ** notches, c.min_zoom * d0, c.max_zoom * d0))
    unit = off / d if d > 1e-300 else first.eye - first.target
    return replace(camera, eye=camera.target + unit * (want / max(float(np.linalg.norm(unit)), 1e-300)),
                   near=first.near * want / d0, far=first.far + (want - d0))


def step_length(length: float, steps: int, c: Controls = CONTROLS) -> float:
    """The fur length after `steps` presses of Up (negative: Down)."""
    return length * c.length_step ** steps
