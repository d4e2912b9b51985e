"""`HairParams`: what a user customizes about their fur, and the named presets."""
from __future__ import annotations

import math
import os
import sys
from dataclasses import asdict, dataclass, fields, replace
from importlib import resources
from pathlib import Path

from ..errors import InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


@dataclass(frozen=True)
class HairParams:
    """Parameters of the stochastic hair model. Lengths are in tile widths unless stated.

    The tile is one repeat of the fur texture on the surface; heights are fractions of the fur
    length (`fur:length`), and `height` says how tall the fur is in tile widths, which sets how
    far a slant moves a hair sideways.
    """

    hairs: int = 12000            # hairs per tile
    resolution: int = 256         # shell texture width = height, pixels
    shells: int = 16              # shell layers
    fin_width: int = 256          # fin texture pixels along the edge (one tile width)
    fin_height: int = 64          # fin texture pixels from root to tip
    fin_slab: float = 0.015       # depth of the slab of hairs seen from the side in a fin (tile widths)
    height: float = 0.5           # fur length in tile widths
    length_min: float = 0.7       # shortest hair, fraction of the fur length
    length_max: float = 1.0       # longest hair, fraction of the fur length
    root_radius: float = 0.003    # hair radius at the root (tile widths)
    tip_taper: float = 0.8        # 0: cylinder; 1: radius falls to 0 at the tip
    slant: float = 0.0            # degrees from the surface normal
    slant_azimuth: float = 0.0    # degrees in the tangent plane, 0 = +s (tangent T)
    slant_spread: float = 5.0     # degrees of random deviation of slant and azimuth per hair
    curl_radius: float = 0.0      # radius of the helix a curly hair follows (tile widths)
    curl_turns: float = 0.0       # helix turns over a hair's length
    wave: float = 0.0             # amplitude of a planar wave across the slant (tile widths)
    wave_frequency: float = 0.0   # waves over a hair's length
    clumping: float = 0.0         # 0..1: how far tips are pulled to their clump's centre
    clumps: int = 40              # clump centres per tile
    seed: int = 1

    def __post_init__(self):
        errs = []
        ints = {"hairs": 1, "resolution": 4, "shells": 1, "fin_width": 4, "fin_height": 4, "clumps": 1}
        for k, lo in ints.items():
            v = getattr(self, k)
            if not isinstance(v, int) or isinstance(v, bool) or v < lo:
                errs.append(f"'{k}' must be an integer >= {lo}, got {v!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name not in ints and f.name != "seed":
                if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                    errs.append(f"'{f.name}' must be a finite number, got {v!r}")
        if errs:
            raise InputError(None, "bad hair parameters: " + "; ".join(errs))
        checks = [
            (self.shells <= 256, f"'shells' must be <= 256 (the contract's limit), got {self.shells}"),
            (0 < self.root_radius < 0.25, f"'root_radius' must be in (0, 0.25) tile widths (a hair thicker "
                                          f"than half the tile overlaps its own wrapped copy), got {self.root_radius}"),
            (0 <= self.tip_taper <= 1, f"'tip_taper' must be in [0, 1], got {self.tip_taper}"),
            (0 < self.length_min <= self.length_max <= 1,
             f"need 0 < length_min <= length_max <= 1, got {self.length_min}, {self.length_max}"),
            (self.height > 0, f"'height' must be > 0, got {self.height}"),
            (0 <= self.slant < 89, f"'slant' must be in [0, 89) degrees, got {self.slant}"),
            (self.slant_spread >= 0, f"'slant_spread' must be >= 0, got {self.slant_spread}"),
            (self.curl_radius >= 0 and self.curl_turns >= 0, "'curl_radius' and 'curl_turns' must be >= 0"),
            (self.wave >= 0 and self.wave_frequency >= 0, "'wave' and 'wave_frequency' must be >= 0"),
            (0 <= self.clumping <= 1, f"'clumping' must be in [0, 1], got {self.clumping}"),
            (0 < self.fin_slab <= 1, f"'fin_slab' must be in (0, 1] tile widths, got {self.fin_slab}"),
            (self.resolution <= 8192 and self.fin_width <= 8192 and self.fin_height <= 8192,
             "texture resolutions above 8192 are refused (raise the limit in code if you need it)"),
            (self.hairs <= 5_000_000, f"'hairs' above 5,000,000 per tile is refused, got {self.hairs}"),
        ]
        bad = [msg for ok, msg in checks if not ok]
        if bad:
            raise InputError(None, "bad hair parameters: " + "; ".join(bad))

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def area_radius(self) -> float:
        """Area-weighted mean hair radius over the length (tile widths): E[r^2] / E[r] for
        r = root_radius (1 - tip_taper s), s uniform. What a shell's opacity correction needs."""
        t = self.tip_taper
        return self.root_radius * (1.0 - t + t * t / 3.0) / max(1.0 - t / 2.0, 1e-9)

    def with_overrides(self, overrides: dict) -> "HairParams":
        names = {f.name: f.type for f in fields(self)}
        unknown = sorted(set(overrides) - set(names))
        if unknown:
            raise InputError(None, f"unknown hair parameter(s): {', '.join(unknown)} "
                                   f"(known: {', '.join(sorted(names))})")
        conv = {}
        for k, v in overrides.items():
            cur = getattr(self, k)
            if isinstance(v, str):
                try:
                    v = int(v) if isinstance(cur, int) else float(v)
                except ValueError:
                    raise InputError(None, f"hair parameter '{k}' must be a number, got {v!r}") from None
            if isinstance(cur, float) and isinstance(v, int):
                v = float(v)
            conv[k] = v
        return replace(self, **conv)


def _builtin_presets() -> dict:
    text = resources.files("furpipe.furtex").joinpath("presets.toml").read_text()
    return tomllib.loads(text)


def user_preset_files() -> list[Path]:
    """Preset files users add: $FURPIPE_PRESETS (os.pathsep-separated), then the user config."""
    out = [Path(p) for p in os.environ.get("FURPIPE_PRESETS", "").split(os.pathsep) if p]
    cfg = Path(os.environ.get("XDG_CONFIG_HOME", Path.home() / ".config")) / "furpipe" / "presets.toml"
    if cfg.is_file():
        out.append(cfg)
    return out


def load_presets(extra: list[Path] | None = None) -> dict[str, dict]:
    """All presets: built-in, then user files (later files override earlier names)."""
    presets = dict(_builtin_presets())
    for p in [*user_preset_files(), *(extra or [])]:
        try:
            data = tomllib.loads(Path(p).read_text())
        except FileNotFoundError:
            raise InputError(p, "preset file not found") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            raise InputError(p, f"not a valid TOML preset file ({e})") from None
        for name, table in data.items():
            if not isinstance(table, dict):
                raise InputError(p, f"preset '{name}' must be a table of parameters")
            presets[name] = table
    return presets


def preset(name: str, overrides: dict | None = None, extra: list[Path] | None = None) -> HairParams:
    """HairParams of a named preset with optional overrides (values may be strings)."""
    presets = load_presets(extra)
    if name not in presets:
        raise InputError(None, f"unknown preset '{name}' (known: {', '.join(sorted(presets))})")
    table = dict(presets[name])
    base = table.pop("inherits", None)
    p = preset(base, None, extra) if base else HairParams()
    p = p.with_overrides(table)
    return p.with_overrides(overrides or {})
