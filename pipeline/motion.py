"""Fur motion on the CPU: the mirror of the vertex shaders' fur_offset (shaders/common.glsl).

Tests check the shader against this, and this against the physics it claims: a point at height
h stays h * length along an arc from its root (no stretching), so it never moves farther than
the fur length from the root; the bend grows with height.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import furapi as fa

MAX_BEND = 1.5     # radians at the tip, as in the shader


def _fallback(name):
    return field(default_factory=lambda: fa.fallback(name))


@dataclass(frozen=True)
class MotionParams:
    """FurAPI's motion attributes (world space), defaulting to the schema's fallbacks (still)."""

    gravity: tuple = _fallback(fa.GRAVITY)
    wind: tuple = _fallback(fa.WIND)
    gustiness: float = _fallback(fa.WIND_GUSTINESS)
    frequency: float = _fallback(fa.WIND_FREQUENCY)
    wind_scale: float = 1.0       # 1 / gust wavelength, per stage unit
    time: float = 0.0             # seconds

    @classmethod
    def of(cls, p: "fa.FurParams", wind_scale: float = 1.0, time: float = 0.0) -> "MotionParams":
        """The motion a prim's FurParams describe."""
        return cls(p.gravity, p.wind, p.wind_gustiness, p.wind_frequency, wind_scale, time)


def _bend(n, object_pos, stiffness, m: MotionParams, comb=None):
    phase = 2 * np.pi * (m.frequency * m.time + object_pos @ np.array([0.37, 0.71, 0.53]) * m.wind_scale)
    b = np.asarray(m.gravity, np.float64) + np.asarray(m.wind, np.float64) * (1 + m.gustiness * np.sin(phase))[:, None]
    b = b * np.clip(1 - stiffness, 0, 1)[:, None]
    if comb is not None:
        b = b + np.asarray(comb, np.float64)
    bp = b - n * np.einsum("ij,ij->i", b, n)[:, None]
    lb = np.linalg.norm(bp, axis=1)
    k = np.minimum(lb, MAX_BEND)
    t = np.divide(bp, lb[:, None], out=np.zeros_like(bp), where=lb[:, None] > 1e-8)
    return k, t


def fur_offset(n, h, length, object_pos, stiffness, m: MotionParams, comb=None, length_scale=None) -> np.ndarray:
    """(k, 3) offsets from roots to the points at heights h on their hairs.

    n : (k, 3) unit normals; h : (k,) heights 0..1; length : fur length;
    object_pos : (k, 3) root positions in object space; stiffness : (k,) 0..1;
    comb : (k, 3) world-space groomed lean (radians), added after stiffness (a stiff hair keeps
    its groom); length_scale : (k,) 0..1, the local share of the fur length.
    """
    n = np.asarray(n, np.float64)
    h = np.broadcast_to(np.asarray(h, np.float64), (len(n),))
    k, t = _bend(n, np.asarray(object_pos, np.float64), np.broadcast_to(np.asarray(stiffness, np.float64), (len(n),)),
                 m, comb)
    kh = k * h
    small = k < 1e-3
    ks = np.where(small, 1.0, k)
    a = np.where(small, h - k * k * h ** 3 / 6, np.sin(kh) / ks)
    c = np.where(small, 0.5 * k * h * h, (1 - np.cos(kh)) / ks)
    L = length * (np.ones(len(n)) if length_scale is None else np.clip(np.asarray(length_scale, np.float64), 0, 1))
    return L[:, None] * (n * a[:, None] + t * c[:, None])


def check_motion_values(gravity, wind, gustiness, frequency, stiffness=None) -> list[str]:
    """Problems with motion parameters, as messages (the validator's MotionParams rule)."""
    out = []
    for name, v in ((fa.GRAVITY, gravity), (fa.WIND, wind)):
        if v is not None and not np.isfinite(np.asarray(v, np.float64)).all():
            out.append(f"{name} = {tuple(v)}: expected finite numbers")
    if gustiness is not None and not (np.isfinite(gustiness) and 0 <= gustiness <= 1):
        out.append(f"{fa.WIND_GUSTINESS} = {gustiness}: expected 0..1")
    if frequency is not None and not (np.isfinite(frequency) and frequency >= 0):
        out.append(f"{fa.WIND_FREQUENCY} = {frequency}: expected a finite number >= 0")
    if stiffness is not None:
        s = np.asarray(stiffness, np.float64)
        bad = ~np.isfinite(s) | (s < 0) | (s > 1)
        if bad.any():
            out.append(f"{fa.primvar_attr(fa.STIFFNESS)}: {int(bad.sum())} value(s) outside 0..1 or not finite")
    return out
