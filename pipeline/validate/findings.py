"""Findings: errors as data, what every validation step (rules, render checks) returns."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Finding:
    """One problem: the rule that found it, how bad, where (a prim, property or layer), what."""

    rule: str
    severity: str           # "error", "warning" or "info"
    site: str
    message: str
