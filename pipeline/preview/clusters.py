"""Clusters of a fur mesh's triangles, and the test that skips the shells a frame cannot show.

A cluster is up to CLUSTER_FACES triangles that face about one way and lie near each other:
triangles are binned by the nearest of DIRECTIONS fixed directions to their normal, then ordered
along a Morton curve of their centres within the bin, and cut into runs. Each cluster keeps a
bounding sphere and a cone of the normals of its shell triangles: each triangle pushed along its
vertex normals to heights 0 .. the fur's length (sampled at SHELL_HEIGHTS, CONE_MARGIN past them).

Each frame a cluster's shells are skipped where every shell triangle of it faces away from the
eye (the GL would cull each of them: the picture does not change) or its sphere, grown by the
fur's reach, lies outside the view frustum. The kept triangles are drawn in their own order, so
the blend is the same. The cones hold for fur up to the length they were built for, straight:
longer or bent fur is culled by the frustum alone. viewer.js mirrors `visible_clusters`
(cullClusters), in double precision like this, so the two renderers cull the same clusters.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mesh.topology import morton_codes, quantize_box, triangle_normals
from ..mesh.vectors import cross3, unit_rows

CLUSTER_FACES = 128        # docs/benchmarks/culling.md: 64-256 measured; culled share against draws
DIRECTIONS = 32            # normal bins: cones of about 25 degrees half-angle
SHELL_HEIGHTS = (0.0, 0.25, 0.5, 0.75, 1.0)   # of the fur's length: where the cone samples the shells
CONE_MARGIN = np.radians(5.0)    # between the samples a shell triangle's normal turns by less than this


@dataclass(frozen=True)
class Clusters:
    """tri_cluster: (m,) int64, each GPU triangle's cluster; count: (k,) int64 triangles per
    cluster; centre (k, 3), radius (k,): object-space bounding spheres of the skin; axis (k, 3)
    unit and half_angle (k,) radians: the cone of the shell triangles' normals (pi: none, never
    culled as facing away); length: the object-space fur length the cones hold for."""
    tri_cluster: np.ndarray
    count: np.ndarray
    centre: np.ndarray
    radius: np.ndarray
    axis: np.ndarray
    half_angle: np.ndarray
    length: float

    def __len__(self) -> int:
        return len(self.count)


def fibonacci_directions(n: int) -> np.ndarray:
    """(n, 3) unit directions spread evenly over the sphere."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    phi = np.pi * (1.0 + 5.0 ** 0.5) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], 1)


def build_clusters(points: np.ndarray, normals: np.ndarray, tris: np.ndarray, length: float,
                   max_faces: int = CLUSTER_FACES, directions: int = DIRECTIONS) -> Clusters:
    """Clusters of the (m, 3) GPU triangles `tris` over (n, 3) float points with (n, 3) unit
    vertex normals (the ones the shells are pushed along), cones for fur up to `length` long
    (object space)."""
    tris = np.asarray(tris, np.int64).reshape(-1, 3)
    m = len(tris)
    p = np.asarray(points, np.float64)
    vn = np.asarray(normals, np.float64)
    if m == 0:
        z = np.zeros(0, np.int64)
        return Clusters(z, z, np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)), np.zeros(0), float(length))
    a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
    fn, area2 = triangle_normals(a, b, c)
    cen = (a + b + c) / 3.0
    dirs = fibonacci_directions(max(int(directions), 1))
    bins = np.argmax(fn @ dirs.T, axis=1)
    order = np.lexsort((morton_codes(quantize_box(cen)), bins))
    sb = bins[order]
    first = np.searchsorted(sb, sb, side="left")            # each triangle's bin's first position
    run = (np.arange(m) - first) // max(int(max_faces), 1)
    key = sb.astype(np.int64) * (m + 1) + run
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    counts = np.diff(np.r_[starts, m])
    cid = np.repeat(np.arange(len(starts)), counts)         # cluster of each ordered triangle
    t = tris[order]
    corners = p[t]                                          # (m, 3, 3)
    lo_c = np.minimum.reduceat(corners.min(axis=1), starts, axis=0)
    hi_c = np.maximum.reduceat(corners.max(axis=1), starts, axis=0)
    centre = 0.5 * (lo_c + hi_c)
    reach = np.linalg.norm(corners - centre[cid][:, None, :], axis=2).max(axis=1)
    radius = np.maximum.reduceat(reach, starts)
    w = (fn * area2[:, None])[order]
    axis, ln = unit_rows(np.add.reduceat(w, starts, axis=0))
    # the cone holds every sampled shell triangle's normal (a degenerate one draws nothing)
    cos_min = np.ones(len(starts))
    L = float(np.nextafter(np.float32(abs(length)), np.float32(np.inf))) if np.isfinite(length) else 0.0
    for h in SHELL_HEIGHTS:                 # a few heights, each vectorized over the triangles
        q = corners + (h * L) * vn[t]
        sn, sl = unit_rows(cross3(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]))
        cos = np.where(sl > 0, np.einsum("ij,ij->i", sn, axis[cid]), 1.0)
        cos_min = np.minimum(cos_min, np.minimum.reduceat(cos, starts))
    half = np.arccos(np.clip(cos_min, -1.0, 1.0)) + CONE_MARGIN
    half = np.where((ln > 0) & np.isfinite(half), np.minimum(half, np.pi), np.pi)
    tri_cluster = np.empty(m, np.int64)
    tri_cluster[order] = cid
    # float32 values (the page gets these exact numbers), each bound rounded outwards
    f32 = lambda x: np.asarray(x, np.float32).astype(np.float64)  # noqa: E731
    up = lambda x: np.nextafter(np.asarray(x, np.float32), np.float32(np.inf)).astype(np.float64)  # noqa: E731
    return Clusters(tri_cluster, counts.astype(np.int64), f32(centre), up(radius), f32(axis), up(half),
                    float(np.asarray(L, np.float32)))


def frustum_planes(view_proj: np.ndarray) -> np.ndarray:
    """(6, 4) unit planes (inside: dot(n, x) + w >= 0) of a (4, 4) view-projection matrix acting
    on column vectors of eye-relative world points (Gribb and Hartmann)."""
    m = np.asarray(view_proj, np.float64)
    planes = np.stack([m[3] + m[0], m[3] - m[0], m[3] + m[1], m[3] - m[1], m[3] + m[2], m[3] - m[2]])
    ln = np.linalg.norm(planes[:, :3], axis=1, keepdims=True)
    return np.divide(planes, ln, out=np.zeros_like(planes), where=ln > 1e-300)


def visible_clusters(cl: Clusters, model: np.ndarray, eye: np.ndarray, view_proj: np.ndarray, reach: float,
                     facing: bool = True) -> np.ndarray:
    """(k,) bool: the clusters whose shells a frame may show.

    model : (4, 4) object to world; eye : (3,) world; view_proj : (4, 4) on eye-relative world
    points; reach : the drawn fur length (world); facing : False where shells bend (comb,
    gravity, wind), which may turn them towards the eye. Where they bend, or are longer than the
    cones were built for, only the frustum culls.
    """
    k = len(cl)
    if k == 0:
        return np.zeros(0, bool)
    m3 = np.asarray(model, np.float64)[:3, :3]
    cols = np.linalg.norm(m3, axis=0)
    scale = float(cols.max())
    rel = cl.centre @ m3.T + np.asarray(model, np.float64)[:3, 3] - np.asarray(eye, np.float64)
    r = cl.radius * scale + abs(float(reach))
    pl = frustum_planes(view_proj)
    inside = ((rel @ pl[:, :3].T + pl[:, 3]) >= -r[:, None]).all(axis=1)
    similar = bool(cols.min() > 0 and cols.max() / cols.min() < 1 + 1e-6) and np.linalg.det(m3) > 0
    if not (facing and similar and abs(float(reach)) <= cl.length * scale * (1 + 1e-9)):
        return inside | ~np.isfinite(r)
    aw, _ = unit_rows(cl.axis @ m3.T)
    d = np.linalg.norm(rel, axis=1)
    cos_phi = np.divide(np.einsum("ij,ij->i", rel, aw), d, out=np.ones(k), where=d > 1e-300)
    phi = np.arccos(np.clip(cos_phi, -1.0, 1.0))
    subtend = np.arcsin(np.clip(np.divide(r, d, out=np.ones(k), where=d > 1e-300), 0.0, 1.0))
    away = (d > r) & (phi + subtend + cl.half_angle <= 0.5 * np.pi)
    return (inside & ~away) | ~np.isfinite(r)


def cluster_triangles(cl: Clusters, tris: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """(3 x kept triangles,) uint32: the index list of the kept clusters' triangles, in their
    own order (the blend of a layer's overlapping triangles depends on it)."""
    return np.asarray(tris).reshape(-1, 3)[np.asarray(keep, bool)[cl.tri_cluster]].astype(np.uint32).ravel()
