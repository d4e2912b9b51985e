"""Shader sources: one body per program (shaders/NAME.glsl, VERTEX/FRAGMENT sections) and a
header per target, so the desktop renderer and the browser viewer compile the very same code.

    gl330 : moderngl on OpenGL 3.3 core (half-float textures read as stored)
    es300 : WebGL2, GLSL ES 3.00 (precision qualifiers; 8-bit textures decoded by the header)

`#include "file"` lines are replaced by the file's text here (one level: common.glsl), the
same way for both targets.

Features: each program is compiled with a `#define` for each thing the asset uses (FEATURES);
without one, its code is not compiled and its inputs are dropped: an asset with a uniform albedo
fetches no albedo and no colour-sourcing offsets, one with no comb, gravity or wind bends
nothing. ALL gives the general programs (every feature on), which draw any asset.

Values: a feature may also fix one of the asset's numbers in the program ("NAME=value", see
VALUES), as a specialization constant would; the general programs read the uniform instead.
"""
from __future__ import annotations

import re
from importlib import resources

TARGETS = {"gl330": "target_gl330.glsl", "es300": "target_es300.glsl"}
FEATURES = {
    "FUR_ALBEDO_MAP": "the albedo varies (else the constant u_albedo_value: no albedo fetch)",
    "FUR_THINNING": "density thinning can remove hairs (albedo alpha x fur:density < 1 somewhere)",
    "FUR_ST_JACOBIAN": "fur:st differs from st (colour sourcing maps offsets through d(st)/d(fur:st))",
    "FUR_BEND": "hairs bend: a comb, gravity or wind",
    "FUR_LENGTH_SCALE": "primvars:fur:lengthScale shortens fur somewhere",
}
# fixed in the program where the asset's value allows ("NAME=value"); the general programs never
SPEC_EXPONENT = "FUR_SPEC_EXPONENT"
VALUES = {SPEC_EXPONENT: "fur:specularExponent, a whole number from 1 to 255: the specular power by squaring "
                         "(6 products for 40) in place of pow's log and exp"}
MAX_SPEC_EXPONENT = 255          # (8 bits: common.glsl's spec_power)
ALL = frozenset(FEATURES)
_INCLUDE = re.compile(r'^[ \t]*#include[ \t]+"([^"]+)"[ \t]*$', re.M)


def shader_source(name: str) -> str:
    """The text of one file of furpipe.shaders."""
    return resources.files("furpipe.shaders").joinpath(name).read_text()


def program_body(name: str) -> str:
    """A program's shared body with its includes resolved (no #version, no stage define)."""
    return _INCLUDE.sub(lambda m: shader_source(m.group(1)).rstrip("\n"), shader_source(name))


def program_sources(name: str, target: str = "gl330", features: frozenset = ALL) -> tuple[str, str]:
    """(vertex, fragment) sources of one program file for a target (see TARGETS), with the
    features (see FEATURES, and VALUES as "NAME=value") the asset uses defined."""
    if target not in TARGETS:
        raise ValueError(f"shader target must be one of {sorted(TARGETS)}, got {target!r}")
    unknown = [f for f in features if f not in FEATURES and _value(f) is None]
    if unknown:
        raise ValueError(f"unknown shader features {sorted(unknown)} (known: {sorted(FEATURES)}, "
                         f"and {sorted(VALUES)} as NAME=value)")
    version, _, header = shader_source(TARGETS[target]).partition("\n")
    body = program_body(name)
    defines = "".join(f"#define {f.replace('=', ' ')}\n" for f in sorted(features))
    return tuple(f"{version}\n#define {stage}\n{defines}{header}{body}" for stage in ("VERTEX_SHADER", "FRAGMENT_SHADER"))


def program_key(name: str, features: frozenset) -> str:
    """One name per program and feature set: 'shell' with every feature, else 'shell+A+B'."""
    return name if frozenset(features) == ALL else "+".join([name, *sorted(features)])


def spec_exponent_feature(exponent: float) -> str | None:
    """The feature that fixes a specular exponent in the program ("FUR_SPEC_EXPONENT=40"), where
    it is a whole number from 1 to MAX_SPEC_EXPONENT; else None (the uniform and pow)."""
    e = float(exponent)
    return f"{SPEC_EXPONENT}={int(e)}" if e.is_integer() and 1 <= e <= MAX_SPEC_EXPONENT else None


def _value(feature: str) -> int | None:
    """A value feature's number ("NAME=value", NAME in VALUES, in its range), else None."""
    name, eq, value = feature.partition("=")
    if not eq or name not in VALUES or not value.isdigit():
        return None
    return int(value) if spec_exponent_feature(int(value)) == feature else None
