"""Grooming: comb fields from a direction, a flow map and guides; the length map; the shaders'
bend follows the comb (transform feedback against the CPU mirror); bad maps are refused."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import furpipe_cli, grid, requires_gl, shared, uv_sphere

from furpipe.convert.run import ConvertOptions, convert
from furpipe.convert.groom import GuidedComb, comb_from_direction, comb_from_guides
from furpipe.convert.guides import Guide, read_guides
from furpipe.mesh.tangent import comb_index, comb_summary, singular_faces, transport
from furpipe.motion import MotionParams, fur_offset
from furpipe.mesh.normals import vertex_normals
from furpipe.fixtures.shapes import blob, write_obj
from furpipe.mesh.topology import unique_edges

ROOT = Path(__file__).resolve().parents[1]
TINY = {"hairs": 400, "resolution": 32, "shells": 4, "fin_width": 32, "fin_height": 8}


def angle_deg(a, b):
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    c = np.einsum("ij,ij->i", a, b) / np.maximum(na * nb, 1e-300)
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


def cleaned(name):
    from furpipe.convert.clean import clean
    from furpipe.ingest import load
    m, _ = clean(load(shared(name))[0])
    return m


@pytest.mark.parametrize("name", ["spot_triangulated.obj", "Fox.glb", "hand_lowres.obj", "triple_vierbein.obj", "blob"])
def test_world_direction_comb_follows_its_projection(name):
    """Seams, mirrored islands (Fox: all 14), an open boundary, non-manifold sheets, an unseen
    shape: the comb is the direction's tangent part everywhere it has one."""
    m = blob(4) if name == "blob" else cleaned(name)
    n = vertex_normals(m.points, m.faces)
    d = np.array([0.3, -1.0, 0.2])
    comb = comb_from_direction(n, d, 0.8)
    proj = d - n * (n @ d)[:, None]
    has = np.linalg.norm(proj, axis=1) > 0.1 * np.linalg.norm(d)
    assert np.percentile(angle_deg(comb[has], proj[has]), 95) <= 5.0
    np.testing.assert_allclose(np.linalg.norm(comb[has], axis=1), 0.8, rtol=1e-9)
    assert np.abs(np.einsum("ij,ij->i", comb, n)).max() < 1e-9 and np.isfinite(comb).all()
    # the bend's tip offset (CPU mirror of the shaders) leans the same way
    tip = fur_offset(n, np.ones(len(n)), 1.0, m.points, np.zeros(len(n)), MotionParams(), comb)
    side = tip - n * np.einsum("ij,ij->i", tip, n)[:, None]
    assert np.percentile(angle_deg(side[has], proj[has]), 95) <= 5.0
    assert (np.linalg.norm(tip, axis=1) <= 1.0 + 1e-12).all()            # a hair never stretches


@requires_gl
def test_shader_bend_follows_the_comb_and_the_length_scale(ctx):
    from test_motion import _capture
    rng = np.random.default_rng(4)
    k = 48
    n = rng.standard_normal((k, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    pos = rng.standard_normal((k, 3))
    comb = comb_from_direction(n, [0.0, 0.0, 1.0], 1.1)
    scale = rng.uniform(0, 1, k)
    m = MotionParams(gravity=(0, -0.4, 0))
    L, N = 0.3, 4
    u = {"u_model": np.eye(4, dtype=np.float32), "u_view_proj": np.eye(4, dtype=np.float32), "u_fur_length": L,
         "u_shells": N, "u_layers": N, "u_gravity": np.array(m.gravity, np.float32), "u_wind": np.zeros(3, np.float32),
         "u_gust": 0.0, "u_wind_freq": 1.0, "u_wind_scale": 1.0, "u_time": 0.0, "u_eye": np.zeros(3, np.float32),
         "u_fade": np.array([0.2, 0.45], np.float32)}
    attrs = {"in_position": (pos, "3f"), "in_normal": (n, "3f"), "in_tangent": (np.tile([1, 0, 0, 1], (k, 1)), "4f"),
             "in_texcoord_0": (np.zeros((k, 2)), "2f"), "in_texcoord_1": (np.zeros((k, 2)), "2f"),
             "in_stiffness": (np.zeros(k), "1f"), "in_comb": (comb, "3f"), "in_length_scale": (scale, "1f")}
    shell = _capture(ctx, "shell.glsl", attrs, k, N, u)
    for layer in range(N):
        cpu = pos + fur_offset(n, np.full(k, (layer + 1) / N), L, pos, np.zeros(k), m, comb, scale)
        np.testing.assert_allclose(shell[layer], cpu, atol=2e-5)
    fin_attrs = {**attrs, "in_edge_normal": (n, "3f"), "in_edge_dir": (np.tile([1, 0, 0], (k, 1)), "3f"),
                 "in_fin_uv": (np.tile([0.0, 1.0], (k, 1)), "2f"), "in_albedo_st": (np.zeros((k, 2)), "2f"),
                 "in_dudv": (np.zeros((k, 2)), "2f")}
    fin = _capture(ctx, "fin.glsl", fin_attrs, k, 0, u)[0]
    assert np.abs(fin - shell[-1]).max() < 1e-5                      # fins stay on the outer shell
    # the tips lean towards the comb's tangent direction, at lengths that follow the scale
    tip = shell[-1] - pos
    np.testing.assert_allclose(np.linalg.norm(tip, axis=1) <= L * scale + 1e-5, True)


def transported_angle(ci, cj, ni, nj):
    """Degrees between ci and cj carried from nj's tangent plane to ni's by the least rotation."""
    return angle_deg(ci, transport(cj, nj, ni))


def test_transport_is_the_least_rotation():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    v = np.cross(a, rng.normal(size=(50, 3)))                  # tangent to a
    w = transport(v, a, b)
    np.testing.assert_allclose(np.einsum("ij,ij->i", w, b), 0.0, atol=1e-12)          # tangent to b
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), np.linalg.norm(v, axis=1), rtol=1e-12)
    axis = np.cross(a, b)                                       # the rotation axis stays put
    np.testing.assert_allclose(np.einsum("ij,ij->i", w, axis), np.einsum("ij,ij->i", v, axis), atol=1e-12)
    np.testing.assert_allclose(transport(v, a, a), v, atol=1e-12)


def test_comb_index_finds_sources_saddles_and_vortices():
    """On a flat grid the index is the field's winding: +1 round a source or a vortex, -1 round a
    saddle, 0 for a uniform field, wherever the centre sits (in a face or on a point, whose own
    comb is then any direction)."""
    p, f, _ = grid(12)
    n = np.tile([0.0, 0.0, 1.0], (len(p), 1))
    for c in ([0.53, 0.46, 0.0], [0.5, 0.5, 0.0]):
        d = p - c
        on_point = np.linalg.norm(d, axis=1) < 1e-9
        d[on_point] = [1.0, 0.0, 0.0]
        fields = {+1: [d, np.stack([-d[:, 1], d[:, 0], 0 * d[:, 0]], 1)], -1: [d * [1.0, -1.0, 0.0]]}
        for want, combs in fields.items():
            for comb in combs:
                k = comb_index(f, n, comb)
                assert k.sum() == want and np.count_nonzero(k) == 1, (c, want, np.flatnonzero(k))
                hit = np.flatnonzero(k)
                assert np.linalg.norm(p[f[hit]].mean(axis=1) - c, axis=1).max() < 0.1
        assert not comb_index(f, n, np.tile([0.3, -0.2, 0.0], (len(p), 1))).any()


@pytest.mark.parametrize("shape", ["sphere", "torus", "Fox.glb", "bunny.obj"])
def test_comb_index_sums_to_the_euler_characteristic(shape):
    """Poincare-Hopf on closed surfaces: guided fields' indices sum to 2 on spheres (Fox: 14
    mirrored islands, no effect on a comb) and to 0 on a torus. The face projection used before
    gave no sign and missed some on Fox's curved parts."""
    from furpipe.fixtures.shapes import torus
    if shape == "sphere":
        p, f = uv_sphere()[:2]
    elif shape == "torus":
        t = torus(24, 12)
        p, f = t.points, t.faces
    else:
        mm = cleaned(shape)
        p, f = mm.points, mm.faces
    n = vertex_normals(p, f)
    rng = np.random.default_rng(7)
    used = np.unique(f)
    guides = [Guide(p[i], rng.normal(size=3), None) for i in rng.choice(used, 3, replace=False)]
    comb = comb_from_guides(p, f, n, guides, 0.5).comb
    k = comb_index(f, n, comb)
    assert k.sum() == (0 if shape == "torus" else 2) and np.abs(k).max() <= 1, np.flatnonzero(k)
    assert set(singular_faces(f, n, comb)) >= set(np.flatnonzero(k))


def turns_by_ring(points, faces, normals, gc):
    """(degrees each edge turns, after transport; the rings each edge lies beyond the singular
    faces' corners and the weak points: 0 for an edge touching them, 1 one ring out, ...)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import shortest_path

    comb = gc.comb
    e, _ = unique_edges(faces, len(points))
    a = transported_angle(comb[e[:, 0]], comb[e[:, 1]], normals[e[:, 0]], normals[e[:, 1]])
    near = gc.weak.copy()
    near[faces[singular_faces(faces, normals, comb)].reshape(-1)] = True
    adj = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(len(points),) * 2)
    hops = shortest_path(adj, directed=False, unweighted=True, indices=np.flatnonzero(near)).min(axis=0)
    return a, np.minimum(hops[e[:, 0]], hops[e[:, 1]])


def test_three_guides_on_spot_give_a_smooth_field():
    """Measured: on spot (2.9k points, 10 degrees of normal change per edge at the median) the
    field turns by 3.3 degrees per edge at the median. No edge beyond the singular points' first
    loops turns by more than 30 degrees (22 before the turn was spread). Inside
    them 60 of 8784 edges (0.7%) do, on the first loop of every one of the ten: round a whorl
    those 8-12 edges turn by 360 degrees less the curvature they enclose (mesh.tangent.beyond_first_loop).
    Spot subdivided once (Loop, 23k faces): none either."""
    import pymeshlab
    m = cleaned("spot_triangulated.obj")
    n = vertex_normals(m.points, m.faces)
    guides = read_guides(Path(__file__).parent / "data" / "spot_guides.json")
    assert len(guides) == 3
    gc = comb_from_guides(m.points, m.faces, n, guides, 0.7)
    comb = gc.comb
    assert np.isfinite(comb).all() and np.abs(np.einsum("ij,ij->i", comb, n)).max() < 1e-6
    sing = singular_faces(m.faces, n, comb)
    assert 2 <= len(sing) <= 20
    assert comb_index(m.faces, n, comb).sum() == 2           # a sphere's Euler characteristic
    a, ring = turns_by_ring(m.points, m.faces, n, gc)
    away = ring >= 1
    assert np.median(a[away]) < 5.0 and (a[away] > 30).sum() < 0.01 * len(a), (np.median(a[away]), (a[away] > 30).sum())
    assert not (a[ring >= 2] > 30).any(), np.sort(a[ring >= 2])[-5:]     # the bound, beyond the first loops
    e, _ = unique_edges(m.faces, len(n))
    for f in sing:                                    # each first loop must break it: the exception is needed
        star = np.unique(m.faces[np.isin(m.faces, m.faces[f]).any(axis=1)])    # the corners and their neighbours
        loop = np.isin(e, star).all(axis=1) & ~np.isin(e, m.faces[f]).any(axis=1)
        assert (a[loop] > 30).any(), f
    rep = comb_summary(m.points, m.faces, n, comb)     # what convert reports: the same edges, measured its own way
    assert rep["sharp_turns"] == 0 and not gc.weak.any()
    assert rep["singular_points"] == len(sing) == len(rep["singular"])
    assert sum(p["index"] for p in rep["singular"]) == 2
    c = comb_from_direction(n, [0.0, -1.0, -0.6], 0.6)  # a comb the report does find sharp turns in
    a, ring = turns_by_ring(m.points, m.faces, n, GuidedComb(c, np.zeros(len(n), bool)))
    assert comb_summary(m.points, m.faces, n, c)["sharp_turns"] == (a[ring >= 2] > 30).sum() > 0
    # without the spread: the bound broken, the same singular points and indices
    bunched = comb_from_guides(m.points, m.faces, n, guides, 0.7, spread_rounds=None)
    a, ring = turns_by_ring(m.points, m.faces, n, bunched)
    assert (a[ring >= 2] > 30).sum() > 10
    np.testing.assert_array_equal(singular_faces(m.faces, n, bunched.comb), sing)
    np.testing.assert_array_equal(comb_index(m.faces[sing], n, bunched.comb), comb_index(m.faces[sing], n, comb))
    for gp, gd in zip(guides.points, guides.directions):    # each guide's own point leans the guide's way
        i = int(np.argmin(np.linalg.norm(m.points - gp, axis=1)))
        d = gd - n[i] * (n[i] @ gd)
        assert angle_deg(comb[i:i + 1], d[None])[0] < 5.0
    assert np.linalg.norm(comb, axis=1).max() <= 0.7 + 1e-9 and np.isnan(guides.strengths).any()
    ms = pymeshlab.MeshSet()                           # where the mesh resolves the field
    ms.add_mesh(pymeshlab.Mesh(m.points, m.faces))
    ms.meshing_surface_subdivision_loop(iterations=1, threshold=pymeshlab.PercentageValue(0))
    p, f = ms.current_mesh().vertex_matrix().astype(np.float64), ms.current_mesh().face_matrix().astype(np.int64)
    n = vertex_normals(p, f)
    gc = comb_from_guides(p, f, n, guides, 0.7)
    a, ring = turns_by_ring(p, f, n, gc)
    assert not (a[ring >= 2] > 30).any() and comb_index(f, n, gc.comb).sum() == 2


def moebius(nu: int = 48, nv: int = 6):
    """A Moebius strip: one side, no orientation; clean leaves its one conflicting seam."""
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    v = np.linspace(-0.3, 0.3, nv)
    U, V = np.meshgrid(u, v, indexing="ij")
    p = np.stack([(1 + V * np.cos(U / 2)) * np.cos(U), (1 + V * np.cos(U / 2)) * np.sin(U), V * np.sin(U / 2)], -1)
    idx = np.arange(nu * nv).reshape(nu, nv)
    nxt = np.concatenate([idx[1:], idx[:1, ::-1]])          # the last column joins the first, turned over
    a, b, c, d = idx[:, :-1], nxt[:, :-1], nxt[:, 1:], idx[:, 1:]
    f = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return p.reshape(-1, 3), f


def test_a_guide_that_fights_the_field_turns_its_neighbourhood_smoothly():
    """Two guides along x and one between them 60 degrees off: the field holds every guide at its
    point and turns towards the middle one over a neighbourhood, not at its point alone (the
    edges round it turn by 32.9 degrees at most without the taper, 19.4 with it, 10.6 with the
    turn spread as well)."""
    p, f, _ = grid(24)
    n = np.tile([0.0, 0.0, 1.0], (len(p), 1))
    guides = [Guide(np.array([x, 0.5, 0.0]), np.array(d, float), None)
              for x, d in ((0.1, [1, 0, 0]), (0.9, [1, 0, 0]), (0.5, [0.5, 0.75 ** 0.5, 0]))]
    comb = comb_from_guides(p, f, n, guides, 0.5).comb
    e, _ = unique_edges(f, len(p))
    a = angle_deg(comb[e[:, 0]], comb[e[:, 1]])
    assert a.max() < 15.0, a.max()
    assert not comb_index(f, n, comb).any()                   # no singular point: the field only bends
    for g in guides:
        k = int(np.argmin(np.linalg.norm(p - g.point, axis=1)))
        assert angle_deg(comb[k:k + 1], g.direction[None])[0] < 1e-6


def test_guides_spread_over_a_non_orientable_surface():
    """The field needs no manifold orientation (potpourri3d's vector heat solver raised an
    internal error on such meshes, e.g. the shared bun_zipper_res2): a Moebius strip gets a
    finite tangent comb that holds each guide's lean and strength."""
    from furpipe.convert.clean import clean
    from furpipe.mesh.data import MeshData
    p, f = moebius()
    m, rep = clean(MeshData(p, f, None, None, name="strip", up_axis="Z"))
    assert not rep.orientable
    n = vertex_normals(m.points, m.faces)
    guides = [Guide(m.points[0], np.array([0.0, 0.0, 1.0]), None), Guide(m.points[100], np.array([1.0, 0.0, 0.0]), 0.3)]
    gc = comb_from_guides(m.points, m.faces, n, guides, 0.6)
    ln = np.linalg.norm(gc.comb, axis=1)
    assert np.isfinite(gc.comb).all() and np.abs(np.einsum("ij,ij->i", gc.comb, n)).max() < 1e-9
    assert ln.max() <= 0.6 + 1e-9 and ln.min() >= 0.3 - 1e-9           # strengths blended between 0.3 and 0.6 ...
    np.testing.assert_allclose(ln[[0, 100]], [0.6, 0.3], atol=1e-9)      # ... each held at its guide
    for g, k in zip(guides, (0, 100)):
        d = g.direction - n[k] * (n[k] @ g.direction)
        assert angle_deg(gc.comb[k:k + 1], d[None])[0] < 5.0


def test_convert_writes_comb_and_length_scale_and_they_validate(tmp_path):
    import OpenImageIO as oiio
    from pxr import Usd, UsdGeom

    from furpipe.validate.run import validate_asset
    p, f, st = grid(12)
    from furpipe.mesh.data import MeshData
    write_obj(MeshData(p, f, st, f, name="plane", up_axis="Z"), tmp_path / "plane.obj")
    img = np.ones((16, 16, 1), np.float32)
    img[:, :8] = 0.0                      # left half of the picture: bald
    buf = oiio.ImageBuf(oiio.ImageSpec(16, 16, 1, oiio.FLOAT))
    buf.set_pixels(oiio.ROI(), img)
    buf.write(str(tmp_path / "len.exr"))
    rep = convert(tmp_path / "plane.obj", tmp_path / "out", ConvertOptions(
        set=TINY, up_axis="Z", comb=(1.0, 0.0, 0.0), comb_strength=0.9, length_map=str(tmp_path / "len.exr")))
    stage = Usd.Stage.Open(str(rep.root_layer))
    mesh = [q for q in stage.Traverse() if q.IsA(UsdGeom.Mesh) and "/FurFallback" not in str(q.GetPath())][0]
    api = UsdGeom.PrimvarsAPI(mesh)
    comb = np.array(api.GetPrimvar("fur:comb").Get())
    ls = np.array(api.GetPrimvar("fur:lengthScale").Get())
    pts = np.array(mesh.GetAttribute("points").Get())
    np.testing.assert_allclose(comb, np.tile([0.9, 0, 0], (len(pts), 1)), atol=1e-6)
    assert set(np.unique(ls)) <= {0.0, 1.0} and (ls[pts[:, 0] < 0.45] == 0).all() and (ls[pts[:, 0] > 0.55] == 1).all()
    assert validate_asset(rep.asset).findings == []
    assert rep.meshes[0]["comb"]["max_lean"] == pytest.approx(0.9, rel=1e-6)


@requires_gl
def test_length_scale_zero_draws_no_fur_and_no_fins(tmp_path, ctx):
    import OpenImageIO as oiio

    from furpipe.mesh.data import MeshData
    from furpipe.preview.camera import Camera
    from furpipe.preview.gl import RenderOptions
    from furpipe.preview.render import Renderer
    p, f, st = grid(24)
    write_obj(MeshData(p, f, st, f, name="plane", up_axis="Z"), tmp_path / "plane.obj")
    img = np.ones((64, 64, 1), np.float32)
    img[:, :32] = 0.0
    buf = oiio.ImageBuf(oiio.ImageSpec(64, 64, 1, oiio.FLOAT))
    buf.set_pixels(oiio.ROI(), img)
    buf.write(str(tmp_path / "len.exr"))
    rep = convert(tmp_path / "plane.obj", tmp_path / "out", ConvertOptions(
        set=dict(TINY, hairs=3000, root_radius=0.006), up_axis="Z", tile_size=0.25, fur_length=0.15,
        fur_color=(0.8, 0.8, 0.8), length_map=str(tmp_path / "len.exr")))
    r = Renderer(rep.asset, ctx=ctx)
    cam = Camera(np.array([0.5, -1.6, 1.2]), np.array([0.5, 0.5, 0.0]), np.array([0.0, 0.0, 1.0]), 40.0, 0.1, 10)
    skin = r.render(cam, (128, 128), RenderOptions(fur=False), background=None)
    for opts in (RenderOptions(), RenderOptions(fins=True, fin_cull=False)):
        full = r.render(cam, (128, 128), opts, background=None)
        fur = np.abs(full - skin).sum(-1) > 0.01
        cols = np.flatnonzero(fur.any(axis=0))
        # projected, x = 0.5 sits at the image centre: the bald half (x < 0.45) shows no fur at all
        assert cols.min() >= 60 and fur[:, 70:].mean() > 0.05, (cols.min(), fur[:, 70:].mean())


@requires_gl
def test_comb_overlay_draws_the_lean_and_rings_the_singular_points(tmp_path, ctx):
    """Seen from above, a plane combed along x gets short lines along x and no ring; combed
    outwards from its middle by a flow map, it gets a ring there (its singular point). Two
    renderers one after the other on one context: the fixture finds no GL error (a released
    renderer's framebuffer stayed bound and made the next one's GL_INVALID_OPERATION)."""
    import OpenImageIO as oiio

    from furpipe.mesh.data import MeshData
    from furpipe.preview.camera import Camera
    from furpipe.preview.render import Renderer
    p, f, st = grid(24)
    write_obj(MeshData(p, f, st, f, name="plane", up_axis="Z"), tmp_path / "plane.obj")
    k = 32
    s, t = np.meshgrid((np.arange(k) + 0.5) / k, 1 - (np.arange(k) + 0.5) / k)     # picture order: row 0 is t = 1
    d = np.stack([s - 0.5, t - 0.5], -1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    flow = np.concatenate([0.5 + 0.5 * d, np.zeros((k, k, 1))], -1).astype(np.float32)
    buf = oiio.ImageBuf(oiio.ImageSpec(k, k, 3, oiio.FLOAT))
    buf.set_pixels(oiio.ROI(), flow)
    buf.write(str(tmp_path / "flow.exr"))
    cam = Camera(np.array([0.5, 0.5, 1.6]), np.array([0.5, 0.5, 0.0]), np.array([0.0, 1.0, 0.0]), 40.0, 0.1, 10)
    drawn = {}
    for name, extra in (("along_x", {"comb": (1.0, 0.0, 0.0)}), ("outwards", {"comb_map": str(tmp_path / "flow.exr")})):
        rep = convert(tmp_path / "plane.obj", tmp_path / name, ConvertOptions(set=TINY, up_axis="Z", **extra))
        r = Renderer(rep.asset, ctx=ctx)
        img = r.comb_overlay(cam, (160, 160))
        r.release()
        assert np.isfinite(img).all()
        drawn[name] = (np.abs(img - [1.0, 0.8, 0.1]).max(-1) < 1e-6, np.abs(img - [1.0, 0.25, 0.85]).max(-1) < 1e-6)
    lines, rings = drawn["along_x"]
    assert lines.sum() > 200 and not rings.any()
    # lines along x: a line pixel's neighbour along x is a line pixel far more often than along y
    assert (lines[:, 1:] & lines[:, :-1]).sum() > 3 * (lines[1:] & lines[:-1]).sum()
    rows, cols = np.nonzero(drawn["outwards"][1])
    assert len(rows) > 20 and np.hypot(rows.mean() - 80, cols.mean() - 80) < 12, (len(rows), rows.mean(), cols.mean())


@pytest.mark.parametrize("flag,content,cause", [
    ("--comb-map", "tiny", "2x2"), ("--comb-map", "nan", "nan"), ("--comb-map", "text", "image"),
    ("--length-map", "nan", "nan"), ("--comb-map", "grey", "channel"),
    ("--comb-guides", "badjson", "json"), ("--comb-guides", "noguide", "direction"),
    ("--comb-guides", "zero", "non-zero"), ("--comb", "0 0 0", "non-zero"), ("--comb-strength", "3", "0..1.5"),
])
def test_bad_groom_inputs_are_one_line_and_write_nothing(tmp_path, flag, content, cause):
    import OpenImageIO as oiio
    write_obj(blob(1), tmp_path / "b.obj")
    arg = content
    if flag in ("--comb-map", "--length-map"):
        path = tmp_path / f"{content}.exr"
        if content == "text":
            path = tmp_path / "map.png"
            path.write_text("not an image")
        else:
            size = 1 if content == "tiny" else 8
            ch = 1 if content == "grey" else 3
            px = np.full((size, size, ch), 0.5, np.float32)
            if content == "nan":
                px[2, 2, 0] = np.nan
            b = oiio.ImageBuf(oiio.ImageSpec(size, size, ch, oiio.FLOAT))
            b.set_pixels(oiio.ROI(), px)
            b.write(str(path))
        arg = path
    elif flag == "--comb-guides":
        path = tmp_path / "g.json"
        path.write_text({"badjson": "{nope", "noguide": json.dumps({"guides": [{"point": [0, 0, 0]}]}),
                         "zero": json.dumps([{"point": [0, 0, 0], "direction": [0, 0, 0]}])}[content])
        arg = path
    out = tmp_path / "out"
    r = furpipe_cli("convert", tmp_path / "b.obj", "-o", out, flag, arg, "--set", "hairs=300")
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert cause.lower() in lines[0].lower(), lines[0]
    assert not out.exists() or list(out.iterdir()) == []


def test_convert_reports_where_the_guided_comb_whorls(tmp_path):
    """The summary names the comb's singular points and its sharp turns beyond them; the JSON report
    lists each one on the surface with its index, summing to the sphere's 2. A second part that no
    guide reaches leans nowhere, and the summary says so."""
    from dataclasses import replace

    from scipy.spatial import cKDTree
    b = blob(1)
    write_obj(replace(b, points=np.concatenate([b.points, b.points + [6.0, 0.0, 0.0]]),
                      faces=np.concatenate([b.faces, b.faces + b.n_points])), tmp_path / "b.obj")
    (tmp_path / "g.json").write_text(json.dumps([{"point": [1, 0, 0], "direction": [0, 0, 1]},
                                                 {"point": [-1, 0, 0], "direction": [0, 1, 0]},
                                                 {"point": [0, 0, 1], "direction": [1, 1, 0]}]))
    r = furpipe_cli("convert", tmp_path / "b.obj", "-o", tmp_path / "out", "--comb-guides", tmp_path / "g.json",
                    "--set", "hairs=300", "--json", tmp_path / "r.json", env={"COLUMNS": "400"})
    assert r.returncode == 0, r.stderr
    c = json.loads((tmp_path / "r.json").read_text())["meshes"][0]["comb"]
    assert c["source"] == "guides" and c["singular_points"] == len(c["singular"]) >= 2
    assert sum(p["index"] for p in c["singular"]) == 2 and {p["index"] for p in c["singular"]} <= {-1, 1}
    d, _ = cKDTree(b.points).query([p["at"] for p in c["singular"]])
    edge = np.median(np.linalg.norm(b.points[b.faces[:, 0]] - b.points[b.faces[:, 1]], axis=1))
    assert d.max() < edge                                  # a face's centre: on the surface
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("comb (guides)")]
    assert line and f"{c['singular_points']} singular point(s)" in line[0] and f"{c['sharp_turns']} of" in line[0], r.stdout
    assert c["parts"] == 2 and c["bare_parts"] == 1
    assert "1 of its 2 parts lean nowhere (no guide reaches them)" in line[0], line[0]
    p = b.points                                           # a guide on each part: none bare
    two = np.concatenate([p, p + [6.0, 0.0, 0.0]]), np.concatenate([b.faces, b.faces + b.n_points])
    n = vertex_normals(*two)
    comb = comb_from_guides(*two, n, [Guide(p[0], np.array([0.0, 0.0, 1.0]), None),
                                      Guide(p[0] + [6.0, 0.0, 0.0], np.array([0.0, 1.0, 0.0]), None)], 0.5).comb
    assert comb_summary(*two, n, comb)["bare_parts"] == 0


def test_flow_map_comb_follows_st():
    """A flow map over st: R along increasing s, G along t, 0.5 for none, the vector's length a
    share of the strength; mirrored st flips the lean with it (it is painted over st)."""
    from furpipe.convert.groom import comb_from_map
    from furpipe.mesh.data import MeshData
    p, f, st = grid(6)
    n = vertex_normals(p, f)
    flow = np.full((8, 8, 3), 0.5, np.float32)
    flow[..., 0] = 1.0                                  # full lean along +s
    c = comb_from_map(MeshData(p, f, st, f), n, flow, 0.8)
    np.testing.assert_allclose(c, np.tile([0.8, 0.0, 0.0], (len(p), 1)), atol=1e-9)
    flow[..., 0], flow[..., 1] = 0.5, 0.75              # half lean along +t
    c = comb_from_map(MeshData(p, f, st, f), n, flow, 0.8)
    np.testing.assert_allclose(c, np.tile([0.0, 0.4, 0.0], (len(p), 1)), atol=1e-6)
    mirrored = st.copy()
    mirrored[:, 1] = 1.0 - st[:, 1]
    c = comb_from_map(MeshData(p, f, mirrored, f), n, flow, 0.8)
    np.testing.assert_allclose(c, np.tile([0.0, -0.4, 0.0], (len(p), 1)), atol=1e-6)
    flow[..., 1] = 0.5                                  # no lean anywhere
    assert np.abs(comb_from_map(MeshData(p, f, st, f), n, flow, 0.8)).max() == 0.0


def test_the_guide_taper_is_the_heat_kernel_blend_exact_at_the_guides():
    """The taper as one sparse solve with the guided points held equals the blend of heat
    kernels (one per guide, points x guides, fitted by least squares) it replaces, two guides
    on one point included."""
    from scipy.sparse import diags, identity
    from scipy.sparse.linalg import splu

    from furpipe.convert.groom import _guide_taper, connection_laplacian
    b = blob(3)
    n = vertex_normals(b.points, b.faces)
    con = connection_laplacian(b.points, b.faces, n)
    rng = np.random.default_rng(7)
    npts = len(b.points)
    z = rng.normal(size=npts) + 1j * rng.normal(size=npts)
    q = np.zeros(npts, complex)
    idx = np.array([3, 40, 40, 200, 511])
    np.add.at(q, idx, np.exp(1j * rng.uniform(-3, 3, len(idx))))
    M = diags(con.area) + 1e-12 * identity(npts)
    u = z / np.abs(z)
    L = con.L.tocsr()
    heard = L.diagonal()[idx] * u[idx] - L[idx] @ u
    delta = np.angle(q[idx] * np.conj(heard))
    rhs = np.zeros((npts, len(idx)))
    rhs[idx, np.arange(len(idx))] = con.area[idx]
    kern = splu((M + 16.0 * con.h2 * con.Ls).tocsc()).solve(rhs)
    dense = kern @ np.linalg.lstsq(kern[idx], delta, rcond=None)[0]
    sparse = _guide_taper(con, M, z, q, idx)
    assert np.abs(sparse - dense).max() < 1e-9 and np.abs(sparse[idx] - delta).max() < 1e-9
    assert np.ptp(sparse) > 0.5                         # a real turn, not zeros on both sides


def test_a_groom_of_guides_many_per_point_gives_a_finite_tangent_comb():
    """3,000 guides on a 642-point blob (many share a point, some point along the normal):
    a finite tangent field at most the strength long, each lone guide holding its direction."""
    from furpipe.convert.guides import GuideArrays
    b = blob(3)
    n = vertex_normals(b.points, b.faces)
    rng = np.random.default_rng(3)
    pick = rng.integers(0, len(b.points), 3000)
    d = np.cross(n[pick], rng.normal(size=(3000, 3)))          # tangent at their points
    d[:50] = n[pick[:50]]                                       # along the normal: no lean to give
    g = GuideArrays(b.points[pick] + 1e-4 * rng.normal(size=(3000, 3)), d, np.full(3000, np.nan))
    comb = comb_from_guides(b.points, b.faces, n, g, 0.5).comb
    assert np.isfinite(comb).all() and np.abs(np.einsum("ij,ij->i", comb, n)).max() < 1e-6
    assert np.linalg.norm(comb, axis=1).max() <= 0.5 + 1e-9
    lone = 50 + np.flatnonzero((np.bincount(pick[50:], minlength=len(b.points)) == 1)[pick[50:]])
    assert len(lone) > 5 and angle_deg(comb[pick[lone]], d[lone]).max() < 1e-3
