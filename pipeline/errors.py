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
