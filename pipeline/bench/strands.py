"""Real strands: the ground truth that shells and fins approximate (Lengyel et al. 2001).

The very hairs of the asset's fur tile (regenerated from the hair parameters the asset records)
are grown on the surface: each hair's root is mapped through fur:tiling and the fur's coordinates
(primvars:fur:st, else st) onto the triangle that holds it, and its curve follows that triangle's
gradients (dP/ds, dP/dt) and the smooth normal up to fur:length. They are drawn as camera-facing ribbons with the same Heidrich-Seidel
lighting, albedo (at the root) and density test as the shells. Slow is fine: it is a reference.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..furtex.hairs import Hairs, centre_and_tangent, wrap_delta
from ..mesh.topology import st_gradients
from ..preview.gl import depth_writes


@dataclass(frozen=True)
class Strands:
    """k strands of s + 1 points each: points (k, s+1, 3), radius (k, s+1), root_st (k, 2),
    thinning (k,), face (k,), bary (k, 3)."""

    points: np.ndarray
    radius: np.ndarray
    root_st: np.ndarray
    thinning: np.ndarray
    face: np.ndarray
    bary: np.ndarray
    height: np.ndarray      # (k, s+1) height as a fraction of fur:length


def locate(st_tri: np.ndarray, q: np.ndarray, cells: int | None = None, chunk: int = 250_000):
    """For each query point q (n, 2), the first triangle of st_tri (m, 3, 2) holding it.

    A uniform grid over the st box buckets triangles by their bounding boxes, so each point is
    tested against the few triangles of its cell; the cells follow the box's aspect (about four
    per triangle), and queries go in chunks, so memory stays bounded however the triangles lie.
    Returns (face (n,) int64, -1 where none; barycentrics (n, 3)).
    """
    m = len(st_tri)
    lo = np.minimum(st_tri.min(axis=(0, 1)), q.min(axis=0)) if len(q) else st_tri.min(axis=(0, 1))
    hi = np.maximum(st_tri.max(axis=(0, 1)), q.max(axis=0)) if len(q) else st_tri.max(axis=(0, 1))
    span = np.maximum(hi - lo, 1e-12)
    if cells:
        g = np.array([cells, cells])
    else:
        aspect = float(span[0] / span[1])
        gx = int(np.clip(np.sqrt(4 * m * aspect), 1, 1 << 15))
        g = np.array([gx, int(np.clip(4 * m / gx, 1, 1 << 15))])
    cell = lambda x: np.clip(((x - lo) / span * g).astype(np.int64), 0, g - 1)  # noqa: E731
    c0, c1 = cell(st_tri.min(axis=1)), cell(st_tri.max(axis=1))
    nx, ny = c1[:, 0] - c0[:, 0] + 1, c1[:, 1] - c0[:, 1] + 1
    cnt = nx * ny
    tri = np.repeat(np.arange(m), cnt)
    k = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    cx = c0[tri, 0] + k % nx[tri]
    cy = c0[tri, 1] + k // nx[tri]
    key = cx * g[1] + cy
    order = np.argsort(key, kind="stable")
    key, tri = key[order], tri[order]
    face = np.full(len(q), -1, np.int64)
    bary = np.zeros((len(q), 3))
    for s0 in range(0, len(q), chunk):          # a loop over chunks of queries, each vectorized
        sl = slice(s0, min(s0 + chunk, len(q)))
        face[sl], bary[sl] = _locate_chunk(st_tri, q[sl], cell(q[sl]), g, key, tri)
    return face, bary


def _locate_chunk(st_tri, q, qc, g, key, tri):
    """locate() for one chunk of queries q (c, 2) in cells qc, against the bucketed triangles."""
    qk = qc[:, 0] * g[1] + qc[:, 1]
    start = np.searchsorted(key, qk, side="left")
    stop = np.searchsorted(key, qk, side="right")
    n_c = stop - start
    qi = np.repeat(np.arange(len(q)), n_c)
    j = np.arange(n_c.sum()) - np.repeat(np.cumsum(n_c) - n_c, n_c)
    cand = tri[np.repeat(start, n_c) + j]
    a, b, c = st_tri[cand, 0], st_tri[cand, 1], st_tri[cand, 2]
    p = q[qi]
    v0, v1, v2 = b - a, c - a, p - a
    den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    ok = np.abs(den) > 1e-20
    sden = np.where(ok, den, 1.0)
    w1 = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / sden
    w2 = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / sden
    w0 = 1 - w1 - w2
    inside = ok & (w0 >= -1e-9) & (w1 >= -1e-9) & (w2 >= -1e-9)
    face = np.full(len(q), -1, np.int64)
    bary = np.zeros((len(q), 3))
    hit = np.flatnonzero(inside)
    # first hit per query (candidates are grouped by query, in triangle order)
    first = hit[np.concatenate([[True], qi[hit][1:] != qi[hit][:-1]])] if hit.size else hit
    face[qi[first]] = cand[first]
    bary[qi[first]] = np.stack([w0[first], w1[first], w2[first]], 1)
    return face, bary


def grow(points, faces, st, st_indices, normals, hairs: Hairs, tiling: float, fur_length: float,
         tile_size: float, segments: int = 8, fur_st=None, fur_st_indices=None, comb=None,
         length_scale=None) -> Strands:
    """Grow the tile's hairs on the surface (see the module docstring).

    The tile repeats over the fur's coordinates (fur_st, else st) chart by chart, so charts that
    overlap in those coordinates each get their own hairs; a root's albedo st (Strands.root_st)
    is the albedo's coordinates at the same point of its triangle. comb (n, 3) and length_scale
    (n,), per point, groom the strands as the shaders groom shells and fins: each rises on the
    arc of its root's comb (furpipe.motion.fur_offset) to fur_length x its root's length scale.
    """
    from ..mesh.topology import face_components
    if fur_st is None:
        fur_st, fur_st_indices = st, st_indices
    ftri = fur_st[fur_st_indices]
    # charts apart by whole tiles (the pattern stays where it was), so no two overlap
    _, chart = face_components(fur_st_indices, len(fur_st))
    span = np.ceil((ftri.max(axis=(0, 1)) - ftri.min(axis=(0, 1)))[0] * tiling) + 1.0
    ftri = ftri + (chart.astype(np.float64) * span / tiling)[:, None, None] * np.array([1.0, 0.0])
    # the tiles each chart's own box covers (not the box of them all: charts lie side by side)
    k = int(chart.max()) + 1 if len(chart) else 0
    lo = np.full((k, 2), np.inf)
    hi = np.full((k, 2), -np.inf)
    np.minimum.at(lo, chart, ftri.min(axis=1))
    np.maximum.at(hi, chart, ftri.max(axis=1))
    c0, c1 = np.floor(lo * tiling).astype(np.int64), np.ceil(hi * tiling).astype(np.int64)
    nx, ny = np.maximum(c1[:, 0] - c0[:, 0], 1), np.maximum(c1[:, 1] - c0[:, 1], 1)
    cnt = nx * ny
    cc = np.repeat(np.arange(k), cnt)
    j = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    cells = np.stack([c0[cc, 0] + j % nx[cc], c0[cc, 1] + j // nx[cc]], 1)
    n = hairs.count
    hid = np.tile(np.arange(n), len(cells))
    tile_xy = np.repeat(cells, n, axis=0) + hairs.root[hid]
    face, bary = locate(ftri, tile_xy / tiling)
    keep = face >= 0
    hid, face, bary = hid[keep], face[keep], bary[keep]
    f = faces[face]
    P = np.einsum("kc,kcd->kd", bary, points[f])
    N = np.einsum("kc,kcd->kd", bary, normals[f])
    N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
    root_st = np.einsum("kc,kcd->kd", bary, st[st_indices[face]])
    # gradients of each root's triangle: world offset per unit of the fur's s and t
    dPds, dPdt = st_gradients(points, faces, fur_st[fur_st_indices])
    dPds, dPdt = dPds[face], dPdt[face]
    # a sliver in st has huge gradients: clamp them to 4x the tile's world scale so such a
    # triangle's hairs stay hair-sized (the shells' texture is as stretched there, but bounded)
    scale = 4.0 * tile_size * tiling
    for g in (dPds, dPdt):
        ln = np.linalg.norm(g, axis=1, keepdims=True)
        g *= np.minimum(1.0, scale / np.maximum(ln, 1e-300))
    L = hairs.length[hid]
    s = np.linspace(0.0, 1.0, segments + 1)
    k = len(hid)
    z = (L[:, None] * s[None, :]).reshape(-1)
    h_rep = np.repeat(hid, segments + 1)
    pos, _, rad = centre_and_tangent(hairs, z, h_rep)
    off = wrap_delta(pos - hairs.root[h_rep]).reshape(k, segments + 1, 2) / tiling   # fur coordinate units
    from ..motion import MotionParams, fur_offset
    c = np.zeros((k, 3)) if comb is None else np.einsum("kc,kcd->kd", bary, np.asarray(comb, np.float64)[f])
    ls = np.ones(k) if length_scale is None else np.einsum("kc,kc->k", bary, np.asarray(length_scale, np.float64)[f])
    rep = lambda a: np.repeat(a, segments + 1, axis=0)  # noqa: E731
    rise = fur_offset(rep(N), z, fur_length, rep(P), 0.0, MotionParams(), rep(c), rep(ls)).reshape(k, segments + 1, 3)
    pts = P[:, None, :] + off[..., :1] * dPds[:, None, :] + off[..., 1:] * dPdt[:, None, :] + rise
    keep = ls > 1e-3                                  # no hair where the length map is bald
    return Strands(pts[keep], rad.reshape(k, segments + 1)[keep] * tile_size, root_st[keep], hairs.thinning[hid][keep],
                   face[keep], bary[keep], z.reshape(k, segments + 1)[keep])


def ribbon_arrays(s: Strands):
    """Vertex arrays of the ribbons: 2 vertices per strand point, 2 triangles per segment."""
    k, m, _ = s.points.shape
    tan = np.gradient(s.points, axis=1)
    tan /= np.maximum(np.linalg.norm(tan, axis=2, keepdims=True), 1e-300)
    rep = lambda a: np.repeat(a, 2, axis=1)  # noqa: E731
    side = np.tile([-1.0, 1.0], (k, m))
    base = (np.arange(k)[:, None] * (2 * m) + np.arange(m - 1)[None, :] * 2).reshape(-1)
    quad = np.array([0, 1, 3, 0, 3, 2])
    index = (base[:, None] + quad[None, :]).reshape(-1).astype(np.uint32)
    st_ = np.repeat(s.root_st[:, None, :], 2 * m, axis=1)
    th = np.repeat(s.thinning[:, None], 2 * m, axis=1)
    return {"position": rep(s.points).reshape(-1, 3).astype(np.float32),
            "tangent": rep(tan).reshape(-1, 3).astype(np.float32),
            "side": side.reshape(-1).astype(np.float32),
            "width": rep(s.radius).reshape(-1).astype(np.float32),
            "albedo_st": st_.reshape(-1, 2).astype(np.float32),
            "thinning": th.reshape(-1).astype(np.float32),
            "height": rep(s.height).reshape(-1).astype(np.float32), "index": index}


def asset_hairs(stage):
    """The asset's fur tile hairs and tile size, from the parameters its root layer records."""
    from ..asset import provenance
    from ..furtex.hairs import generate
    from ..furtex.params import HairParams
    data = provenance(stage)
    if "hair" not in data:
        from ..errors import InputError
        raise InputError(stage.GetRootLayer().identifier, "the asset records no hair parameters, so its strands "
                                                            "cannot be grown (it was not written by furpipe convert)")
    return generate(HairParams(**data["hair"])), float(data["tile_size"])


class StrandRenderer:
    """Draws reference strands of every fur mesh of a Renderer, after its bald skin."""

    def __init__(self, renderer, segments: int = 8):
        from ..preview.programs import program_sources
        self.r = renderer
        ctx = renderer.ctx
        vs, fs = program_sources("strand.glsl")
        self.prog = ctx.program(vertex_shader=vs, fragment_shader=fs)
        hairs, tile = asset_hairs(renderer.stage)
        self.vaos = []
        self.buffers = []
        self.count = 0
        for prim in renderer.index.prims.values():
            t = prim.topo
            s = grow(prim.points, t.faces, t.st, t.st_indices, prim.normals, hairs,
                     prim.params.tiling, prim.params.length, tile, segments, t.fur_st, t.fur_st_indices,
                     prim.comb, prim.length_scale)
            self.count += len(s.thinning)
            a = ribbon_arrays(s)
            bufs = [(ctx.buffer(a[k].tobytes()), f, "in_" + k) for k, f in
                    (("position", "3f"), ("tangent", "3f"), ("side", "1f"), ("width", "1f"),
                     ("albedo_st", "2f"), ("thinning", "1f"), ("height", "1f"))]
            ibo = ctx.buffer(a["index"].tobytes())
            self.buffers += [b for b, _, _ in bufs] + [ibo]
            self.vaos.append((prim, ctx.vertex_array(self.prog, [b for b in bufs if b[2] in self.prog], ibo,
                                                     index_element_size=4)))

    def release(self) -> None:
        """Free the strands' vertex buffers: a few million strands hold gigabytes."""
        for _, vao in self.vaos:
            vao.release()
        for b in self.buffers:
            b.release()
        self.prog.release()
        self.vaos, self.buffers = [], []

    def draw(self, camera, size, supersample: int = 2) -> None:
        """Draw skin + strands at `supersample` x `size` into the renderer's framebuffer and wait."""
        from ..preview.gl import RenderOptions, set_uniforms
        r = self.r
        big = (size[0] * supersample, size[1] * supersample)
        r.index.sync()
        fbo = r.framebuffer(big)
        fbo.use()
        r.ctx.viewport = (0, 0, *big)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        r.delegate.render(camera, big, RenderOptions(fur=False), r.scene.time_seconds())
        ctx = r.ctx
        ctx.enable(ctx.DEPTH_TEST)
        ctx.disable(ctx.CULL_FACE)
        depth_writes(ctx, True)
        w, h = big
        vp = camera.projection(w / h) @ camera.view_rotation()
        px = camera.pixel_size(1.0, h)          # view-plane size of a pixel at distance 1
        for prim, vao in self.vaos:
            model = prim.transform.copy()
            model[:3, 3] -= camera.eye
            dist = np.linalg.norm(prim.centre + prim.transform[:3, 3] - camera.eye)
            uni = {"u_view_proj": vp.T, "u_model": model.T, "u_eye": np.zeros(3, np.float32),
                   "u_min_width": float(0.5 * px * dist), "u_density": float(prim.params.density),
                   "u_spec_exp": float(prim.params.specular_exponent),
                   **r.delegate.lights(camera)}
            set_uniforms(self.prog, uni)
            prim.bind(self.prog, "albedo")
            vao.render()
        ctx.finish()

    def render(self, camera, size, supersample: int = 2, background=None):
        """(H, W, 4) scene-linear image of skin + strands, supersampled then box-filtered."""
        from ..preview.render import over_background, read_rgba
        self.draw(camera, size, supersample)
        img = read_rgba(self.r.framebuffer((size[0] * supersample, size[1] * supersample)), copy=False)
        img = img.reshape(size[1], supersample, size[0], supersample, 4).mean(axis=(1, 3), dtype=np.float32)
        return over_background(img, background)
