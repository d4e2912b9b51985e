"""The moderngl render delegate: handed a context (headless EGL or a window), owns none.

Draws the skin, then the fins near the silhouette, then all shells in one instanced call per
mesh (gl_InstanceID = layer), blended and depth-tested (see ModernGLRenderDelegate for why in
this order and which write depth). Everything is placed relative to
the camera (model translation minus the eye, in float64 on the CPU), so far-away assets keep
their precision in float32.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from ..mesh.vectors import unit
from .clusters import cluster_triangles, visible_clusters
from .geometry import silhouette_fins
from .index import FurMeshPrim
from .programs import ALL, program_sources


@dataclass(frozen=True)
class RenderOptions:
    shells: int | None = None        # drawn layers (None: fur:shellCount); never more than the texture's
    fins: bool = True
    fur: bool = True                 # False: the bald skin only
    fur_length: float | None = None  # override fur:length (a uniform)
    fin_fade: tuple = (0.2, 0.45)    # |dot(edge normal, view)| where fins are full / gone
    skin_darken: float = 0.6
    lod: bool = False                # shells from the fur's projected length; fins only if it shows
    # LOD: within its stated error bound over the bench's camera path on spot's default asset and
    # its short preset at 512x512, and the report's sparse long fur at 320x320 (docs/benchmarks/lod.md).
    # A shell per 4 px, tuned on the last alone, erred +23% RMSE and +43% DSSIM on the first; a shell
    # per 2.5 px, +12% and +25% on the short fur
    lod_pixels_per_shell: float = 2.0
    lod_min_shells: int = 3
    lod_even: bool = True            # LOD draws shell counts that divide the texture's layers (even slabs)
    lod_fin_pixels: float = 1.0      # LOD draws no fins where the fur projects shorter than this
    oblique: bool = True             # shells' opacity follows the slab's projected hair area
    fin_cull: bool = True            # draw only the fins near the silhouette (same image, less work)
    # LOD draws the coarsest level of detail whose error is under this on screen. The error is the
    # simplifier's, of the surface's position alone: at 0.5 px, level 1's larger triangles lit
    # spot's hairs otherwise (its normals interpolated over them) and that frame erred half as much
    # again against the strands (lod.md)
    lod_error_pixels: float = 0.25
    lod_subpixel: float = 1.0        # LOD draws fur shorter than this on screen as the skin with its mean look
    specialize: bool = True          # programs with only the features each asset uses (False: the general ones)
    cull: bool = True                # skip the shells of clusters facing away or off screen (same picture)


def even_shells(want: int, layers: int, full: int) -> int:
    """The fewest shells, at least `want` (and at most `full`), that divide the texture's `layers`:
    each shell then draws one layer at its own height and stands for an equal slab. Counts that do
    not divide them draw unevenly spaced layers, which erred up to a quarter more than the divisors next to
    them (6 of 16 against 4, 10 against 8; docs/benchmarks/lod.md). `full` where none does."""
    for n in range(max(int(want), 1), int(full) + 1):
        if layers % n == 0:
            return n
    return int(full)


class Unit(IntEnum):
    """Texture units, one per sampler the programs declare."""

    ALBEDO = 0       # u_albedo: every program
    SHELL_A = 1      # u_shell_a: dir.xyz, opacity
    SHELL_B = 2      # u_shell_b: src.st, thinning, coverage
    FIN_A = 3        # u_fin_a: dir.xyz, opacity
    FIN_B = 4        # u_fin_b: src.u, thinning, coverage


SAMPLERS = {"albedo": ("u_albedo", Unit.ALBEDO), "shell_a": ("u_shell_a", Unit.SHELL_A),
            "shell_b": ("u_shell_b", Unit.SHELL_B), "fin_a": ("u_fin_a", Unit.FIN_A), "fin_b": ("u_fin_b", Unit.FIN_B)}


@dataclass(frozen=True)
class Lighting:
    """The preview's lights: directions in camera space (right, up, towards the camera), colours
    scene-linear. The same rig lights skin, shells, fins and the strand reference."""

    key_dir: tuple = (-0.45, 0.65, 0.6)
    key_color: tuple = (2.3, 2.2, 2.05)
    fill_dir: tuple = (0.7, 0.05, 0.45)
    fill_color: tuple = (0.45, 0.5, 0.6)
    ambient: tuple = (0.14, 0.14, 0.16)

    def uniforms(self, camera) -> dict:
        """The programs' light uniforms for a camera (world-space unit directions)."""
        r, u, f = camera.basis()

        def world(d):
            v = r * d[0] + u * d[1] - f * d[2]
            return unit(v).astype(np.float32)
        c = lambda x: np.asarray(x, np.float32)  # noqa: E731
        return {"u_key_dir": world(self.key_dir), "u_key_color": c(self.key_color),
                "u_fill_dir": world(self.fill_dir), "u_fill_color": c(self.fill_color),
                "u_ambient": c(self.ambient)}


LIGHTING = Lighting()


def set_uniforms(prog, values: dict) -> None:
    """Set the uniforms a program declares (others are skipped: the compiler drops unused ones)."""
    for name, value in values.items():
        if name in prog:
            u = prog[name]
            if isinstance(value, np.ndarray):
                u.write(np.ascontiguousarray(value, np.float32))
            else:
                u.value = value


def depth_writes(ctx, on: bool) -> None:
    """Depth writes on or off for the bound framebuffer. moderngl keeps the depth mask on the
    framebuffer (a `ctx.depth_mask` attribute would be silently ignored)."""
    ctx.fbo.depth_mask = on


def camera_relative_model(transform: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """(4, 4) float32, GL (column-major) order: the model matrix with its translation taken
    relative to the eye in float64, so far-away assets keep their precision in float32."""
    m = transform.copy()
    m[:3, 3] -= eye
    return m.T.astype(np.float32)


@dataclass(frozen=True)
class Frame:
    """What every pass of one frame shares."""

    camera: object
    size: tuple
    opts: "RenderOptions"
    time: float
    common: dict             # uniforms every program takes: view-projection, eye, lights


PER_POINT = {"stiffness": "1f", "comb": "3f", "length_scale": "1f"}   # motion and grooming, per point

# Each program's vertex attributes: (buffer, format, attribute), and its index buffer. The
# browser viewer is given the same table, so the two renderers bind the same arrays.
ATTRIBUTES = {
    "skin": (("position", "3f", "in_position"), ("normal", "3f", "in_normal"), ("st", "2f", "in_texcoord_0")),
    "shell": (("position", "3f", "in_position"), ("normal", "3f", "in_normal"), ("tangent", "4f", "in_tangent"),
              ("st", "2f", "in_texcoord_0"), ("fur_st", "2f", "in_texcoord_1"), ("jacobian", "4f", "in_st_jacobian"),
              *((k, f, "in_" + k) for k, f in PER_POINT.items())),
    "fin": (("fin_position", "3f", "in_position"), ("fin_normal", "3f", "in_normal"),
            ("fin_edge_normal", "3f", "in_edge_normal"), ("fin_edge_dir", "3f", "in_edge_dir"),
            ("fin_fin_uv", "2f", "in_fin_uv"), ("fin_albedo_st", "2f", "in_albedo_st"), ("fin_dudv", "2f", "in_dudv"),
            *(("fin_" + k, f, "in_" + k) for k, f in PER_POINT.items())),
}
INDEX_BUFFER = {"skin": "index", "shell": "index", "fin": "fin_index"}



class GLFurMesh(FurMeshPrim):
    """GPU resources of one fur mesh: buffers, textures and the vertex arrays over them."""

    def __init__(self, delegate, path):
        super().__init__(path)
        self.d = delegate
        self.ctx = delegate.ctx
        self.buf = {}
        self.tex = {}
        self.vao = {}
        self.layers = 1
        self.fins_drawn = 0
        self.drawn_features = ALL
        self.subpixel = False
        self.level_drawn = 0

    def _buffer(self, key, data):
        data = np.ascontiguousarray(data)     # moderngl reads the array's own memory: no bytes copy
        b = self.buf.get(key)
        if b is not None and b.size == data.nbytes:
            b.write(data)                     # same size: update in place
        else:
            if b is not None:
                b.release()
            self.buf[key] = self.ctx.buffer(data)
            self._drop_vaos()

    def _drop_vaos(self):
        for v in self.vao.values():
            v.release()
        self.vao = {}

    def upload_topology(self, st, fur_st, jacobian, tris):
        self._buffer("st", st.astype(np.float32))
        self._buffer("fur_st", fur_st.astype(np.float32))
        self._buffer("jacobian", jacobian.astype(np.float32))
        self._buffer("index", tris.astype(np.uint32))
        self._buffer("shell_index", tris.astype(np.uint32))     # the culled shells' list, rewritten per frame
        self.n_index = tris.size

    def upload_points(self, positions, normals, tangents, per_point):
        self._buffer("position", positions)
        self._buffer("normal", normals)
        self._buffer("tangent", tangents)
        for k in PER_POINT:                  # stiffness, comb, length_scale
            self._buffer(k, per_point[k])

    def upload_fins(self, static):
        for k in ("fin_uv", "albedo_st", "dudv"):
            self._buffer("fin_" + k, static[k])
        self._buffer("fin_index", static["index"])
        self.n_fin_index = static["index"].size

    def upload_fin_points(self, arrays):
        for k in ("position", "normal", "edge_normal", "edge_dir", *PER_POINT):
            self._buffer("fin_" + k, arrays[k].astype(np.float32))

    def upload_levels(self, levels):
        """Each coarser level's index list and fin arrays (buffers KEY@k, k = 1, 2, ...)."""
        for k, lv in enumerate(levels, 1):
            self._buffer(f"index@{k}", lv.tris.astype(np.uint32))
            for key in ("fin_uv", "albedo_st", "dudv"):
                self._buffer(f"fin_{key}@{k}", lv.fin_static[key])
            self._buffer(f"fin_index@{k}", lv.fin_static["index"])
            for key in ("position", "normal", "edge_normal", "edge_dir", *PER_POINT):
                self._buffer(f"fin_{key}@{k}", lv.fin_points[key].astype(np.float32))

    def _texture(self, key, pixels, repeat: tuple, array: bool = False):
        """A half-float RGBA texture (or 2D array: layers never mix in the mip chain), mipmapped."""
        ctx = self.ctx
        data = np.ascontiguousarray(pixels).astype("f2").tobytes()
        if array:
            L, H, W, _ = pixels.shape
            tx = ctx.texture_array((W, H, L), 4, data, dtype="f2")
        else:
            tx = ctx.texture((pixels.shape[1], pixels.shape[0]), 4, data, dtype="f2")
        tx.build_mipmaps()
        tx.repeat_x, tx.repeat_y = repeat
        tx.filter = (ctx.LINEAR_MIPMAP_LINEAR, ctx.LINEAR)
        self.tex[key] = tx

    def upload_textures(self, t):
        for tx in self.tex.values():
            tx.release()
        # files are in picture order (row 0 = top, t near 1); GL's row 0 is t = 0
        sh = t["shells"][:, ::-1]
        self.layers = sh.shape[0]
        self._texture("shell_a", sh[..., 0:4], (True, True), array=True)
        self._texture("shell_b", sh[..., 4:8], (True, True), array=True)
        fn = t["fins"][::-1]
        self._texture("fin_a", fn[..., 0:4], (True, False))
        self._texture("fin_b", np.concatenate([fn[..., 4:7], np.zeros_like(fn[..., :1])], -1), (True, False))
        self._texture("albedo", t["albedo"][::-1], (False, False))

    def set_params(self, params):
        self.params = params          # uniforms, set at draw time: nothing to upload

    def set_transform(self, m):
        self.transform = m

    def bind(self, prog, *keys) -> None:
        """Bind this mesh's textures to their units and point the program's samplers at them."""
        for k in keys:
            name, unit = SAMPLERS[k]
            self.tex[k].use(int(unit))
            set_uniforms(prog, {name: int(unit)})

    def _vertex_array(self, prog, content, index):
        """A vertex array of the attributes the program declares (the compiler drops unused ones)."""
        return self.ctx.vertex_array(prog, [c for c in content if c[2] in prog], index, index_element_size=4)

    def vertex_arrays(self) -> dict:
        """{'skin', 'shell', 'fin'?}: vertex arrays over the current buffers (made once per upload)."""
        if self.vao:
            return self.vao
        b = self.buf
        for name, attrs in ATTRIBUTES.items():
            index = INDEX_BUFFER[name]
            if name == "fin" and not ("fin_index" in b and self.n_fin_index):
                continue
            self.vao[name] = self._vertex_array(self.d.program(name, self.drawn_features),
                                                [(b[k], f, a) for k, f, a in attrs], b[index])
        self.vao["shell_culled"] = self._vertex_array(self.d.program("shell", self.drawn_features),
                                                      [(b[k], f, a) for k, f, a in ATTRIBUTES["shell"]], b["shell_index"])
        for lv in range(1, len(self.levels) + 1):        # the levels: their own index lists and fins
            at = lambda key: b.get(f"{key}@{lv}", b.get(key))  # noqa: E731
            self.vao[f"shell@{lv}"] = self._vertex_array(self.d.program("shell", self.drawn_features),
                                                         [(b[k], f, a) for k, f, a in ATTRIBUTES["shell"]], b[f"index@{lv}"])
            if self.levels[lv - 1].fin_static["index"].size:
                self.vao[f"fin@{lv}"] = self._vertex_array(self.d.program("fin", self.drawn_features),
                                                           [(at(k), f, a) for k, f, a in ATTRIBUTES["fin"]],
                                                           b[f"fin_index@{lv}"])
        return self.vao

    def select_clusters(self, keep: np.ndarray) -> int:
        """Write the kept clusters' triangles (keep: (k,) bool) to the front of the shell index
        buffer; returns the index count to draw."""
        idx = cluster_triangles(self.clusters, self.tris, keep)
        self.buf["shell_index"].write(np.ascontiguousarray(idx))
        self.clusters_drawn = int(np.count_nonzero(keep))
        self.shell_triangles_drawn = idx.size // 3
        return idx.size

    def use_features(self, features: frozenset) -> None:
        """Draw with the programs of these features (new vertex arrays where they change)."""
        if features != getattr(self, "drawn_features", None):
            self._drop_vaos()
            self.drawn_features = features

    def albedo_uniform(self) -> np.ndarray:
        """u_albedo_value: the constant albedo as the half-float texture holds it (zeros where the
        albedo varies: the programs then fetch it)."""
        v = self.albedo_value if self.albedo_value is not None else np.zeros(4, np.float32)
        return np.asarray(v, np.float16).astype(np.float32)

    def select_fins(self, keep: np.ndarray, level: int = 0) -> int:
        """Write the index list of the fins `keep` (k,) (of a level, 0: the mesh's own) to the
        front of its full-size index buffer; returns the index count to draw."""
        idx = ((keep * 4).astype(np.uint32)[:, None] + np.array([0, 1, 2, 0, 2, 3], np.uint32)).ravel()
        self.buf["fin_index" if level == 0 else f"fin_index@{level}"].write(idx)
        self.fins_drawn = len(keep)
        return idx.size

    def release(self):
        self._drop_vaos()
        for x in list(self.buf.values()) + list(self.tex.values()):
            x.release()
        self.buf, self.tex = {}, {}


class ModernGLRenderDelegate:
    """Renders fur meshes with the shell, fin and skin programs into the bound framebuffer.

    A frame is three passes, all depth-tested: the opaque skin (depth written); the fins near
    the silhouette, blended premultiplied with depth writes off; then the shells (one instanced
    draw per mesh, inner to outer), blended with depth writes on, so a layer's hair hides the
    farther layers' where shells wrap round the surface. Measured against the real strands on
    spot (docs/benchmarks/passes.md), this order errs 18% less (RMSE and DSSIM) than fins last with no
    depth writes, which shows the far side's outer shells through the near side's inner ones.
    """

    PROGRAMS = ("skin", "shell", "fin")

    def __init__(self, ctx, lighting: Lighting = LIGHTING, sources: dict | None = None):
        """sources : optional {program name: (vertex, fragment)} in place of the shipped ones
        (the bench's fill-floor programs)."""
        self.ctx = ctx
        self.lighting = lighting
        self.prims: list[GLFurMesh] = []
        self.sources = sources or {}
        self.programs = {}               # (name, features): compiled on first use

    def program(self, name: str, features: frozenset):
        """The program `name` compiled with `features` (programs.FEATURES), cached. Programs
        given as sources (the bench's) are used whatever the features."""
        key = (name, frozenset(features) if name not in self.sources else ALL)
        if key not in self.programs:
            vs, fs = self.sources.get(name) or program_sources(f"{name}.glsl", features=key[1])
            self.programs[key] = self.ctx.program(vertex_shader=vs, fragment_shader=fs)
        return self.programs[key]

    def create_rprim(self, path):
        p = GLFurMesh(self, path)
        self.prims.append(p)
        return p

    def commit_resources(self):
        for p in self.prims:
            p.use_features(p.features())
            p.vertex_arrays()

    def prepare(self, frame: "Frame") -> None:
        """What each prim draws this frame, decided once for every pass: its programs (its own
        features, or all where not specializing), whether its fur is under a pixel, its level."""
        opts = frame.opts
        for p in self.prims:
            p.use_features(p.features() if opts.specialize else ALL)
            p.subpixel = self.subpixel(p, frame.camera, frame.size, opts)
            p.level_drawn = 0 if p.subpixel else self.level_for(p, frame.camera, frame.size, opts)

    def lights(self, camera) -> dict:
        return self.lighting.uniforms(camera)

    # -- measures the passes use (public: LOD tests and the bench read them) ----------------
    @staticmethod
    def fur_length(prim, opts: RenderOptions) -> float:
        """The drawn fur length: the option's override, else fur:length."""
        return opts.fur_length if opts.fur_length is not None else prim.params.length

    @staticmethod
    def centre_pixel_size(prim, camera, size) -> float:
        """The world size of a pixel at the prim's centre (where LOD measures)."""
        centre = prim.transform[:3, :3] @ prim.centre + prim.transform[:3, 3]
        return camera.pixel_size(max(float(np.linalg.norm(centre - camera.eye)), 1e-9), size[1])

    def projected_fur_pixels(self, prim, camera, size, opts: RenderOptions) -> float:
        """The fur length in pixels at the prim's centre (the LOD measure)."""
        px = abs(float(self.fur_length(prim, opts))) / self.centre_pixel_size(prim, camera, size)
        return px if np.isfinite(px) else 0.0

    def subpixel(self, prim, camera, size, opts: RenderOptions) -> bool:
        """With LOD, whether the whole fur projects under opts.lod_subpixel pixels: then no shell
        or fin is drawn, and the skin takes the fur's mean look (skin_tint)."""
        return bool(opts.lod and opts.fur and self.projected_fur_pixels(prim, camera, size, opts) < opts.lod_subpixel)

    def skin_look(self, prim, opts: RenderOptions, subpixel: bool) -> dict:
        """The skin program's look: the skin seen through the fur's roots; or, for sub-pixel fur,
        the fur's mean look: the shells' hair shading along the normal where the fur covers
        (fur_coverage), the dark skin between, at the fur's mean height (so the silhouette grows
        as the fur's does)."""
        look = {"u_skin_darken": float(opts.skin_darken), "u_skin_lift": 0.0, "u_fur_look": 0.0,
                "u_spec_exp": float(prim.params.specular_exponent)}
        if subpixel:
            c = float(prim.coverage)
            look.update(u_fur_look=c, u_skin_lift=c * abs(float(self.fur_length(prim, opts))))
        return look

    def level_for(self, prim, camera, size, opts: RenderOptions) -> int:
        """The level of detail drawn (0: the mesh's own faces): with LOD, the coarsest whose
        error, projected at the prim's centre, is under opts.lod_error_pixels."""
        if not (opts.lod and prim.levels):
            return 0
        scale = float(np.linalg.norm(prim.transform[:3, :3], axis=0).max())
        px = self.centre_pixel_size(prim, camera, size)
        best = 0
        for k, lv in enumerate(prim.levels, 1):
            if np.isfinite(px) and px > 0 and lv.error * scale / px <= opts.lod_error_pixels:
                best = k
        return best

    def shells_for(self, prim, camera, size, opts: RenderOptions) -> int:
        """Drawn shell count: the option, or LOD from the fur's projected length in pixels."""
        full = min(prim.params.shell_count, prim.layers)
        if opts.shells is not None:
            return int(np.clip(opts.shells, 1, full))
        if not opts.lod:
            return full
        px = self.projected_fur_pixels(prim, camera, size, opts)
        n = int(np.clip(np.ceil(px / max(opts.lod_pixels_per_shell, 1e-6)), min(max(opts.lod_min_shells, 1), full), full))
        return even_shells(n, prim.layers, full) if opts.lod_even else n

    @staticmethod
    def slab_ratio(prim, n: int, opts: RenderOptions) -> float:
        """2 h / (pi r): a hair piece of the slab one shell stands for (height h = fur length / n,
        radius r) seen at angle theta covers (1 + ratio tan theta) times its cross-section, the
        disk the shell texture holds. 0 (no correction) where the hair radius is unknown."""
        length = ModernGLRenderDelegate.fur_length(prim, opts)
        r = prim.params.hair_radius
        if not (r > 0 and np.isfinite(length) and length > 0):
            return 0.0
        return float(min(2.0 * length / max(n, 1) / (np.pi * r), 1e4))

    @staticmethod
    def motion_uniforms(p, time: float) -> dict:
        """Motion uniforms; values the validator would flag (NaN, Inf) become 'still' here, so
        a bad asset shows unmoving fur, never NaN pixels."""
        q = p.params
        vec = lambda v: np.nan_to_num(np.asarray(v, np.float32), nan=0.0, posinf=0.0, neginf=0.0)  # noqa: E731
        num = lambda v, d: float(v) if np.isfinite(v) else d  # noqa: E731
        return {"u_gravity": vec(q.gravity), "u_wind": vec(q.wind),
                "u_gust": float(np.clip(num(q.wind_gustiness, 0.0), 0, 1)),
                "u_wind_freq": num(q.wind_frequency, 1.0),
                "u_wind_scale": float(getattr(p, "wind_scale", 1.0)), "u_time": num(time, 0.0)}

    def fur_uniforms(self, p, frame: Frame) -> dict:
        """Uniforms the shell and fin programs share: they must place hairs identically."""
        return {**frame.common, **self.motion_uniforms(p, frame.time),
                "u_model": camera_relative_model(p.transform, frame.camera.eye), "u_albedo_value": p.albedo_uniform(),
                "u_fur_length": float(self.fur_length(p, frame.opts)),
                "u_density": float(p.params.density), "u_spec_exp": float(p.params.specular_exponent)}

    # -- the frame ----------------------------------------------------------------------------
    def render(self, camera, size, opts: RenderOptions = RenderOptions(), time: float = 0.0) -> dict:
        """Draw every prim into the bound framebuffer at `time` (seconds, for wind gusts).
        Returns {path: shells drawn}."""
        w, h = size
        vp = camera.projection(w / h) @ camera.view_rotation()
        frame = Frame(camera, tuple(size), opts, time,
                      {"u_view_proj": vp.T, "u_eye": np.zeros(3, np.float32), **self.lights(camera)})
        self.prepare(frame)
        self.skin_pass(frame)
        drawn = {}
        if opts.fur:
            ctx = self.ctx
            ctx.enable(ctx.BLEND)
            ctx.blend_func = ctx.ONE, ctx.ONE_MINUS_SRC_ALPHA     # premultiplied
            if opts.fins:
                depth_writes(ctx, False)      # fins hide nothing: the shells blend over them
                self.fin_pass(frame)
            depth_writes(ctx, True)           # each shell hides the farther layers drawn after it
            drawn = self.shell_pass(frame)
            ctx.disable(ctx.BLEND)
        return drawn

    def skin_pass(self, frame: Frame) -> None:
        """The opaque bald skin, depth written: the fur is tested against it."""
        ctx = self.ctx
        ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        depth_writes(ctx, True)
        ctx.disable(ctx.BLEND)
        for p in self.prims:
            prog = self.program("skin", p.drawn_features)
            set_uniforms(prog, {**frame.common, "u_model": camera_relative_model(p.transform, frame.camera.eye),
                                **self.skin_look(p, frame.opts, p.subpixel), "u_albedo_value": p.albedo_uniform()})
            p.bind(prog, "albedo")
            p.vertex_arrays()["skin"].render()

    def shell_pass(self, frame: Frame) -> dict:
        """All shells of each mesh in one instanced draw (gl_InstanceID = layer), back faces
        culled. Returns {path: shells drawn}."""
        ctx, opts = self.ctx, frame.opts
        ctx.enable(ctx.CULL_FACE)
        drawn = {}
        for p in self.prims:
            if p.subpixel:                    # fur under a pixel: the skin carries its look
                drawn[p.path] = 0
                p.clusters_drawn = p.shell_triangles_drawn = 0
                continue
            prog = self.program("shell", p.drawn_features)
            n = self.shells_for(p, frame.camera, frame.size, opts)
            drawn[p.path] = n
            set_uniforms(prog, {**self.fur_uniforms(p, frame), "u_shells": n, "u_layers": p.layers,
                                "u_tiling": float(p.params.tiling),
                                "u_slab": self.slab_ratio(p, n, opts) if opts.oblique else 0.0})
            p.bind(prog, "albedo", "shell_a", "shell_b")
            level = p.level_drawn
            if level:                         # a coarser level: its own faces, all of them
                p.clusters_drawn, p.shell_triangles_drawn = 0, len(p.levels[level - 1].tris)
                p.vertex_arrays()[f"shell@{level}"].render(instances=n)
            elif opts.cull:
                keep = visible_clusters(p.clusters, p.transform, frame.camera.eye, frame.common["u_view_proj"].T,
                                        abs(float(self.fur_length(p, opts))), facing="FUR_BEND" not in p.features())
                count = p.select_clusters(keep)
                if count:
                    p.vertex_arrays()["shell_culled"].render(vertices=count, instances=n)
            else:
                p.clusters_drawn, p.shell_triangles_drawn = len(p.clusters), len(p.tris)
                p.vertex_arrays()["shell"].render(instances=n)
        return drawn

    def fin_pass(self, frame: Frame) -> None:
        """The fins near the silhouette (chosen on the CPU each frame), both sides drawn; none
        where LOD finds the fur too short on screen."""
        ctx, opts = self.ctx, frame.opts
        ctx.disable(ctx.CULL_FACE)
        for p in self.prims:
            prog = self.program("fin", p.drawn_features)
            if "fin" not in p.vertex_arrays():
                continue
            if p.subpixel or (opts.lod and self.projected_fur_pixels(p, frame.camera, frame.size, opts)
                                < opts.lod_fin_pixels):
                p.fins_drawn = 0
                continue
            level = p.level_drawn
            src = p if level == 0 else p.levels[level - 1]
            vao = p.vertex_arrays().get("fin" if level == 0 else f"fin@{level}")
            if vao is None:
                p.fins_drawn = 0
                continue
            keep = (silhouette_fins(src.fin_centre, src.fin_normal, src.fin_half, p.transform, frame.camera.eye,
                                    abs(float(self.fur_length(p, opts))), float(opts.fin_fade[1]))
                    if opts.fin_cull else np.arange(len(src.fin_centre)))
            n_index = p.select_fins(keep, level)
            if n_index == 0:
                continue
            set_uniforms(prog, {**self.fur_uniforms(p, frame), "u_fade": np.array(opts.fin_fade, np.float32)})
            p.bind(prog, "albedo", "fin_a", "fin_b")
            vao.render(vertices=n_index)

    def release(self):
        for p in self.prims:
            p.release()
        for pr in self.programs.values():
            pr.release()
