"""`furpipe convert`'s options: one typed object, one parser of name -> value mappings (the
CLI's options and batch manifests' rows both go through it), and one check of every value
before any input is read.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from ..errors import InputError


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


def _int(v, what: str) -> int:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise InputError(None, f"{what} must be a whole number, got {v!r}") from None
    if not (np.isfinite(f) and f == int(f)):
        raise InputError(None, f"{what} must be a whole number, got {v!r}")
    return int(f)


def _float(v, what: str) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        raise InputError(None, f"{what} must be a number, got {v!r}") from None


def path_list(v, what: str = "") -> tuple:
    """One path or a sequence of paths as a tuple of str."""
    return tuple(str(p) for p in ([v] if isinstance(v, (str, Path)) else v))


def _str(v, what: str) -> str:
    return str(v)


def _option(help: str, parse=_str, kind: str = "value", default=None, factory=None):
    """A ConvertOptions field, declared once: its help, its parser of strings (the command
    line, CSV manifests) and its kind on the command line (value, flag, path, paths, list,
    triple). Its name is its CLI option (`--tile-size` for tile_size) and its manifest key."""
    meta = {"help": help, "parse": parse, "kind": kind}
    if factory is not None:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class ConvertOptions:
    """Everything `furpipe convert` takes besides the input and the output folder. Each field is
    one option: the CLI's `--name-with-dashes`, a manifest's `name_with_underscores`."""

    name: str | None = _option("asset name (default: the input's file name)")
    preset: str = _option("fur preset (furpipe furtex --list)", default="default")
    set: dict = _option("hair parameter override key=value", key_values, "list", factory=dict)
    presets: tuple = _option("extra TOML preset file", path_list, "paths", default=())
    tile_size: float | None = _option("world size of one fur tile (stage units; default 1/20 of the diagonal)",
                                      _float)
    fur_length: float | None = _option("fur length in stage units (default: the preset's height x tile size)",
                                       _float)
    clean: bool = _option("the cleaning stage (--no-clean skips it)", _bool, "flag", default=True)
    xatlas: bool = _option("unwrap with xatlas even if the input st is valid", _bool, "flag",
                           default=False)
    albedo_colorspace: str | None = _option("the albedo's colour space (default: sRGB for 8-bit, linear for EXR)")
    working_colorspace: str = _option("scene-linear space of the asset", default="acescg")
    density_map: str | None = _option("greyscale image: hair density, becomes albedo A", kind="path")
    fur_color: tuple | None = _option("constant fur colour 'r g b' (sRGB 0..1) when there is no albedo",
                                      three, "triple")
    up_axis: str | None = _option("Y or Z (default: from the input)")
    meters_per_unit: float | None = _option("default: from the input", _float)
    usdz: bool = _option("also package NAME.usdz", _bool, "flag", default=False)
    prims: str | None = _option("USD input: regex on prim paths to give fur")
    drop_bald_fins: bool = _option("drop fins whose both ends have density 0", _bool, "flag",
                                   default=False)
    # fur attributes; None: the schema's fallback (furpipe.furapi), which the asset then omits
    density: float | None = _option("global density multiplier (default: the schema's fallback, 1)",
                                    _float)
    specular_exponent: float | None = _option("strand lighting's specular exponent (default: the schema's "
                                              "fallback, 40)", _float)
    gravity: tuple | None = _option("gravity 'x y z' (world; length = bend at the tip, radians)",
                                    three, "triple")
    wind: tuple | None = _option("wind 'x y z' (world; like gravity)", three, "triple")
    gustiness: float | None = _option("wind gustiness, 0..1 (default 0: steady)", _float)
    wind_frequency: float | None = _option("wind gusts per second (default 1)", _float)
    stiffness_map: str | None = _option("greyscale image over st: 1 = stiff hair", kind="path")
    animation: bool = _option("carry skinned/deforming animation as time samples (--no-animation drops it)",
                              _bool, "flag", default=True)
    fur_coords: str = _option("auto: the fur's own even charts (primvars:fur:st) unless st is already even; "
                              "st: the fur on the albedo st (v1 assets)", default="auto")
    texture_root: str | None = _option("read the textures the input names only from inside this folder", kind="path")
    # grooming (furpipe.convert.groom): one comb source at most, and a length map
    comb: tuple | None = _option("comb: hairs lean along this world direction 'x y z' (its tangent part)",
                                 three, "triple")
    comb_map: str | None = _option("comb: a tangent-space flow map over albedo st (R along s, G along t, 0.5 none)",
                                   kind="path")
    comb_guides: str | None = _option("comb: guide strokes (JSON point + direction, or USD BasisCurves) spread "
                                      "smoothly", kind="path")
    comb_strength: float = _option("the comb's lean at the tip, radians (0..1.5)", _float,
                                   default=0.6)
    length_map: str | None = _option("greyscale over albedo st: fur length scale 0 (bald) .. 1", kind="path")
    # viewers without FurAPI (usdview, Blender, review tools): alpha-cutout shells (convert.fallback)
    fallback_shells: int = _option("shell meshes any USD viewer draws, in the furFallback variant set (0: none)",
                                   _int, default=8)      # docs/benchmarks/fallback.md
    # levels of detail (convert.lod): coarser face sets over the same points, each with its fins
    lod_levels: int = _option("levels of detail written: coarser face sets over the same points (0: none)",
                              _int, default=2)       # docs/benchmarks/lod.md

    def fur_values(self) -> dict:
        """The FurParams fields these options set (those left None take the schema's fallback)."""
        v = {"density": self.density, "specular_exponent": self.specular_exponent, "gravity": self.gravity,
             "wind": self.wind, "wind_gustiness": self.gustiness, "wind_frequency": self.wind_frequency}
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
        if not 0 <= self.lod_levels <= 2:
            raise InputError(None, f"--lod-levels must be in 0..2, got {self.lod_levels}")
        if not 0 <= self.fallback_shells <= 64:
            raise InputError(None, f"--fallback-shells must be in 0..64, got {self.fallback_shells}")
        if self.meters_per_unit is not None:
            require_positive("--meters-per-unit", self.meters_per_unit)
        if self.fur_coords not in ("auto", "st"):
            raise InputError(None, f"--fur-coords must be auto or st, got {self.fur_coords!r}")
        if self.up_axis is not None and self.up_axis.upper() not in ("Y", "Z"):
            raise InputError(None, f"--up-axis must be Y or Z, got {self.up_axis}")
        bad = check_motion_values(self.gravity, self.wind, self.gustiness, self.wind_frequency)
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
        preset(self.preset, dict(self.set), [Path(p) for p in self.presets])
        cfg = config()
        for name in (self.albedo_colorspace, self.working_colorspace):
            if name is not None:
                resolve_space(cfg, name)
        return self


# the options a manifest row or the command line may give: ConvertOptions' fields, by name
OPTIONS = {f.name: f for f in fields(ConvertOptions)}
# those that name files: a manifest's are relative to its folder
PATH_OPTIONS = tuple(n for n, f in OPTIONS.items() if f.metadata["kind"] in ("path", "paths"))


def flag(name: str) -> str:
    """The command-line spelling of an option: --tile-size for tile_size."""
    return "--" + name.replace("_", "-")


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
        kw[key] = OPTIONS[key].metadata["parse"](v, flag(key))
    return ConvertOptions(**kw)


def check_texture_root(path: str, root: str | Path) -> None:
    """InputError naming `path` where a texture the input names lies outside `root` (a usdz
    member is judged by its package)."""
    p = Path(str(path).split("[")[0]).resolve()
    r = Path(root).resolve()
    if p != r and r not in p.parents:
        raise InputError(path, f"the input names a texture outside --texture-root {root}; furpipe reads textures "
                               "only from inside it (move the texture, or widen the root)")
