"""Errors the CLI turns into one clear line and an exit code.

`InputError` is bad input (exit 2): it names the file and the cause. Anything else that
escapes a stage is an internal error (exit 1).
"""
from __future__ import annotations

from pathlib import Path


class InputError(Exception):
    """Bad input: one line naming the file and the cause; the CLI exits 2."""

    exit_code = 2

    def __init__(self, path: str | Path | None, cause: str):
        self.path = str(path) if path is not None else None
        self.cause = cause
        super().__init__(f"{self.path}: {cause}" if self.path else cause)


class LimitError(InputError):
    """A resource limit refused the input (exit 2), saying which limit and how to raise it."""


def safe_message(e: BaseException, default: str = "unreadable") -> str:
    """The last line of an exception's message, even when it holds bytes that are not UTF-8
    (USD and OIIO echo the offending file's contents into their errors)."""
    try:
        text = str(e)
    except Exception:  # noqa: BLE001 - str() itself can fail on such messages
        try:
            text = repr(e.args)
        except Exception:  # noqa: BLE001
            text = default
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return (lines[-1] if lines else default)[:300]


def oiio_error(default: str = "unknown error") -> str:
    """OpenImageIO's pending error, safe against undecodable bytes."""
    import OpenImageIO as oiio
    try:
        msg = oiio.geterror()
    except UnicodeDecodeError:
        return "the file holds bytes that are not text where text was expected"
    return (msg.strip().splitlines() or [default])[-1][:300]
