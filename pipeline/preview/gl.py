"""The moderngl render delegate: handed a context (headless EGL or a window), owns none.

Draws the skin, then all shells in one instanced call per mesh (gl_InstanceID = layer), then
the fins, blended with depth test on and depth writes off. Everything is placed relative to
the camera (model translation minus the eye, in float64 on the CPU), so far-away assets keep
their precision in float32.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import numpy as np

from .geometry import silhouette_fins
from .index import FurMeshPrim

def shader_source(name: str) -> str:
    return resources.files("furpipe.shaders").joinpath(name).read_text()


def program_sources(name: str) -> tuple[str, str]:
    """(vertex, fragment) sources of one program file (moderngl resolves #include itself)."""
    version, _, body = shader_source(name).partition("\n")
    return (f"{version}\n#define VERTEX_SHADER\n{body}", f"{version}\n#define FRAGMENT_SHADER\n{body}")


@dataclass(frozen=True)
class RenderOptions:
    shells: int | None = None        # drawn layers (None: fur:shellCount); never more than the texture's
    fins: bool = True
    fur: bool = True                 # False: the bald skin only
    fur_length: float | None = None  # override fur:length (a uniform)
    fin_fade: tuple = (0.2, 0.45)    # |dot(edge normal, view)| where fins are full / gone
    skin_darken: float = 0.6
    lod: bool = False                # shells from the fur's projected length; fins only if it shows
    lod_pixels_per_shell: float = 4.0  # from docs/benchmarks: the fastest LOD within its stated error bound
    lod_min_shells: int = 3
    lod_fin_pixels: float = 4.0      # LOD draws no fins where the fur projects shorter than this
    oblique: bool = True             # shells' opacity follows the slab's projected hair area
    fin_cull: bool = True            # draw only the fins near the silhouette (same image, less work)


class GLFurMesh(FurMeshPrim):
    def __init__(self, delegate, path):
        super().__init__(path)
        self.d = delegate
        self.ctx = delegate.ctx
        self.buf = {}
        self.tex = {}
        self.vao = {}
        self.layers = 1

    def _buffer(self, key, data):
        data = np.ascontiguousarray(data)
        b = self.buf.get(key)
        if b is not None and b.size == data.nbytes:
            b.write(data.tobytes())          # same size: update in place
        else:
            if b is not None:
                b.release()
            self.buf[key] = self.ctx.buffer(data.tobytes())
            self._drop_vaos()

    def _drop_vaos(self):
        for v in self.vao.values():
            v.release()
        self.vao = {}

    def upload_topology(self, st, tris):
        self._buffer("st", st.astype(np.float32))
        self._buffer("index", tris.astype(np.uint32))
        self.n_index = tris.size

    def upload_points(self, positions, normals, tangents, stiffness):
        self._buffer("position", positions)
        self._buffer("normal", normals)
        self._buffer("tangent", tangents)
        self._buffer("stiffness", stiffness)

    def upload_fins(self, static):
        for k in ("fin_uv", "albedo_st", "dudv"):
            self._buffer("fin_" + k, static[k])
        self._buffer("fin_index", static["index"])
        self.n_fin_index = static["index"].size

    def upload_fin_points(self, arrays):
        for k in ("position", "normal", "edge_normal", "edge_dir", "stiffness"):
            self._buffer("fin_" + k, arrays[k].astype(np.float32))

    def upload_textures(self, t):
        ctx = self.ctx
        for tx in self.tex.values():
            tx.release()
        # files are in picture order (row 0 = top, t near 1); GL's row 0 is t = 0
        sh = np.ascontiguousarray(t["shells"][:, ::-1])
        L, H, W, _ = sh.shape
        self.layers = L
        for key, sl in (("shell_a", slice(0, 4)), ("shell_b", slice(4, 8))):
            tx = ctx.texture_array((W, H, L), 4, np.ascontiguousarray(sh[..., sl]).astype("f2").tobytes(), dtype="f2")
            tx.build_mipmaps()
            tx.repeat_x = tx.repeat_y = True
            tx.filter = (ctx.LINEAR_MIPMAP_LINEAR, ctx.LINEAR)
            self.tex[key] = tx
        fn = np.ascontiguousarray(t["fins"][::-1])
        fb = np.concatenate([fn[..., 4:7], np.zeros_like(fn[..., :1])], -1)
        for key, arr in (("fin_a", fn[..., 0:4]), ("fin_b", fb)):
            tx = ctx.texture((fn.shape[1], fn.shape[0]), 4, np.ascontiguousarray(arr).astype("f2").tobytes(), dtype="f2")
            tx.build_mipmaps()
            tx.repeat_x, tx.repeat_y = True, False
            tx.filter = (ctx.LINEAR_MIPMAP_LINEAR, ctx.LINEAR)
            self.tex[key] = tx
        al = np.ascontiguousarray(t["albedo"][::-1])
        tx = ctx.texture((al.shape[1], al.shape[0]), 4, al.astype("f2").tobytes(), dtype="f2")
        tx.build_mipmaps()
        tx.repeat_x = tx.repeat_y = False
        tx.filter = (ctx.LINEAR_MIPMAP_LINEAR, ctx.LINEAR)
        self.tex["albedo"] = tx

    def set_params(self, params):
        self.params = params          # uniforms, set at draw time: nothing to upload

    def set_transform(self, m):
        self.transform = m

    def _vaos(self):
        if self.vao:
            return self.vao
        b, d = self.buf, self.d
        self.vao["skin"] = self.ctx.vertex_array(d.prog["skin"], [
            (b["position"], "3f", "in_position"), (b["normal"], "3f", "in_normal"),
            (b["st"], "2f", "in_texcoord_0")], b["index"], index_element_size=4)
        self.vao["shell"] = self.ctx.vertex_array(d.prog["shell"], [
            (b["position"], "3f", "in_position"), (b["normal"], "3f", "in_normal"),
            (b["tangent"], "4f", "in_tangent"), (b["st"], "2f", "in_texcoord_0"),
            (b["stiffness"], "1f", "in_stiffness")], b["index"], index_element_size=4)
        if "fin_index" in b and self.n_fin_index:
            self.vao["fin"] = self.ctx.vertex_array(d.prog["fin"], [
                (b["fin_position"], "3f", "in_position"), (b["fin_normal"], "3f", "in_normal"),
                (b["fin_edge_normal"], "3f", "in_edge_normal"), (b["fin_edge_dir"], "3f", "in_edge_dir"),
                (b["fin_fin_uv"], "2f", "in_fin_uv"), (b["fin_albedo_st"], "2f", "in_albedo_st"),
                (b["fin_dudv"], "2f", "in_dudv"), (b["fin_stiffness"], "1f", "in_stiffness")],
                b["fin_index"], index_element_size=4)
        return self.vao

    def release(self):
        self._drop_vaos()
        for x in list(self.buf.values()) + list(self.tex.values()):
            x.release()
        self.buf, self.tex = {}, {}


def _set(prog, name, value):
    if name in prog:
        u = prog[name]
        if isinstance(value, np.ndarray):
            u.write(np.ascontiguousarray(value, np.float32).tobytes())
        else:
            u.value = value


class ModernGLRenderDelegate:
    """Renders fur meshes with the shell, fin and skin programs into the bound framebuffer."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.prims: list[GLFurMesh] = []
        self.prog = {}
        ctx.includes["common.glsl"] = shader_source("common.glsl")
        for name in ("skin", "shell", "fin"):
            vs, fs = program_sources(f"{name}.glsl")
            self.prog[name] = ctx.program(vertex_shader=vs, fragment_shader=fs)

    def create_rprim(self, path):
        p = GLFurMesh(self, path)
        self.prims.append(p)
        return p

    def commit_resources(self):
        for p in self.prims:
            p._vaos()

    def lights(self, camera):
        r, u, f = camera.basis()
        to_cam = -f

        def d(x, y, z):
            v = r * x + u * y + to_cam * z
            return (v / np.linalg.norm(v)).astype(np.float32)
        return {"u_key_dir": d(-0.45, 0.65, 0.6), "u_key_color": np.array([2.3, 2.2, 2.05], np.float32),
                "u_fill_dir": d(0.7, 0.05, 0.45), "u_fill_color": np.array([0.45, 0.5, 0.6], np.float32),
                "u_ambient": np.array([0.14, 0.14, 0.16], np.float32)}

    @staticmethod
    def fur_length(prim, opts: RenderOptions) -> float:
        """The drawn fur length: the option's override, else fur:length."""
        return opts.fur_length if opts.fur_length is not None else prim.params["length"]

    def projected_fur_pixels(self, prim, camera, size, opts: RenderOptions) -> float:
        """The fur length in pixels at the prim's centre (the LOD measure)."""
        length = self.fur_length(prim, opts)
        centre = prim.transform[:3, :3] @ prim.centre + prim.transform[:3, 3]
        dist = max(float(np.linalg.norm(centre - camera.eye)), 1e-9)
        px = abs(float(length)) / (2 * dist * np.tan(np.radians(camera.fov_y) / 2)) * size[1]
        return px if np.isfinite(px) else 0.0

    def shells_for(self, prim, camera, size, opts: RenderOptions) -> int:
        """Drawn shell count: the option, or LOD from the fur's projected length in pixels."""
        full = min(prim.params["shell_count"], prim.layers)
        if opts.shells is not None:
            return int(np.clip(opts.shells, 1, full))
        if not opts.lod:
            return full
        px = self.projected_fur_pixels(prim, camera, size, opts)
        n = np.ceil(px / max(opts.lod_pixels_per_shell, 1e-6))
        return int(np.clip(n, min(max(opts.lod_min_shells, 1), full), full))

    @staticmethod
    def slab_ratio(prim, n: int, opts: RenderOptions) -> float:
        """2 h / (pi r): a hair piece of the slab one shell stands for (height h = fur length / n,
        radius r) seen at angle theta covers (1 + ratio tan theta) times its cross-section, the
        disk the shell texture holds. 0 (no correction) where the hair radius is unknown."""
        length = ModernGLRenderDelegate.fur_length(prim, opts)
        r = prim.params.get("hair_radius", 0.0)
        if not (r > 0 and np.isfinite(length) and length > 0):
            return 0.0
        return float(min(2.0 * length / max(n, 1) / (np.pi * r), 1e4))

    def _motion(self, p, time: float) -> dict:
        """Motion uniforms; values the validator would flag (NaN, Inf) become 'still' here, so
        a bad asset shows unmoving fur, never NaN pixels."""
        q = p.params
        vec = lambda v: np.nan_to_num(np.asarray(v, np.float32), nan=0.0, posinf=0.0, neginf=0.0)  # noqa: E731
        num = lambda v, d: float(v) if np.isfinite(v) else d  # noqa: E731
        return {"u_gravity": vec(q.get("gravity", (0, 0, 0))), "u_wind": vec(q.get("wind", (0, 0, 0))),
                "u_gust": float(np.clip(num(q.get("gustiness", 0.0), 0.0), 0, 1)),
                "u_wind_freq": num(q.get("wind_frequency", 1.0), 1.0),
                "u_wind_scale": float(getattr(p, "wind_scale", 1.0)), "u_time": num(time, 0.0)}

    def _fur_uniforms(self, p, opts: RenderOptions, time: float, common: dict) -> dict:
        """Uniforms the shell and fin programs share: they must place hairs identically."""
        length = self.fur_length(p, opts)
        return {**common, **self._motion(p, time), "u_model": p._model, "u_fur_length": float(length),
                "u_density": float(p.params["density"]), "u_spec_exp": float(p.params["specular_exponent"])}

    def render(self, camera, size, opts: RenderOptions = RenderOptions(), time: float = 0.0) -> dict:
        """Draw every prim into the bound framebuffer at `time` (seconds, for wind gusts).
        Returns {path: shells drawn}."""
        ctx = self.ctx
        w, h = size
        vp = camera.projection(w / h) @ camera.view_rotation()
        common = {"u_view_proj": vp.T, "u_eye": np.zeros(3, np.float32), **self.lights(camera)}
        drawn = {}
        ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.depth_mask = True
        ctx.disable(ctx.BLEND)
        for p in self.prims:
            model = p.transform.copy()
            model[:3, 3] -= camera.eye            # camera-relative, in float64
            p._model = model.T
            prog = self.prog["skin"]
            for k, v in {**common, "u_model": p._model}.items():
                _set(prog, k, v)
            _set(prog, "u_skin_darken", float(opts.skin_darken))
            p.tex["albedo"].use(0)
            _set(prog, "u_albedo", 0)
            p._vaos()["skin"].render()
        if opts.fur:
            ctx.enable(ctx.BLEND)
            ctx.blend_func = ctx.ONE, ctx.ONE_MINUS_SRC_ALPHA     # premultiplied
            ctx.depth_mask = False
            for p in self.prims:
                n = self.shells_for(p, camera, size, opts)
                drawn[p.path] = n
                prog = self.prog["shell"]
                for k, v in {**self._fur_uniforms(p, opts, time, common), "u_shells": n, "u_layers": p.layers,
                             "u_tiling": float(p.params["tiling"]),
                             "u_slab": self.slab_ratio(p, n, opts) if opts.oblique else 0.0}.items():
                    _set(prog, k, v)
                p.tex["shell_a"].use(1)
                p.tex["shell_b"].use(2)
                p.tex["albedo"].use(0)
                _set(prog, "u_albedo", 0)
                _set(prog, "u_shell_a", 1)
                _set(prog, "u_shell_b", 2)
                ctx.enable(ctx.CULL_FACE)
                p._vaos()["shell"].render(instances=n)
            if opts.fins:
                ctx.disable(ctx.CULL_FACE)
                for p in self.prims:
                    if "fin" not in p._vaos():
                        continue
                    if opts.lod and self.projected_fur_pixels(p, camera, size, opts) < opts.lod_fin_pixels:
                        p.fins_drawn = 0
                        continue
                    prog = self.prog["fin"]
                    for k, v in {**self._fur_uniforms(p, opts, time, common),
                                 "u_fade": np.array(opts.fin_fade, np.float32)}.items():
                        _set(prog, k, v)
                    keep = (silhouette_fins(p.fin_centre, p.fin_normal, p.fin_half, p.transform, camera.eye,
                                            abs(float(self.fur_length(p, opts))), float(opts.fin_fade[1]))
                            if opts.fin_cull else np.arange(len(p.fin_centre)))
                    idx = ((keep * 4).astype(np.uint32)[:, None] + np.array([0, 1, 2, 0, 2, 3], np.uint32)).ravel()
                    p.buf["fin_index"].write(idx.tobytes())      # the front of the full-size buffer
                    n_index = idx.size
                    p.fins_drawn = len(keep)
                    if n_index == 0:
                        continue
                    p.tex["fin_a"].use(3)
                    p.tex["fin_b"].use(4)
                    p.tex["albedo"].use(0)
                    _set(prog, "u_fin_a", 3)
                    _set(prog, "u_fin_b", 4)
                    _set(prog, "u_albedo", 0)
                    p._vaos()["fin"].render(vertices=n_index)
            ctx.depth_mask = True
            ctx.disable(ctx.BLEND)
        return drawn

    def release(self):
        for p in self.prims:
            p.release()
        for pr in self.prog.values():
            pr.release()
