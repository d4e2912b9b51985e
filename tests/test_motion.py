"""Fur that moves: the shader's bend and its CPU mirror, deforming and skinned meshes, tweening."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import furpipe_cli, breathing_torus, requires_gl, shared

from furpipe.convert.run import ConvertOptions, convert
from furpipe.motion import MotionParams, fur_offset
from furpipe.fixtures.shapes import torus, write_obj

ROOT = Path(__file__).resolve().parents[1]
SMALL = {"hairs": 2000, "resolution": 32, "shells": 6, "fin_width": 32, "fin_height": 8}
rng = np.random.default_rng(7)


def random_normals(k):
    n = rng.standard_normal((k, 3))
    return n / np.linalg.norm(n, axis=1, keepdims=True)


@pytest.mark.parametrize("gravity", [(0, -0.8, 0), (0, -5.0, 0), (0, 0, 0), (1e-9, 0, 0)])
def test_cpu_bend_grows_with_height_and_never_stretches(gravity):
    k = 500
    n, pos, stiff = random_normals(k), rng.standard_normal((k, 3)), rng.random(k) * 0.5
    m = MotionParams(gravity=gravity, wind=(0.3, 0, 0.1), gustiness=0.5, time=0.3)
    L = 0.05
    prev_side, prev = np.zeros(k), np.zeros((k, 3))
    for h in np.linspace(0, 1, 11)[1:]:
        off = fur_offset(n, np.full(k, h), L, pos, stiff, m)
        assert np.isfinite(off).all()
        assert (np.linalg.norm(off, axis=1) <= L * h * (1 + 1e-9)).all()         # within the arc length
        assert (np.linalg.norm(off - prev, axis=1) <= L * 0.1 * (1 + 1e-6)).all()   # unit speed: no stretching
        side = np.linalg.norm(off - n * np.einsum("ij,ij->i", off, n)[:, None], axis=1)
        assert (side >= prev_side - 1e-12).all()                                  # the bend grows with height
        prev_side, prev = side, off


def test_stiff_hair_and_gravity_along_the_hair_stay_straight():
    n = np.array([[0, 1.0, 0], [0, 1.0, 0]])
    m = MotionParams(gravity=(0, -1.0, 0))                  # straight down on an upright hair: no sideways pull
    off = fur_offset(n, np.ones(2), 1.0, np.zeros((2, 3)), np.array([0.0, 1.0]), m)
    np.testing.assert_allclose(off, n, atol=1e-12)
    m2 = MotionParams(gravity=(1.0, 0, 0))
    off2 = fur_offset(n, np.ones(2), 1.0, np.zeros((2, 3)), np.array([1.0, 0.0]), m2)
    np.testing.assert_allclose(off2[0], n[0], atol=1e-12)  # stiffness 1: still
    assert off2[1][0] > 0.4


gl = requires_gl


def _capture(ctx, program_file, attrs, n_vertices, instances, uniforms):
    """Run a program's vertex shader with transform feedback and return its v_world outputs."""
    from furpipe.preview.programs import program_sources
    if not hasattr(ctx, "_tf_fbo"):          # EGL without a surface has no default framebuffer
        ctx._tf_fbo = ctx.simple_framebuffer((4, 4))
    ctx._tf_fbo.use()
    vs, _ = program_sources(program_file)
    prog = ctx.program(vertex_shader=vs, varyings=["v_world"])
    for k, v in uniforms.items():
        if k not in prog:
            continue
        if isinstance(v, np.ndarray):
            prog[k].write(np.asarray(v, np.float32).tobytes())
        else:
            prog[k].value = v
    content = [(ctx.buffer(np.ascontiguousarray(a, np.float32).tobytes()), fmt, name) for name, (a, fmt) in attrs.items()
               if name in prog]
    vao = ctx.vertex_array(prog, content)
    out = ctx.buffer(reserve=n_vertices * max(instances, 1) * 12)
    vao.transform(out, mode=ctx.POINTS, vertices=n_vertices, instances=max(instances, 1))
    res = np.frombuffer(out.read(), np.float32).reshape(max(instances, 1), n_vertices, 3)
    for x in (vao, out, prog, *(c[0] for c in content)):
        x.release()
    return res


@gl
@pytest.mark.parametrize("time", [0.0, 0.37, 1.9])
def test_shader_matches_cpu_mirror_and_fins_stay_attached(ctx, time):
    k = 64
    n, pos, stiff = random_normals(k), rng.standard_normal((k, 3)), rng.random(k) * 0.8
    m = MotionParams(gravity=(0, -0.9, 0), wind=(0.6, 0.0, 0.4), gustiness=0.7, frequency=1.3, wind_scale=0.8,
                     time=time)
    L, N = 0.2, 8
    u = {"u_model": np.eye(4, dtype=np.float32), "u_view_proj": np.eye(4, dtype=np.float32), "u_fur_length": L,
         "u_shells": N, "u_layers": N, "u_gravity": np.array(m.gravity, np.float32), "u_wind": np.array(m.wind, np.float32),
         "u_gust": m.gustiness, "u_wind_freq": m.frequency, "u_wind_scale": m.wind_scale, "u_time": time,
         "u_eye": np.zeros(3, np.float32), "u_fade": np.array([0.2, 0.45], np.float32)}
    shell = _capture(ctx, "shell.glsl", {"in_position": (pos, "3f"), "in_normal": (n, "3f"),
                                         "in_tangent": (np.tile([1, 0, 0, 1], (k, 1)), "4f"),
                                         "in_texcoord_0": (np.zeros((k, 2)), "2f"), "in_stiffness": (stiff, "1f"),
                                         "in_length_scale": (np.ones(k), "1f")}, k, N, u)
    for layer in range(N):
        cpu = pos + fur_offset(n, np.full(k, (layer + 1) / N), L, pos, stiff, m)
        np.testing.assert_allclose(shell[layer], cpu, atol=2e-5)
    fin = _capture(ctx, "fin.glsl", {"in_position": (pos, "3f"), "in_normal": (n, "3f"), "in_edge_normal": (n, "3f"),
                                     "in_edge_dir": (np.tile([1, 0, 0], (k, 1)), "3f"),
                                     "in_fin_uv": (np.tile([0.0, 1.0], (k, 1)), "2f"),
                                     "in_albedo_st": (np.zeros((k, 2)), "2f"), "in_dudv": (np.zeros((k, 2)), "2f"),
                                     "in_stiffness": (stiff, "1f"), "in_length_scale": (np.ones(k), "1f")}, k, 0, u)[0]
    # the fin's top edge is the outermost shell: in a 1000-pixel view of this unit scene, far within a pixel
    assert np.abs(fin - shell[-1]).max() * 1000 < 1.0


@pytest.fixture(scope="module")
def deforming(tmp_path_factory):
    """A torus whose points breathe over 12 frames, written as a USD mesh and converted."""
    tmp = tmp_path_factory.mktemp("deform")
    return torus(24, 12), breathing_torus(tmp / "breath.usda")


def test_usd_input_with_time_samples_is_carried(deforming, tmp_path):
    from pxr import Usd
    _, src = deforming
    rep = convert(src, tmp_path, ConvertOptions(set=SMALL))
    stage = Usd.Stage.Open(str(rep.root_layer))
    mesh = [p for p in stage.Traverse() if p.GetTypeName() == "Mesh" and "/FurFallback" not in str(p.GetPath())][0]
    assert len(mesh.GetAttribute("points").GetTimeSamples()) == 12


@gl
def test_deforming_mesh_is_followed_without_rerunning_the_pipeline(ctx, deforming, tmp_path):
    from furpipe.preview.index import RenderIndex
    from furpipe.preview.null import NullRenderDelegate
    from furpipe.preview.render import Renderer
    from furpipe.preview.scene import UsdSceneDelegate
    _, src = deforming
    rep = convert(src, tmp_path, ConvertOptions(set=SMALL))
    r = Renderer(rep.asset, ctx=ctx)
    cam = r.default_camera()
    r.set_time(0)
    a = r.render(cam, (96, 96))
    r.set_time(3)
    b = r.render(cam, (96, 96))
    assert np.isfinite(b).all() and np.abs(a - b).mean() > 1e-3
    # the contract: a new time re-uploads the points (and the fins' point buffers, the mesh's and
    # its levels of detail's) only
    from pxr import Usd
    scene = UsdSceneDelegate(Usd.Stage.Open(str(rep.root_layer)))
    d = NullRenderDelegate()
    idx = RenderIndex(scene, d)
    idx.sync()
    d.log.clear()
    scene.set_time(5)
    idx.sync()
    assert [w for _, w, _ in d.log if w != "commit_resources"] == ["upload_points", "upload_fin_points", "upload_levels"]


@gl
def test_fox_plays_with_fur(ctx, tmp_path):
    from furpipe.preview.render import Renderer
    rep = convert(shared("Fox.glb"), tmp_path, ConvertOptions(set=SMALL))
    r = Renderer(rep.asset, ctx=ctx)
    start, end, tps = r.scene.time_range()
    assert end > start and tps == 24
    cam = r.default_camera(azimuth=60)
    frames = []
    for tc in (start, (start + end) / 2):
        r.set_time(tc)
        frames.append(r.render(cam, (96, 96)))
    assert all(np.isfinite(f).all() for f in frames) and np.abs(frames[0] - frames[1]).mean() > 1e-3


@gl
def test_gravity_bends_fur_but_never_past_its_length_in_a_render(ctx, tmp_path):
    from pxr import Gf

    from furpipe.preview.camera import Camera
    from furpipe.preview.render import Renderer
    from conftest import grid
    from furpipe.mesh.data import MeshData
    p, f, st = grid(16)
    write_obj(MeshData(p, f, st, f, name="plane", up_axis="Z"), tmp_path / "plane.obj")
    rep = convert(tmp_path / "plane.obj", tmp_path, ConvertOptions(set=dict(SMALL, hairs=3000), up_axis="Z",
                                                                  fur_length=0.3, fur_color=(0.9, 0.9, 0.9)))
    r = Renderer(rep.asset, ctx=ctx)
    cam = Camera(np.array([0.65, 0.5, 3.0]), np.array([0.65, 0.5, 0.0]), np.array([0, 1.0, 0]), 40.0, 0.1, 10)
    px_per_unit = 128 / (2 * 3.0 * np.tan(np.radians(20)))

    def fur_right_edge():
        img = r.render(cam, (128, 128), background=None)
        cols = np.flatnonzero((img[..., 3] > 0.05).any(axis=0))
        return (cols.max() - 64) / px_per_unit + 0.65          # rightmost fur, in stage x
    still = fur_right_edge()
    mesh = [q for q in r.stage.Traverse() if q.GetTypeName() == "Mesh" and "/FurFallback" not in str(q.GetPath())][0]
    mesh.GetAttribute("fur:gravity").Set(Gf.Vec3f(3.0, 0, 0))  # bends along +x, clamped to 1.5 rad
    bent = fur_right_edge()
    assert bent > still + 0.1                                   # the fur leans out past the edge ...
    assert bent <= 1.0 + 0.3 + 2 / px_per_unit                  # ... never farther than fur:length


@gl
def test_nan_wind_renders_still_not_nan(ctx, tmp_path):
    from furpipe.preview.render import Renderer
    shutil.copytree(ROOT / "samples" / "bad" / "nan_wind", tmp_path / "nan_wind")
    r = Renderer(tmp_path / "nan_wind", ctx=ctx)
    img = r.render(r.default_camera(), (64, 64), background=None)
    assert np.isfinite(img).all()


@gl
def test_tweened_normals_follow_usd_interpolation(tmp_path):
    from pxr import Sdf, Usd, UsdGeom, Vt

    from furpipe.preview.index import RenderIndex
    from furpipe.preview.null import NullRenderDelegate
    from furpipe.preview.scene import UsdSceneDelegate
    shutil.copytree(ROOT / "samples" / "good" / "torus", tmp_path / "torus")
    stage = Usd.Stage.Open(str(tmp_path / "torus" / "torus.usda"))
    scene = UsdSceneDelegate(stage)
    mesh = stage.GetPrimAtPath(scene.fur_meshes()[0])
    n = len(mesh.GetAttribute("points").Get())
    pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("fur:normalOffset", Sdf.ValueTypeNames.Vector3fArray, "vertex")
    pv.Set(Vt.Vec3fArray.FromNumpy(np.zeros((n, 3), np.float32)), 0)
    pv.Set(Vt.Vec3fArray.FromNumpy(np.tile([0, 0, 2.0], (n, 1)).astype(np.float32)), 10)
    idx = RenderIndex(scene, NullRenderDelegate())
    scene.set_time(0)
    idx.sync()
    prim = next(iter(idx.prims.values()))
    n0 = prim.normals.copy()
    scene.set_time(5)                       # halfway: USD interpolates the offset to (0, 0, 1)
    idx.sync()
    expect = n0 + [0, 0, 1.0]
    expect /= np.linalg.norm(expect, axis=1, keepdims=True)
    np.testing.assert_allclose(prim.normals, expect, atol=1e-5)


def test_preview_time_sequence_cli(tmp_path):
    rep = convert(shared("Fox.glb"), tmp_path, ConvertOptions(set=SMALL))
    r = furpipe_cli("preview", rep.asset, "-o", tmp_path / "fox.gif", "--time", "0:24", "--fps", "4", "--size", "64x64")
    assert r.returncode == 0, r.stderr
    import OpenImageIO as oiio
    inp = oiio.ImageInput.open(str(tmp_path / "fox.gif"))
    n = 0
    while inp.seek_subimage(n, 0):
        n += 1
    assert n == 5


def test_usdskel_input_is_baked_to_time_samples(tmp_path):
    """A one-bone UsdSkel rig bending a bar: the asset carries the skinned points as time samples."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt
    t = torus(16, 8)
    stage = Usd.Stage.CreateNew(str(tmp_path / "rig.usda"))
    UsdGeom.SetStageUpAxis(stage, "Z")
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(4)
    root = UsdSkel.Root.Define(stage, "/Rig")
    stage.SetDefaultPrim(root.GetPrim())
    skel = UsdSkel.Skeleton.Define(stage, "/Rig/Skel")
    skel.CreateJointsAttr(["root"])
    skel.CreateBindTransformsAttr([Gf.Matrix4d(1)])
    skel.CreateRestTransformsAttr([Gf.Matrix4d(1)])
    anim = UsdSkel.Animation.Define(stage, "/Rig/Skel/Anim")
    anim.CreateJointsAttr(["root"])
    for f in range(5):
        anim.CreateTranslationsAttr().Set([Gf.Vec3f(0.2 * f, 0, 0)], f)
        anim.CreateRotationsAttr().Set([Gf.Quatf(1, 0, 0, 0)], f)
        anim.CreateScalesAttr().Set([Gf.Vec3h(1, 1, 1)], f)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    mesh = UsdGeom.Mesh.Define(stage, "/Rig/Body")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(t.points.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr([3] * t.n_faces)
    mesh.CreateFaceVertexIndicesAttr(t.faces.reshape(-1).tolist())
    pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, "faceVarying")
    pv.Set(Vt.Vec2fArray.FromNumpy(t.st.astype(np.float32)))
    pv.SetIndices(Vt.IntArray.FromNumpy(t.st_indices.reshape(-1).astype(np.int32)))
    b = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    b.CreateSkeletonRel().SetTargets([skel.GetPath()])
    b.CreateJointIndicesPrimvar(True, 1).Set([0])
    b.CreateJointWeightsPrimvar(True, 1).Set([1.0])
    b.CreateGeomBindTransformAttr(Gf.Matrix4d(1))
    stage.Save()
    before = (tmp_path / "rig.usda").read_text()
    rep = convert(tmp_path / "rig.usda", tmp_path / "out", ConvertOptions(set=SMALL))
    assert (tmp_path / "rig.usda").read_text() == before            # the input is untouched
    out = Usd.Stage.Open(str(rep.root_layer))
    m = [p for p in out.Traverse() if p.GetTypeName() == "Mesh" and "/FurFallback" not in str(p.GetPath())][0]
    samples = m.GetAttribute("points").GetTimeSamples()
    assert len(samples) == 5
    p0 = np.array(m.GetAttribute("points").Get(samples[0]))
    p4 = np.array(m.GetAttribute("points").Get(samples[-1]))
    np.testing.assert_allclose((p4 - p0).mean(axis=0), [0.8, 0, 0], atol=1e-4)
