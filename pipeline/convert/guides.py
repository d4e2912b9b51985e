"""Guide strokes for the comb: read from JSON or USD BasisCurves, checked at the boundary."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..motion import MAX_BEND


@dataclass(frozen=True)
class Guide:
    point: np.ndarray        # (3,) world
    direction: np.ndarray    # (3,) world
    strength: float | None   # radians; None: the option's


def read_guides(path: str | Path) -> list[Guide]:
    """Guide strokes from JSON ({"guides": [{"point": [x, y, z], "direction": [dx, dy, dz],
    "strength": radians?}, ...]}, or a bare list of those) or USD BasisCurves (each curve's first
    two points: where it starts and where it heads)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "--comb-guides: no such file")
    if path.suffix.lower() in (".usd", ".usda", ".usdc", ".usdz"):
        return _guides_from_usd(path)
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError(path, f"guides are not JSON or USD ({e})") from None
    rows = data.get("guides") if isinstance(data, dict) else data
    if not isinstance(rows, list) or not rows:
        raise InputError(path, 'guides must be a list of {"point": [x, y, z], "direction": [dx, dy, dz]}')
    out = []
    for i, g in enumerate(rows):
        try:
            p = np.asarray(g["point"], np.float64).reshape(3)
            d = np.asarray(g["direction"], np.float64).reshape(3)
            s = None if g.get("strength") is None else float(g["strength"])
        except (KeyError, TypeError, ValueError, AttributeError):
            raise InputError(path, f"guide {i}: needs a point and a direction of three numbers each") from None
        if not (np.isfinite(p).all() and np.isfinite(d).all() and np.linalg.norm(d) > 0) or \
                (s is not None and not (np.isfinite(s) and 0 <= s <= MAX_BEND)):
            raise InputError(path, f"guide {i}: point and direction must be finite, the direction non-zero, "
                                   f"the strength in 0..{MAX_BEND}")
        out.append(Guide(p, d, s))
    return out


def _guides_from_usd(path: Path) -> list[Guide]:
    from pxr import Usd, UsdGeom

    from ..asset import open_stage
    stage = open_stage(path)
    out = []
    for prim in Usd.PrimRange(stage.GetPseudoRoot()):
        if not prim.IsA(UsdGeom.BasisCurves):
            continue
        c = UsdGeom.BasisCurves(prim)
        pts = np.asarray(c.GetPointsAttr().Get() or [], np.float64).reshape(-1, 3)
        counts = np.asarray(c.GetCurveVertexCountsAttr().Get() or [], np.int64)
        m = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()), np.float64)
        pts = pts @ m[:3, :3] + m[3, :3]
        start = np.concatenate([[0], np.cumsum(counts)[:-1]]) if len(counts) else np.zeros(0, np.int64)
        for s0, n in zip(start, counts):
            if n >= 2 and s0 + 1 < len(pts) and np.isfinite(pts[s0:s0 + 2]).all() and \
                    np.linalg.norm(pts[s0 + 1] - pts[s0]) > 0:
                out.append(Guide(pts[s0], pts[s0 + 1] - pts[s0], None))
    if not out:
        raise InputError(path, "holds no BasisCurves with two distinct points to guide the comb")
    return out
