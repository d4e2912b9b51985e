"""Fuzz targets: every loader furpipe owns or wraps, the texture reader and the validator.

A target takes bytes and must either succeed or raise InputError (bad input, said clearly);
any other exception, a hang or a crash is a bug. Run one with
    python tests/fuzz/run.py TARGET --seconds 600
"""
from __future__ import annotations


import atexit
import shutil
import tempfile
from pathlib import Path

import furpipe  # noqa: F401 - registers the schema before anything builds USD's registry
from furpipe.errors import InputError

TMP = Path(tempfile.mkdtemp(prefix="furpipe-fuzz-"))     # under $TMPDIR (the brief runs give theirs)
atexit.register(shutil.rmtree, TMP, ignore_errors=True)  # libFuzzer's own exit skips this: hence $TMPDIR


def _file(data: bytes, ext: str) -> Path:
    p = TMP / f"input{ext}"
    p.write_bytes(data)
    return p


def _ingest(ext):
    def target(data: bytes) -> None:
        from furpipe.convert.stages import build_geometry
        from furpipe.ingest import load
        try:
            for m in load(_file(data, ext)):
                if 0 < m.n_faces <= 2000:
                    build_geometry(m)
        except InputError:
            pass
    target.__name__ = f"ingest{ext.replace('.', '_')}"
    return target


def texture(data: bytes) -> None:
    from furpipe.asset import read_image
    from furpipe.furapi import FIN_CHANNELS, SHELL_CHANNELS
    img = read_image(str(_file(data, ".exr")))
    for want in (SHELL_CHANNELS, FIN_CHANNELS):
        try:
            img.require().channels(want)
        except InputError:
            pass


def validate(data: bytes) -> None:
    """A root layer of an asset folder (beside a real sample's layers and textures)."""
    import shutil

    from furpipe.validate.run import validate_asset
    asset = TMP / "torus"
    if not asset.exists():
        shutil.copytree(Path(__file__).resolve().parents[2] / "samples" / "good" / "torus", asset)
    (asset / "torus.usda").write_bytes(data)
    try:
        validate_asset(asset)
    except InputError:
        pass


TARGETS = {"obj": _ingest(".obj"), "ply": _ingest(".ply"), "stl": _ingest(".stl"), "off": _ingest(".off"),
           "gltf": _ingest(".gltf"), "glb": _ingest(".glb"), "usda": _ingest(".usda"), "texture": texture,
           "validate": validate}


def corpus(name: str) -> Path:
    return Path(__file__).resolve().parent / "corpus" / name


def crashes(name: str) -> Path:
    return Path(__file__).resolve().parent / "crashes" / name


