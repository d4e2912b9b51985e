"""Fur texture synthesis: stochastic hairs into shell layers and the fin texture.

    from furpipe.furtex import preset, synthesize
    tex = synthesize(preset("curly", {"seed": 7}))
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fill import DEFAULT_FILL_RADIUS, fill_holes, mip_chain
from .hairs import Hairs, generate
from .params import HairParams, load_presets, preset
from .raster import FIN_CHANNELS, SHELL_CHANNELS, fin_texture, shell_layers

__all__ = ["FurTextures", "HairParams", "synthesize", "preset", "load_presets", "SHELL_CHANNELS",
           "FIN_CHANNELS", "mip_chain"]


@dataclass(frozen=True)
class FurTextures:
    """shells (L, R, R, 8) and fins (Hf, Wf, 7) float32, hole-filled; raw_* before filling."""

    params: HairParams
    hairs: Hairs
    shells: np.ndarray
    fins: np.ndarray
    raw_shells: np.ndarray
    raw_fins: np.ndarray


def synthesize(params: HairParams, fill_radius: int = DEFAULT_FILL_RADIUS) -> FurTextures:
    """Generate the hairs, rasterize shells and fins, fill their holes. Deterministic in params."""
    h = generate(params)
    raw_s = shell_layers(h)
    raw_f = fin_texture(h)
    return FurTextures(params, h, fill_holes(raw_s, SHELL_CHANNELS, fill_radius),
                       fill_holes(raw_f, FIN_CHANNELS, fill_radius), raw_s, raw_f)
