"""Fur coordinates: even density on any mesh, hard cases, colour across two coordinate sets."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import SHARED_MESHES, grid, shared, uv_sphere

from furpipe.convert.furcoords import flatten_charts, fur_coordinates, seams
from furpipe.mesh.quality import coordinate_quality
from furpipe.params import FurCoordParams


def even(q) -> bool:
    return q.off_2x <= 0.01 and q.spread <= 1.5 and q.angle_deg <= 3.0


def blob(seed: int, nu: int = 64, nv: int = 32):
    """A sphere with seeded low-frequency bumps: an organic shape no test data holds."""
    p, f, _, _ = uv_sphere(nu, nv)
    rng = np.random.default_rng(seed)
    k = rng.normal(size=(6, 3))
    r = 1 + 0.25 * np.sin(p @ k.T * 2.0).sum(axis=1) / 6
    return p * r[:, None], f


def tube(n: int = 96, m: int = 16):
    """A thin torus knot tube: strong curvature, a closed strip around every point."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    c = np.stack([np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), -np.sin(3 * t)], 1)
    tan = np.gradient(c, axis=0)
    tan /= np.linalg.norm(tan, axis=1, keepdims=True)
    ref = np.cross(tan, [0.0, 0.0, 1.0])
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    b = np.cross(tan, ref)
    a = np.linspace(0, 2 * np.pi, m, endpoint=False)
    pts = (c[:, None] + 0.3 * (np.cos(a)[None, :, None] * ref[:, None] + np.sin(a)[None, :, None] * b[:, None]))
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    v = lambda i, j: (i % n) * m + (j % m)  # noqa: E731
    q = np.stack([v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)], -1).reshape(-1, 4)
    f = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    return pts.reshape(-1, 3), f


@pytest.mark.parametrize("make", [lambda: blob(1), lambda: blob(7), tube, lambda: uv_sphere(48, 24)[:2]],
                         ids=["blob1", "blob7", "tube", "sphere"])
def test_unseen_shapes_get_even_coordinates(make):
    p, f = make()
    fc = fur_coordinates(p, f)
    assert even(fc.quality), fc.report()
    assert fc.quality.flipped <= 0.01 and np.isfinite(fc.st).all()
    assert fc.st_indices.shape == f.shape and fc.st_indices.max() < len(fc.st)
    # one world scale: the coordinates' total area is the surface's
    from furpipe.mesh.quality import signed_areas
    from furpipe.mesh.topology import face_areas_doubled
    np.testing.assert_allclose(np.abs(signed_areas(fc.st, fc.st_indices)).sum(),
                               0.5 * face_areas_doubled(p, f).sum(), rtol=1e-6)


@pytest.mark.parametrize("name", [n for n in SHARED_MESHES if n != "skull.obj"] or ["<none>"])
def test_shared_meshes_get_even_coordinates(name):
    from furpipe.convert.clean import clean
    from furpipe.ingest import load
    for m in load(shared(name)):
        c, _ = clean(m)
        fc = fur_coordinates(c.points, c.faces)
        assert even(fc.quality), (name, fc.report())


def test_same_input_same_coordinates():
    p, f = blob(3)
    a, b = fur_coordinates(p, f), fur_coordinates(p, f)
    np.testing.assert_array_equal(a.st, b.st)
    np.testing.assert_array_equal(a.st_indices, b.st_indices)


@pytest.mark.parametrize("offset,scale", [(0.0, 1e-6), (0.0, 1e6), (1e6, 1.0), (-3e7, 50.0)])
def test_tiny_huge_and_far_meshes(offset, scale):
    p, f = blob(2, 32, 16)
    fc = fur_coordinates(p * scale + offset, f)
    assert np.isfinite(fc.st).all() and even(fc.quality), fc.report()
    # stage units: the coordinates scale with the mesh, and stay near each chart's origin
    assert np.abs(fc.st).max() < 4 * scale


def test_degenerate_faces_and_pieces_stay_finite():
    p, f, _ = grid(6)
    # a second piece far away, a zero-area face, a repeated-index face, a lone sliver
    q = p + [10.0, 0, 0]
    pts = np.concatenate([p, q, [[0, 0, 0], [1e-12, 0, 0], [2e-12, 0, 0]]])
    n = len(p)
    extra = np.array([[2 * n, 2 * n + 1, 2 * n + 2], [0, 0, 1]])
    faces = np.concatenate([f, f + n, extra])
    fc = fur_coordinates(pts, faces)
    assert np.isfinite(fc.st).all() and fc.charts >= 2
    assert fc.quality.off_2x <= 0.01


def test_single_triangle_and_planar_grid_are_exact():
    fc = fur_coordinates(np.array([[0.0, 0, 0], [2, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    t = fc.st[fc.st_indices[0]]
    assert np.linalg.norm(t[1] - t[0]) == pytest.approx(2.0) and np.linalg.norm(t[2] - t[0]) == pytest.approx(1.0)
    p, f, _ = grid(10)
    fc = fur_coordinates(p, f)
    assert fc.charts == 1 and fc.seam_edges == 0
    assert fc.quality.spread == pytest.approx(1.0, abs=1e-9) and fc.quality.angle_deg < 1e-6


def _one_chart_quality(p, f, params):
    st = flatten_charts(p, f, np.zeros(len(f), np.int64), params)
    idx = np.arange(3 * len(f)).reshape(-1, 3)
    return st, coordinate_quality(p, f, st.reshape(-1, 2), idx)


@pytest.mark.parametrize("height, solved", [(0.08, False), (0.6, True)])
def test_flat_charts_keep_their_projection_and_steep_ones_are_solved(height, solved):
    """A chart flat enough (no face tilted past flat_deg, angles moved by at most flat_angle_deg
    on average) keeps its projection; a steeper one is solved by LSCM. Both come out even."""
    p, f, _ = grid(24)
    p[:, 2] = height * np.sin(3 * p[:, 0]) * np.cos(2 * p[:, 1])
    st, q = _one_chart_quality(p, f, FurCoordParams())
    st_solved, q_solved = _one_chart_quality(p, f, FurCoordParams(flat_deg=0.0))
    if solved:
        np.testing.assert_array_equal(st, st_solved)
    else:
        assert np.abs(st - st_solved).max() > 1e-6          # the projection, not the solve
        assert q.angle_deg <= FurCoordParams().flat_angle_deg and q.spread < 1.1
        assert q_solved.angle_deg < q.angle_deg
    assert even(q) and q.flipped == 0.0 and np.isfinite(st).all()


def test_seams_count_edges_whose_sides_differ():
    p, f, st = grid(2)
    # st_indices = faces: no seams; a separate index per face: every interior edge a seam
    assert seams(p, f, f) == (0, 0.0)
    own = np.arange(f.size).reshape(f.shape)
    n, length = seams(p, f, own)
    interior = 3 * len(f) // 2 - 4        # edges of 2 faces in a 2 x 2 grid
    assert n == interior and length > 0


def test_chart_seams_equal_seams_over_chart_vertices():
    """fur_coordinates counts its seams from the face graph's sorted edges and the charts: the
    same count and length, bit for bit, as seams() over its chart vertices, on a torus and on a
    mesh with three and four faces on an edge (before clean splits them), any chart labels."""
    from furpipe.convert.furcoords import _chart_vertices, chart_seams
    from furpipe.mesh.topology import sorted_edges
    from furpipe.fixtures.shapes import torus
    t = torus(24, 12)
    fan = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4], [1, 0, 5], [2, 1, 6]])       # edge 0-1: four faces
    pts = np.random.default_rng(1).normal(size=(7, 3))
    rng = np.random.default_rng(8)
    for points, faces in ((t.points, t.faces), (pts, fan)):
        for k in (1, 3, 40):
            _, chart = np.unique(rng.integers(0, k, len(faces)), return_inverse=True)
            corners = _chart_vertices(faces, chart, len(points))[2]
            want = seams(points, faces, corners)
            assert chart_seams(points, sorted_edges(faces, len(points)), chart) == want
            assert (want[0] > 0) == (k > 1)


def test_coordinate_quality_sees_uneven_density():
    p, f, st = grid(16)
    assert even(coordinate_quality(p, f, st, f))
    warped = st.copy()
    warped[:, 0] = st[:, 0] ** 3                 # squeezed towards s = 0
    q = coordinate_quality(p, f, warped, f)
    assert q.spread > 5 and q.off_2x > 0.2


def test_each_hair_keeps_the_albedo_at_its_root_across_two_coordinate_sets():
    """fur:st and st differ by a rotation and a scale: the shader's lookup (its CPU mirror,
    st + J src / tiling with J from st_jacobian) lands on the albedo st of the hair's root."""
    from furpipe.mesh.topology import gpu_vertices
    from furpipe.preview.geometry import st_jacobian
    p, f, st = grid(8)
    ang, k = np.radians(35.0), 2.7
    R = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    fst = st @ (k * R).T + [3.0, -1.0]                   # fur coordinates
    vp, vs, vf, tris = gpu_vertices(f, f, f)
    J = st_jacobian(st, f, fst, f, tris, len(vp)).astype(np.float64)
    want = np.linalg.inv(k * R)                          # d st / d fur:st
    np.testing.assert_allclose(J.reshape(-1, 2, 2).transpose(0, 2, 1), np.broadcast_to(want, (len(vp), 2, 2)),
                               rtol=1e-5, atol=1e-6)
    rng = np.random.default_rng(0)
    tiling = 4.0
    pix_f = rng.uniform(3.5, 4.5, (200, 2))              # a pixel, in fur coordinates
    src = rng.uniform(-0.3, 0.3, (200, 2))               # its hair's root offset, in tile units
    pix_st = (pix_f - [3.0, -1.0]) @ want.T
    jac = J[0].reshape(2, 2).T                           # columns (d st/du, d st/dv), as the shader's mat2
    looked_up = pix_st + (src / tiling) @ jac.T
    root_st = (pix_f + src / tiling - [3.0, -1.0]) @ want.T
    np.testing.assert_allclose(looked_up, root_st, atol=1e-6)


def test_strand_roots_are_uniform_per_unit_area_on_spot():
    from furpipe.convert.clean import clean
    from furpipe.furtex import HairParams
    from furpipe.furtex.hairs import generate
    from furpipe.ingest import load
    from furpipe.mesh.normals import vertex_normals
    from furpipe.bench.strands import grow
    from furpipe.mesh.topology import face_areas_doubled
    from furpipe.convert.run import bundled_sample
    m, _ = clean(load(bundled_sample())[0])
    fc = fur_coordinates(m.points, m.faces)
    hairs = generate(HairParams(hairs=200, resolution=32, shells=4))
    tile = 0.05
    s = grow(m.points, m.faces, m.st, m.st_indices, vertex_normals(m.points, m.faces), hairs, 1.0 / tile, 0.01,
             tile, 2, fc.st, fc.st_indices)
    area = 0.5 * face_areas_doubled(m.points, m.faces)
    rate = hairs.count / tile ** 2                     # hairs per unit area
    assert len(s.face) == pytest.approx(rate * area.sum(), rel=0.03)
    # per region (16 spatial slabs along the longest axis): counts within Poisson noise of the area
    axis = np.argmax(np.ptp(m.points, axis=0))
    c = m.points[m.faces].mean(axis=1)[:, axis]
    region = np.clip(((c - c.min()) / np.ptp(c) * 16).astype(int), 0, 15)
    expect = rate * np.bincount(region, weights=area, minlength=16)
    got = np.bincount(region[s.face], minlength=16)
    z = (got - expect) / np.sqrt(expect)
    assert np.abs(z).max() < 6, z      # partial tiles at chart edges add a little to Poisson (uneven st: z ~ 480)
