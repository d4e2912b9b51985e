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


@dataclass(frozen=True)
class GuideArrays:
    """Guides as arrays, for thousands to a groom's hundreds of thousands."""
    points: np.ndarray       # (G, 3) float64 world
    directions: np.ndarray   # (G, 3) float64 world
    strengths: np.ndarray    # (G,) float64 radians; NaN: the option's

    def __len__(self) -> int:
        return len(self.points)


def guide_arrays(guides: list[Guide] | GuideArrays) -> GuideArrays:
    if isinstance(guides, GuideArrays):
        return guides
    if not guides:
        return GuideArrays(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
    return GuideArrays(np.array([g.point for g in guides], np.float64).reshape(-1, 3),
                       np.array([g.direction for g in guides], np.float64).reshape(-1, 3),
                       np.array([np.nan if g.strength is None else g.strength for g in guides], np.float64))


def read_guides(path: str | Path) -> GuideArrays:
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
    try:
        p = np.array([g["point"] for g in rows], np.float64)
        d = np.array([g["direction"] for g in rows], np.float64)
        s = np.array([np.nan if g.get("strength") is None else g["strength"] for g in rows], np.float64)
        if p.shape != (len(rows), 3) or d.shape != (len(rows), 3):
            raise ValueError
    except (KeyError, TypeError, ValueError, AttributeError):
        raise InputError(path, f"guide {_first_malformed(rows)}: needs a point and a direction of three numbers "
                               "each") from None
    bad = ~(np.isfinite(p).all(1) & np.isfinite(d).all(1) & (np.linalg.norm(d, axis=1) > 0)) | \
        ~(np.isnan(s) | ((s >= 0) & (s <= MAX_BEND)))
    bad |= np.isinf(s)
    if bad.any():
        raise InputError(path, f"guide {int(np.argmax(bad))}: point and direction must be finite, the direction "
                               f"non-zero, the strength in 0..{MAX_BEND}")
    return GuideArrays(p, d, s)


def _first_malformed(rows: list) -> int:
    """The index of the first row that is not a guide (the error path only)."""
    for i, g in enumerate(rows):
        try:
            ok = np.asarray(g["point"], np.float64).shape == (3,) and np.asarray(g["direction"], np.float64).shape == (3,)
            if g.get("strength") is not None:
                float(g["strength"])
        except (KeyError, TypeError, ValueError, AttributeError):
            ok = False
        if not ok:
            return i
    return 0


def _guides_from_usd(path: Path) -> GuideArrays:
    from pxr import Usd, UsdGeom

    from ..asset import open_stage
    stage = open_stage(path)
    ps, ds = [], []
    for prim in Usd.PrimRange(stage.GetPseudoRoot()):      # a loop over curve prims; their curves in numpy
        if not prim.IsA(UsdGeom.BasisCurves):
            continue
        c = UsdGeom.BasisCurves(prim)
        pts = np.asarray(c.GetPointsAttr().Get() or [], np.float64).reshape(-1, 3)
        counts = np.asarray(c.GetCurveVertexCountsAttr().Get() or [], np.int64)
        m = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()), np.float64)
        pts = pts @ m[:3, :3] + m[3, :3]
        start = np.concatenate([[0], np.cumsum(counts)[:-1]]) if len(counts) else np.zeros(0, np.int64)
        ok = (counts >= 2) & (start + 1 < len(pts))
        s0 = start[ok]
        a, b = pts[s0], pts[s0 + 1]
        ok = np.isfinite(a).all(1) & np.isfinite(b).all(1) & (np.linalg.norm(b - a, axis=1) > 0)
        ps.append(a[ok])
        ds.append((b - a)[ok])
    p = np.concatenate(ps) if ps else np.zeros((0, 3))
    if not len(p):
        raise InputError(path, "holds no BasisCurves with two distinct points to guide the comb")
    return GuideArrays(p, np.concatenate(ds), np.full(len(p), np.nan))
