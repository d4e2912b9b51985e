"""Shader sources: one body per program (shaders/NAME.glsl, VERTEX/FRAGMENT sections) and a
header per target, so the desktop renderer and the browser viewer compile the very same code.

    gl330 : moderngl on OpenGL 3.3 core (half-float textures read as stored)
    es300 : WebGL2, GLSL ES 3.00 (precision qualifiers; 8-bit textures decoded by the header)

`#include "file"` lines are replaced by the file's text here (one level: common.glsl), the
same way for both targets.
"""
from __future__ import annotations

import re
from importlib import resources

TARGETS = {"gl330": "target_gl330.glsl", "es300": "target_es300.glsl"}
_INCLUDE = re.compile(r'^[ \t]*#include[ \t]+"([^"]+)"[ \t]*$', re.M)


def shader_source(name: str) -> str:
    """The text of one file of furpipe.shaders."""
    return resources.files("furpipe.shaders").joinpath(name).read_text()


def program_body(name: str) -> str:
    """A program's shared body with its includes resolved (no #version, no stage define)."""
    return _INCLUDE.sub(lambda m: shader_source(m.group(1)).rstrip("\n"), shader_source(name))


def program_sources(name: str, target: str = "gl330") -> tuple[str, str]:
    """(vertex, fragment) sources of one program file for a target (see TARGETS)."""
    if target not in TARGETS:
        raise ValueError(f"shader target must be one of {sorted(TARGETS)}, got {target!r}")
    version, _, header = shader_source(TARGETS[target]).partition("\n")
    body = program_body(name)
    return tuple(f"{version}\n#define {stage}\n{header}{body}" for stage in ("VERTEX_SHADER", "FRAGMENT_SHADER"))
