"""`furpipe convert`'s options: one typed object, one parser of name -> value mappings (the
CLI's options and batch manifests' rows both go through it), and one check of every value
before any input is read.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class ConvertOptions:
    """Everything `furpipe convert` takes besides the input and the output folder."""

    name: str | None = None                 # asset name (default: the input's stem)
    preset: str = "default"
    overrides: dict = field(default_factory=dict)
    preset_files: tuple = ()
    tile_size: float | None = None          # stage units; default: 1/20 of the diagonal
    fur_length: float | None = None         # stage units; default: preset height x tile size
    clean: bool = True
    force_xatlas: bool = False
    colour_space: str | None = None         # of the input albedo
    target_space: str = "acescg"
    density_map: str | None = None
    fur_color: tuple | None = None
    up_axis: str | None = None
    meters_per_unit: float | None = None
    usdz: bool = False
    prims: str | None = None
    drop_bald_fins: bool = False
    # fur attributes; None: the schema's fallback (furpipe.furapi), which the asset then omits
    density: float | None = None
    specular_exponent: float | None = None
    gravity: tuple | None = None            # motion (schemas/README.md): world-space bends, radians
    wind: tuple | None = None
    wind_gustiness: float | None = None
    wind_frequency: float | None = None
    stiffness_map: str | None = None        # greyscale image: 1 = stiff (sampled at each point's st)
    animation: bool = True                  # carry skinned/deforming animation as time samples
    fur_coords: str = "auto"                # "auto": the fur's own charts unless st is even; "st": v1
    texture_root: str | None = None         # textures the input names must lie inside this folder
    # grooming (furpipe.convert.groom): one comb source at most, and a length map
    comb: tuple | None = None               # a world direction: hairs lean along its tangent part
    comb_map: str | None = None             # a tangent-space flow map over albedo st (RG)
    comb_guides: str | None = None          # guide strokes (JSON or USD BasisCurves)
    comb_strength: float = 0.6              # the lean at the tip, radians (guides may set their own)
    length_map: str | None = None           # greyscale over albedo st: primvars:fur:lengthScale

    def fur_values(self) -> dict:
        """The FurParams fields these options set (those left None take the schema's fallback)."""
        v = {"density": self.density, "specular_exponent": self.specular_exponent, "gravity": self.gravity,
             "wind": self.wind, "wind_gustiness": self.wind_gustiness, "wind_frequency": self.wind_frequency}
        return {k: (tuple(x) if k in ("gravity", "wind") else x) for k, x in v.items() if x is not None}

    def check(self) -> "ConvertOptions":
        """Raise InputError for the first bad value, before any input is read; returns self."""
        from ..colour import config, resolve_space
        from ..furtex import preset
        from ..motion import check_motion_values
        if self.density is not None:
            require_positive("--density", self.density, allow_zero=True)
        if self.specular_exponent is not None:
            require_positive("--specular-exponent", self.specular_exponent)
        if self.fur_length is not None:
            require_positive("--fur-length", self.fur_length)
        if self.tile_size is not None:
            require_positive("--tile-size", self.tile_size)
        if self.meters_per_unit is not None:
            require_positive("--meters-per-unit", self.meters_per_unit)
        if self.fur_coords not in ("auto", "st"):
            raise InputError(None, f"--fur-coords must be auto or st, got {self.fur_coords!r}")
        if self.up_axis is not None and self.up_axis.upper() not in ("Y", "Z"):
            raise InputError(None, f"--up-axis must be Y or Z, got {self.up_axis}")
        bad = check_motion_values(self.gravity, self.wind, self.wind_gustiness, self.wind_frequency)
        if bad:
            raise InputError(None, "; ".join(bad))
        if self.fur_color is not None and not (len(self.fur_color) == 3 and np.isfinite(self.fur_color).all()):
            raise InputError(None, f"--fur-color needs three finite numbers, got {self.fur_color}")
        from ..motion import MAX_BEND
        sources = [f for f, v in (("--comb", self.comb), ("--comb-map", self.comb_map),
                                  ("--comb-guides", self.comb_guides)) if v is not None]
        if len(sources) > 1:
            raise InputError(None, f"give one comb source, not {' and '.join(sources)}")
        if not (np.isfinite(self.comb_strength) and 0 <= self.comb_strength <= MAX_BEND):
            raise InputError(None, f"--comb-strength must be in 0..{MAX_BEND} radians, got {self.comb_strength}")
        if self.comb is not None and not (len(self.comb) == 3 and np.isfinite(self.comb).all()
                                          and np.linalg.norm(self.comb) > 0):
            raise InputError(None, f"--comb needs a non-zero direction of three finite numbers, got {self.comb}")
        if self.texture_root is not None and not Path(self.texture_root).is_dir():
            raise InputError(self.texture_root, "--texture-root: no such folder")
        for flag, path in (("--density-map", self.density_map), ("--stiffness-map", self.stiffness_map),
                           ("--comb-map", self.comb_map), ("--comb-guides", self.comb_guides),
                           ("--length-map", self.length_map)):
            if path is not None and not Path(path).is_file():
                raise InputError(path, f"{flag}: no such file")
        preset(self.preset, dict(self.overrides), [Path(p) for p in self.preset_files])
        cfg = config()
        for name in (self.colour_space, self.target_space):
            if name is not None:
                resolve_space(cfg, name)
        return self


def require_positive(what: str, value, allow_zero: bool = False) -> float:
    """value as a float if finite and > 0 (>= 0 with allow_zero), else InputError naming `what`.
    The one rule for every length, scale and count-like option."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(None, f"{what} must be a number, got {value!r}") from None
    if not (np.isfinite(v) and (v >= 0 if allow_zero else v > 0)):
        raise InputError(None, f"{what} must be a finite number {'>= 0' if allow_zero else '> 0'}, got {value}")
    return v


def three(s, what: str) -> tuple:
    """'x y z', 'x,y,z' or a sequence of three as three floats, or the option's clear error."""
    try:
        v = tuple(float(x) for x in (s.replace(",", " ").split() if isinstance(s, str) else s))
    except (TypeError, ValueError):
        raise InputError(None, f"{what} needs three numbers, got {s!r}") from None
    if len(v) != 3:
        raise InputError(None, f"{what} needs three numbers, got {s!r}")
    return v


def key_values(s, what: str = "--set") -> dict:
    """Hair overrides as a dict from a dict, a list of 'k=v' or one 'k=v;k=v' string."""
    if isinstance(s, dict):
        return {str(k): v for k, v in s.items()}
    items = s.split(";") if isinstance(s, str) else list(s)
    out = {}
    for kv in items:
        if not str(kv).strip():
            continue
        if "=" not in str(kv):
            raise InputError(None, f"{what} expects key=value, got {kv!r}")
        k, v = str(kv).split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _bool(v, what: str) -> bool:
    if isinstance(v, bool):
        return v
    t = str(v).strip().lower()
    if t in ("1", "true", "yes", "on"):
        return True
    if t in ("0", "false", "no", "off"):
        return False
    raise InputError(None, f"{what} must be true or false, got {v!r}")


def _float(v, what: str) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        raise InputError(None, f"{what} must be a number, got {v!r}") from None


def path_list(v, what: str = "") -> tuple:
    """One path or a sequence of paths as a tuple of str."""
    return tuple(str(p) for p in ([v] if isinstance(v, (str, Path)) else v))


# mapping key (the CLI's long option, '-' as '_') -> (ConvertOptions field, parser)
OPTIONS = {
    "name": ("name", lambda v, w: str(v)),
    "preset": ("preset", lambda v, w: str(v)),
    "set": ("overrides", key_values),
    "presets": ("preset_files", path_list),
    "tile_size": ("tile_size", _float),
    "fur_length": ("fur_length", _float),
    "clean": ("clean", _bool),
    "xatlas": ("force_xatlas", _bool),
    "albedo_colorspace": ("colour_space", lambda v, w: str(v)),
    "working_colorspace": ("target_space", lambda v, w: str(v)),
    "density_map": ("density_map", lambda v, w: str(v)),
    "fur_color": ("fur_color", three),
    "density": ("density", _float),
    "specular_exponent": ("specular_exponent", _float),
    "up_axis": ("up_axis", lambda v, w: str(v)),
    "meters_per_unit": ("meters_per_unit", _float),
    "usdz": ("usdz", _bool),
    "prims": ("prims", lambda v, w: str(v)),
    "drop_bald_fins": ("drop_bald_fins", _bool),
    "gravity": ("gravity", three),
    "wind": ("wind", three),
    "gustiness": ("wind_gustiness", _float),
    "wind_frequency": ("wind_frequency", _float),
    "stiffness_map": ("stiffness_map", lambda v, w: str(v)),
    "animation": ("animation", _bool),
    "fur_coords": ("fur_coords", lambda v, w: str(v)),
    "texture_root": ("texture_root", lambda v, w: str(v)),
    "comb": ("comb", three),
    "comb_map": ("comb_map", lambda v, w: str(v)),
    "comb_guides": ("comb_guides", lambda v, w: str(v)),
    "comb_strength": ("comb_strength", _float),
    "length_map": ("length_map", lambda v, w: str(v)),
}
PATH_OPTIONS = ("density_map", "stiffness_map", "presets", "texture_root", "comb_map", "comb_guides", "length_map")   # relative to a manifest's folder
assert {f for f, _ in OPTIONS.values()} <= {f.name for f in fields(ConvertOptions)}


def options_from_mapping(values: dict, where=None) -> ConvertOptions:
    """ConvertOptions from {option: value}; values may be strings (CSV, the command line).
    None or '' means "not given". InputError (naming `where`, e.g. a manifest row) for an
    unknown option or a value that does not parse."""
    kw = {}
    for key, v in values.items():
        if v is None or (isinstance(v, str) and v == ""):
            continue
        if key not in OPTIONS:
            raise InputError(where, f"unknown option '{key}' (known: {', '.join(sorted(OPTIONS))})")
        f, parse = OPTIONS[key]
        kw[f] = parse(v, "--" + key.replace("_", "-"))
    return ConvertOptions(**kw)


def check_texture_root(path: str, root: str | Path) -> None:
    """InputError naming `path` where a texture the input names lies outside `root` (a usdz
    member is judged by its package)."""
    p = Path(str(path).split("[")[0]).resolve()
    r = Path(root).resolve()
    if p != r and r not in p.parents:
        raise InputError(path, f"the input names a texture outside --texture-root {root}; furpipe reads textures "
                               "only from inside it (move the texture, or widen the root)")
