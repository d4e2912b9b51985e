"""The render index: render prims with dirty bits, synced from the scene delegate.

A render prim pulls only what its dirty bits name: a new fur length is a uniform, new points
re-upload the point buffers and nothing else. The render delegate supplies the `upload_*` and
`set_*` methods (moderngl, or the null delegate that records them).
"""
from __future__ import annotations

import numpy as np

from .. import furapi as fa
from ..motion import MAX_BEND
from ..mesh.normals import vertex_normals
from ..mesh.topology import bounds, gpu_vertices
from ..mesh.vectors import unit_rows
from .clusters import build_clusters
from .geometry import fin_quads, st_jacobian, tangent_frames
from .programs import FEATURES, spec_exponent_feature
from .scene import DirtyBits


def fur_coverage(shells: np.ndarray, albedo: np.ndarray) -> float:
    """How much of the skin the fur covers seen along the normal, 0..1: one minus the product of
    each layer's uncovered share (its mean opacity, thinned by the albedo's mean density). The
    look of fur too short to resolve (preview.gl's sub-pixel skin) blends by it."""
    op = np.clip(np.nan_to_num(np.asarray(shells, np.float32)[..., 3]), 0.0, 1.0)
    density = float(np.clip(np.nan_to_num(np.asarray(albedo, np.float32)[..., 3]).mean(), 0.0, 1.0)) if np.size(albedo) else 1.0
    a = op.reshape(len(op), -1).mean(axis=1) * density if len(op) else np.zeros(0)
    return float(np.clip(1.0 - np.prod(1.0 - a), 0.0, 1.0))


class Level:
    """A coarser level as the renderers draw it: error (object space), tris (k, 3) over the same
    GPU vertices, faces (k, 3) over the points, fins (scene.Fins); its fin quads once synced."""

    def __init__(self, error: float, tris: np.ndarray, faces: np.ndarray, fins):
        self.error, self.tris, self.faces, self.fins = float(error), tris, faces, fins


IDENTITY_JACOBIAN = np.array([1.0, 0.0, 0.0, 1.0], np.float32)


def uniform_albedo(albedo: np.ndarray) -> np.ndarray | None:
    """(4,) float32, the albedo's one texel value where every texel holds it (a constant colour:
    no fetch needed), else None. albedo: (H, W, 4) scene-linear rgb + density."""
    a = np.asarray(albedo, np.float32).reshape(-1, 4)
    if not len(a) or not np.isfinite(a).all() or (a != a[0]).any():
        return None
    return a[0].copy()


def vertex_normals_offset(normals: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """normalize(normal + offset), keeping the normal where the sum vanishes."""
    s, ln = unit_rows(normals + offset, 1e-12)
    return np.where((ln > 0)[:, None], s, normals)


class FurMeshPrim:
    """CPU side of one fur mesh; a render delegate subclasses it for its GPU resources."""

    def __init__(self, path: str):
        self.path = path
        self.topo = None
        self.fins = None
        self.params = None
        self.points = None
        self.transform = np.eye(4)
        self.albedo_value = None          # (4,) where the albedo is one colour (see uniform_albedo)
        self.min_density = 0.0            # the albedo's least alpha (density)
        self.coverage = 0.0               # fur_coverage: the sub-pixel skin's blend
        self.jacobian_identity = False
        self.combed = self.scaled = False
        self._clusters = None
        self.levels = []

    def sync(self, scene, bits: DirtyBits) -> None:
        if bits & DirtyBits.TOPOLOGY:
            self.topo = scene.get_topology(self.path)
            t = self.topo
            vp, vs, vf, tris = gpu_vertices(t.faces, t.st_indices, t.fur_st_indices)
            self.vert_point, self.vert_st, self.tris = vp, vs, tris
            jac = (st_jacobian(t.st, t.st_indices, t.fur_st, t.fur_st_indices, tris, len(vp))
                   if t.has_fur_st else np.tile(IDENTITY_JACOBIAN, (len(vp), 1)))
            self.jacobian_identity = bool((np.asarray(jac, np.float32) == IDENTITY_JACOBIAN).all())
            self.upload_topology(t.st[vs].astype(np.float32), t.fur_st[vf].astype(np.float32), jac, tris)
            bits |= DirtyBits.POINTS | DirtyBits.FINS
        if bits & DirtyBits.FINS:
            self.fins = scene.get_fins(self.path)
            t = self.topo
            self.levels = [Level(lod.error, self.tris.reshape(-1)[lod.corners].reshape(-1, 3),
                                 t.faces.reshape(-1)[lod.corners].reshape(-1, 3), lod.fins)
                           for lod in scene.get_lods(self.path, self.fins)]
        if bits & DirtyBits.POINTS:
            self.points = scene.get_points(self.path)
            t = self.topo
            self.normals = vertex_normals(self.points, t.faces)
            off = scene.get_vertex_primvar(self.path, fa.NORMAL_OFFSET, 3)
            if off is not None and off.shape == self.normals.shape and np.isfinite(off).all():
                # vertex tweening: the extrusion direction is normalize(normal + offset)
                self.normals = vertex_normals_offset(self.normals, off)
            self.stiffness = self._per_point(scene, fa.STIFFNESS, 1, 0.0, (0.0, 1.0))
            self.comb = self._per_point(scene, fa.COMB, 3, 0.0, (-MAX_BEND, MAX_BEND))
            self.length_scale = self._per_point(scene, fa.LENGTH_SCALE, 1, 1.0, (0.0, 1.0))
            self.combed = bool(np.any(self.comb != 0))
            self.scaled = bool(np.any(self.length_scale < 1))
            lo, hi = bounds(self.points)
            self.centre = self.points.mean(axis=0)          # object space: where LOD measures from
            self.wind_scale = 2.0 / max(float(np.linalg.norm(hi - lo)), 1e-9)   # ~2 gusts across the object
            tan = tangent_frames(self.points, t.faces, t.fur_st, t.fur_st_indices, self.normals,
                                 self.vert_point, self.tris)
            vp = self.vert_point
            self._clusters = None             # built on first use: the cones need the fur's length
            self.upload_points(self.points[vp].astype(np.float32), self.normals[vp].astype(np.float32), tan,
                               {"stiffness": self.stiffness[vp].astype(np.float32), "comb": self.comb[vp].astype(np.float32),
                                "length_scale": self.length_scale[vp].astype(np.float32)})
        if bits & (DirtyBits.POINTS | DirtyBits.FINS):
            f, t = self.fins, self.topo
            q = fin_quads(self.points, self.normals, t.faces, f.edges, f.faces, f.st, f.dudv, f.tiling)
            self.fin_centre, self.fin_normal, self.fin_half = self._fin_cull_arrays(f.edges, q)
            if bits & DirtyBits.FINS:
                self.upload_fins({k: q[k] for k in ("fin_uv", "albedo_st", "dudv", "index")})
            self.upload_fin_points(self._fin_points(q))
            for lv in self.levels:            # each level's own fins, over the same points
                g = lv.fins
                lq = fin_quads(self.points, self.normals, lv.faces, g.edges, g.faces, g.st, g.dudv, g.tiling)
                lv.fin_static = {k: lq[k] for k in ("fin_uv", "albedo_st", "dudv", "index")}
                lv.fin_points = self._fin_points(lq)
                lv.fin_centre, lv.fin_normal, lv.fin_half = self._fin_cull_arrays(g.edges, lq)
            self.upload_levels(self.levels)
        if bits & DirtyBits.FUR_PARAMS:
            self.params = scene.get_fur_params(self.path).finite()
            self.set_params(self.params)
        if bits & DirtyBits.TEXTURES:
            tex = scene.get_textures(self.path)
            alb = np.asarray(tex["albedo"], np.float32)
            self.albedo_value = uniform_albedo(alb)
            self.min_density = float(np.nan_to_num(alb[..., 3], nan=0.0).min(initial=1.0))
            self.coverage = fur_coverage(tex["shells"], alb)
            self.upload_textures(tex)
        if bits & DirtyBits.TRANSFORM:
            self.transform = scene.get_transform(self.path)
            self.set_transform(self.transform)

    @property
    def clusters(self):
        """The shells' clusters (preview.clusters), their cones for this mesh's fur:length, made
        once per points and length."""
        scale = float(np.linalg.norm(np.asarray(self.transform, np.float64)[:3, :3], axis=0).max())
        length = float(self.params.length) / scale if scale > 0 and self.params is not None else 0.0
        if self._clusters is None or self._clusters_for != length:
            vp = self.vert_point
            self._clusters = build_clusters(self.points[vp], self.normals[vp], self.tris, length)
            self._clusters_for = length
        return self._clusters

    def features(self) -> frozenset:
        """The shader features (programs.FEATURES) this mesh uses: its programs carry only these;
        and its specular exponent where the programs can fix it (programs.VALUES)."""
        q = self.params
        f = set()
        if self.albedo_value is None:
            f.add("FUR_ALBEDO_MAP")
            if not self.jacobian_identity:
                f.add("FUR_ST_JACOBIAN")
        if q is None or self.min_density * float(q.density) < 1.0:
            f.add("FUR_THINNING")
        if self.combed or q is None or any(np.any(np.asarray(v) != 0) for v in (q.gravity, q.wind)):
            f.add("FUR_BEND")
        if self.scaled:
            f.add("FUR_LENGTH_SCALE")
        assert f <= set(FEATURES)
        spec = spec_exponent_feature(q.specular_exponent) if q is not None else None
        return frozenset(f | {spec} if spec else f)

    def _fin_cull_arrays(self, edges: np.ndarray, q: dict):
        """What the fin cull (geometry.silhouette_fins) reads of fins over these edges (e, 2), q
        their fin_quads: centres (e, 3), edge normals (e, 3) float64, half lengths (e,)."""
        a, b = self.points[edges[:, 0]], self.points[edges[:, 1]]
        return 0.5 * (a + b), q["edge_normal"][::4].astype(np.float64), 0.5 * np.linalg.norm(b - a, axis=1)

    def _fin_points(self, q: dict) -> dict:
        """The per-fin-vertex arrays of fin_quads' output q that move with the points."""
        return {"position": self.points[q["point"]].astype(np.float32),
                "stiffness": self.stiffness[q["point"]].astype(np.float32),
                "comb": self.comb[q["point"]].astype(np.float32),
                "length_scale": self.length_scale[q["point"]].astype(np.float32),
                **{k: q[k] for k in ("normal", "edge_normal", "edge_dir")}}

    def _per_point(self, scene, name: str, width: int, default: float, bounds) -> np.ndarray:
        """A vertex primvar per point, its values the validator would flag made harmless
        (NaN/Inf to the default, clamped to bounds); the default where it is absent or the wrong size."""
        v = scene.get_vertex_primvar(self.path, name, width)
        shape = (len(self.points),) if width == 1 else (len(self.points), width)
        if v is None or v.shape != shape:
            return np.full(shape, default)
        return np.clip(np.where(np.isfinite(v), v, default), *bounds)

    # -- what a render delegate provides ---------------------------------------------------
    def upload_topology(self, st, fur_st, jacobian, tris): raise NotImplementedError
    def upload_points(self, positions, normals, tangents, per_point): raise NotImplementedError
    def upload_fins(self, static): raise NotImplementedError
    def upload_fin_points(self, arrays): raise NotImplementedError
    def upload_textures(self, textures): raise NotImplementedError
    def upload_levels(self, levels): raise NotImplementedError
    def set_params(self, params): raise NotImplementedError
    def set_transform(self, m): raise NotImplementedError


class RenderIndex:
    """Holds render prims and their dirty bits; sync() updates the dirty ones only."""

    def __init__(self, scene, delegate):
        self.scene = scene
        self.delegate = delegate
        self.prims = {p: delegate.create_rprim(p) for p in scene.fur_meshes()}
        self.dirty = {p: DirtyBits.ALL for p in self.prims}

    def mark_dirty(self, path: str, bits: DirtyBits) -> None:
        self.dirty[path] = self.dirty.get(path, DirtyBits.CLEAN) | bits

    def sync(self) -> None:
        for path, bits in self.scene.take_dirty().items():
            if path in self.prims:
                self.mark_dirty(path, bits)
        for path, bits in self.dirty.items():
            if bits:
                self.prims[path].sync(self.scene, bits)
        self.dirty = {p: DirtyBits.CLEAN for p in self.prims}
        self.delegate.commit_resources()
