"""How evenly a coordinate set (albedo st or fur:st) lies on a mesh: the one home of these
formulas, for convert (keep or replace st, the fur coordinates' report), inspect and the validator."""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..params import TOL
from .topology import face_areas_doubled, zero_area
from .vectors import cross3, row_norms


@dataclass(frozen=True)
class CoordQuality:
    """How evenly a coordinate set spreads the fur: density = coordinate area / surface area.

    off_2x : share of the surface (by area) whose density is off the area-weighted geometric mean
        by more than 2x either way; spread : area-weighted p95 / p5 of density (1e300: none to measure);
    angle_deg : mean |surface corner angle - coordinate corner angle|; flipped : share of faces
        (by area) wound against their chart.
    """

    off_2x: float
    spread: float
    angle_deg: float
    flipped: float

    def as_dict(self) -> dict:
        return asdict(self)


def _weighted_percentile(x: np.ndarray, w: np.ndarray, q: np.ndarray) -> np.ndarray:
    # numpy's own argsort, not a stable one (3.4x faster at 1.3M): equal values may come in
    # another order, which moves the weights' running sum by rounding alone
    o = np.argsort(x)
    c = np.cumsum(w[o])
    return x[o][np.clip(np.searchsorted(c, np.asarray(q) * c[-1]), 0, len(x) - 1)]


def corner_angles(p: np.ndarray) -> np.ndarray:
    """(m, 3) corner angles of triangles p (m, 3, d), d = 2 or 3; stable (atan2, no acos)."""
    out = np.zeros(p.shape[:2])
    for c in range(3):
        a = p[:, (c + 1) % 3] - p[:, c]
        b = p[:, (c + 2) % 3] - p[:, c]
        cr = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]) if p.shape[2] == 2 else row_norms(cross3(a, b))
        out[:, c] = np.arctan2(cr, np.einsum("ij,ij->i", a, b))
    return out


def signed_areas(st: np.ndarray, st_indices: np.ndarray) -> np.ndarray:
    """(m,) signed area of each face in a coordinate set (positive: counter-clockwise):
    corner_signed_areas' arithmetic over one column at a time, so the same bits without the
    (m, 3, 2) gather (2x faster at 1M faces)."""
    st = np.asarray(st)
    st = st if st.dtype.kind == "f" else st.astype(np.float64)        # (the differences in place below)
    s, t = np.ascontiguousarray(st[:, 0]), np.ascontiguousarray(st[:, 1])
    i = np.asarray(st_indices)
    s0, t0 = np.take(s, i[:, 0]), np.take(t, i[:, 0])
    ax, ay = np.take(s, i[:, 1]), np.take(t, i[:, 1])
    bx, by = np.take(s, i[:, 2]), np.take(t, i[:, 2])
    ax -= s0
    ay -= t0
    bx -= s0
    by -= t0
    return _half_cross(ax, ay, bx, by)


def corner_signed_areas(t: np.ndarray) -> np.ndarray:
    """(m,) signed area of each face from its corners' coordinates t (m, 3, 2)."""
    a, b = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    return _half_cross(a[:, 0], a[:, 1], b[:, 0], b[:, 1])


def _half_cross(ax, ay, bx, by) -> np.ndarray:
    """The signed area of triangles with edges a and b (their components, (m,) each): the one
    formula both signed_areas and corner_signed_areas use."""
    return 0.5 * (ax * by - ay * bx)


def coordinate_quality(points, faces, st, st_indices, sample: int = TOL.stat_sample, *,
                       areas: np.ndarray | None = None, signed: np.ndarray | None = None) -> CoordQuality:
    """CoordQuality of any coordinate set on a mesh (see the class). The angle statistic uses an
    even stride of at most `sample` faces: a report, measured to well under a tenth of a degree.
    areas, signed : the faces' (m,) areas and signed coordinate areas where the caller has them
    (MeshData.face_areas, st_areas)."""
    a3 = 0.5 * face_areas_doubled(points, faces) if areas is None else areas
    sa = signed_areas(st, st_indices) if signed is None else signed
    good = (a3 > zero_area(points)) & (np.abs(sa) > 0)
    if not good.any():
        return CoordQuality(1.0, 1e300, 90.0, 0.0)          # no finite measure: 1e300, as st_quality's
    d, w = np.abs(sa[good]) / a3[good], a3[good]
    gmean = np.exp(np.sum(w * np.log(d)) / w.sum())
    off = float(w[(d > 2 * gmean) | (d < gmean / 2)].sum() / w.sum())
    p5, p95 = _weighted_percentile(d, w, [0.05, 0.95])
    flipped = float(w[sa[good] < 0].sum() / w.sum())
    return CoordQuality(off, float(p95 / p5), angle_distortion(points, faces, st, st_indices, good, sample), flipped)




def angle_distortion(points, faces, st, st_indices, good: np.ndarray, sample: int = TOL.stat_sample) -> float:
    """Mean |surface corner angle - coordinate corner angle| in degrees over the `good` faces,
    on an even stride of at most `sample` of them: a report, measured to well under a tenth of
    a degree."""
    gi = np.flatnonzero(good)
    gi = gi[:: max(1, len(gi) // sample)]
    ang = np.abs(corner_angles(np.take(points, faces[gi], axis=0) - points.mean(axis=0))
                 - corner_angles(np.take(st, st_indices[gi], axis=0)))
    return float(np.degrees(ang.mean()))
