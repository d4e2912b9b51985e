"""Geometry stages on real meshes and generated hard cases."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from conftest import SHARED_MESHES, grid, shared, uv_sphere

from furpipe.convert.clean import clean, orientation_conflicts
from furpipe.errors import InputError
from furpipe.convert.fins import bald_fins, build_fins
from furpipe.convert.stages import build_geometry
from furpipe.ingest import load
from furpipe.mesh.data import MeshData
from furpipe.mesh.normals import vertex_normals
from furpipe.params import TOL, GeometryParams
from furpipe.convert.parameterize import parameterize


def reference_edges(faces: np.ndarray) -> set:
    """Unique undirected edges, computed the slow, obvious way."""
    return {frozenset((int(a), int(b))) for f in faces for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))}


def check_fin_contract(g):
    m, fins = g.mesh, g.fins
    assert fins.count == len(reference_edges(m.faces))
    assert len({frozenset(e) for e in fins.edges.tolist()}) == fins.count
    assert fins.st.shape == (2 * fins.count, 2)
    d = m.points[fins.edges[:, 1]] - m.points[fins.edges[:, 0]]
    length = np.linalg.norm(d, axis=1)
    s = fins.st.reshape(-1, 2, 2)
    ok = length > 0
    expect = (s[ok, 1] - s[ok, 0]) / (length[ok, None] * g.fin_tiling)
    np.testing.assert_allclose(fins.albedo_dudv[ok], expect, rtol=TOL.dudv_rtol, atol=1e-12)
    # each fin's face 0 holds the edge in that direction; face 1 holds it reversed or is -1
    f0 = m.faces[fins.faces[:, 0]]
    fwd = ((f0 == fins.edges[:, :1]) & (np.roll(f0, -1, axis=1) == fins.edges[:, 1:])).any(axis=1)
    assert fwd.all()
    has1 = fins.faces[:, 1] >= 0
    f1 = m.faces[fins.faces[has1, 1]]
    e1 = fins.edges[has1]
    assert ((f1 == e1[:, :1]).any(axis=1) & (f1 == e1[:, 1:]).any(axis=1)).all()
    for arr in (g.normals, fins.albedo_dudv, fins.st) + ((m.st,) if m.has_st else ()):
        assert np.isfinite(arr).all()
    if g.fur_st is not None:
        assert np.isfinite(g.fur_st.st).all() and g.fur_st.st_indices.shape == m.faces.shape
    np.testing.assert_allclose(np.linalg.norm(g.normals, axis=1), 1.0, atol=1e-9)


@pytest.mark.parametrize("name", SHARED_MESHES or ["<none>"])
def test_shared_mesh_through_geometry(name):
    path = shared(name)
    for mesh in load(path):
        g = build_geometry(mesh)
        check_fin_contract(g)
        assert g.tiling > 0 and g.mesh.has_st == mesh.has_st          # the albedo keeps its own st
        fur = g.fur_report["fur_st"]           # the fur's coordinates are even on every mesh
        assert fur["off_2x"] <= 0.01 and fur["spread"] <= 1.5 and fur["angle_deg"] <= 3.0, fur
        assert (g.fur_st is None) == (fur["source"] == "st")


def test_obj_keeps_seams_and_pairs_texture():
    m = load(shared("spot_triangulated.obj"))[0]
    assert m.st.shape == (3225, 2) and m.n_points == 2930
    assert m.albedo.endswith("spot_texture.png")
    q = load(shared("spot_quadrangulated.obj"))[0]
    assert q.n_faces == 2 * 2928


def test_gltf_flips_t_and_reads_embedded_texture():
    fox = load(shared("Fox.glb"))[0]
    assert fox.albedo_data is not None and fox.albedo_data[:4] == b"\x89PNG"
    g = build_geometry(fox)
    assert g.mesh.n_points == 290   # welded: closes the unindexed triangles
    assert g.clean_report.orientable


def _mesh(points, faces, st=None, sti=None, **kw):
    return MeshData(np.asarray(points, np.float64), np.asarray(faces, np.int64),
                    None if st is None else np.asarray(st, np.float64),
                    None if sti is None else np.asarray(sti, np.int64), **kw)


@pytest.mark.parametrize("offset,scale", [(1e6, 1.0), (0.0, 1e-5), (0.0, 1e5), (1e6, 1e-5)])
def test_translated_and_scaled_give_same_relative_results(offset, scale):
    p, f, st, si = uv_sphere()
    base = build_geometry(_mesh(p, f, st, si))
    moved = build_geometry(_mesh(p * scale + offset, f, st, si))
    np.testing.assert_array_equal(base.fins.edges, moved.fins.edges)
    np.testing.assert_array_equal(base.fins.faces, moved.fins.faces)
    # the input itself carries float64 rounding of offset * eps, relative to the mesh's size
    tol = max(1e-6, 100 * np.finfo(float).eps * offset / scale)
    np.testing.assert_allclose(moved.normals, base.normals, atol=tol)
    # tiles across the object are unchanged: per st unit where the fur uses st, per stage unit
    # (scaling with the object) where it has coordinates of its own
    k = scale if moved.fur_st is not None else 1.0
    np.testing.assert_allclose(moved.tiling * k, base.tiling, rtol=max(1e-6, tol))
    if base.fur_st is not None:     # ties in a symmetric mesh may break another way: the same quality
        for g in (base, moved):
            q = g.fur_st.quality
            assert q.off_2x <= 0.01 and q.spread <= 1.5 and q.angle_deg <= 3.0 and np.isfinite(g.fur_st.st).all()
        assert abs(moved.fur_st.charts - base.fur_st.charts) <= 0.3 * base.fur_st.charts + 1
    # du/dv is per stage unit: with the tile scaled too, it is unchanged
    np.testing.assert_allclose(moved.fins.albedo_dudv, base.fins.albedo_dudv, rtol=max(1e-5, tol), atol=1e-9)


def test_xatlas_far_from_origin_matches_near():
    p, f, _ = grid(12)
    z = np.sin(p[:, 0] * 3)[:, None] * 0.2
    p = np.concatenate([p[:, :2], z], 1)
    near, _ = parameterize(_mesh(p, f), force_xatlas=True)
    far, _ = parameterize(_mesh(p + 1e6, f), force_xatlas=True)
    assert near.st_indices.max() == far.st_indices.max()  # same charts, same seams


def test_slivers_give_finite_normals_and_fins():
    eps = np.tan(np.radians(1e-5))
    p = [[0, 0, 0], [1, 0, 0], [0.5, eps, 0], [0.5, -1, 0]]
    f = [[0, 1, 2], [0, 3, 1]]
    st = [[0, 0], [1, 0], [0.5, 0.5], [0.5, -0.5]]
    m = _mesh(p, f, st, f)
    n = vertex_normals(m.points, m.faces)
    assert np.isfinite(n).all() and np.allclose(np.linalg.norm(n, axis=1), 1)
    fins = build_fins(m.points, m.faces, m.st, m.st_indices, 3.0)
    assert fins.count == 5 and np.isfinite(fins.albedo_dudv).all()


def test_zero_area_and_zero_length_edges():
    p = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0]]       # point 3 coincides with 0
    f = [[0, 1, 2], [1, 3, 0]]                                 # second face has zero area
    m = _mesh(p, f, [[0, 0], [1, 0], [0, 1], [0, 0]], f)
    fins = build_fins(m.points, m.faces, m.st, m.st_indices, 2.0)
    assert np.isfinite(fins.albedo_dudv).all()
    assert (fins.albedo_dudv[fins.lengths == 0] == 0).all()
    c, rep = clean(m)
    assert c.n_faces == 1 and dict(((s, w), n) for s, w, n in rep.rows)[("degenerate", "zero-area faces removed")] == 1


def test_zero_normal_fallback():
    # every face degenerate at vertex 3 (a lone point on a line): fallback gives a unit normal
    p = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0]]
    f = [[0, 1, 2], [0, 1, 3], [1, 4, 3]]
    n = vertex_normals(np.array(p, float), np.array(f))
    assert np.isfinite(n).all() and np.allclose(np.linalg.norm(n, axis=1), 1)


def test_duplicate_vertices_and_faces_are_welded_and_removed():
    p, f, st = grid(3)
    p2 = np.concatenate([p, p + 1e-9])                     # every point twice, 1e-9 apart
    f2 = np.concatenate([f, f + len(p), f[:4]])             # second copy uses the duplicates
    m = _mesh(p2, f2, np.concatenate([st, st]), np.concatenate([f, f + len(p), f[:4]]))
    c, rep = clean(m)
    assert c.n_points == len(p) and c.n_faces == len(f)
    steps = {s for s, _, _ in rep.rows}
    assert {"weld", "duplicate faces"} <= steps


def test_duplicate_faces_and_unused_points_go_without_a_weld():
    """clean hands a mesh to pymeshlab only where a filter has work: a face repeated (turned
    over) and a point no face uses, on a mesh with nothing to weld, still go."""
    p, f, _ = grid(3)
    p2 = np.concatenate([p, [[5.0, 5.0, 5.0]]])                   # used by no face
    f2 = np.concatenate([f, f[2:3, ::-1]])
    c, rep = clean(_mesh(p2, f2))
    assert c.n_points == len(p) and c.n_faces == len(f), rep.rows
    assert {"duplicate faces", "unreferenced"} <= {s for s, _, _ in rep.rows}
    c, rep = clean(_mesh(p, f))                                      # nothing to do: nothing reported
    assert c.n_points == len(p) and c.n_faces == len(f) and not rep.rows


def test_weld_tolerance_is_the_documented_share_of_the_diagonal():
    """Corners split apart (a triangle soup, as STL gives) and moved by a quarter of the weld
    tolerance each (so any two copies of a point are within half of it) weld back into the
    sphere; copies set 2.5 tolerances apart stay apart."""
    sp, sf, _, _ = uv_sphere(24, 12)
    soup, soup_f = sp[sf].reshape(-1, 3), np.arange(3 * len(sf)).reshape(-1, 3)
    tol = TOL.weld_relative * np.linalg.norm(soup.max(0) - soup.min(0))
    d = np.random.default_rng(1).normal(size=soup.shape)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    c, _ = clean(_mesh(soup + 0.25 * tol * d, soup_f))
    assert c.n_points == len(sp), c.n_points
    apart = soup + np.arange(len(soup))[:, None] * [2.5 * tol, 0.0, 0.0]
    c, _ = clean(_mesh(apart, soup_f))
    assert c.n_points == len(soup), c.n_points


def test_points_may_weld_never_misses_a_close_pair():
    """The pre-check that lets clean skip pymeshlab's weld: for random clouds with one pair
    planted within the tolerance (any direction, any cell position) it always says yes; for the
    same clouds without the pair, no (their points are far apart)."""
    from furpipe.convert.clean import points_may_weld
    rng = np.random.default_rng(5)
    for _ in range(200):
        p = rng.random((300, 3)) * rng.choice([1e-3, 1.0, 1e4])
        tol = 1e-6 * np.linalg.norm(p.max(0) - p.min(0))
        assert not points_may_weld(p, tol)
        d = rng.normal(size=3)
        q = p[rng.integers(len(p))] + d / np.linalg.norm(d) * tol * rng.random()
        assert points_may_weld(np.concatenate([p, q[None]]), tol)
    assert not points_may_weld(np.zeros((1, 3)), 1.0) and points_may_weld(np.zeros((2, 3)), 1.0)


def test_weld_never_merges_st_across_a_seam():
    p, f, st, si = uv_sphere()
    c, _ = clean(_mesh(p, f, st, si))
    # the seam column keeps two st per point
    assert len(c.st) > c.n_points
    w = c.st[c.st_indices]
    seam_u = {0.0, 1.0}
    assert seam_u <= set(np.round(w[..., 0].ravel(), 9))


@pytest.mark.parametrize("k", [3, 4])
def test_edge_shared_by_k_faces(k):
    # k triangles sharing the edge (0, 1), like pages of a book
    ang = np.linspace(0, np.pi, k)
    tips = np.stack([np.zeros(k) + 0.5, np.cos(ang), np.sin(ang)], 1)
    p = np.concatenate([[[0, 0, 0], [1, 0, 0]], tips])
    f = np.stack([np.zeros(k, int), np.ones(k, int), np.arange(2, 2 + k)], 1)
    m = _mesh(p, f, p[:, :2], f)
    fins = build_fins(m.points, m.faces, m.st, m.st_indices, 1.0)
    i = np.flatnonzero((np.sort(fins.edges, axis=1) == [0, 1]).all(axis=1))[0]
    assert fins.faces[i].tolist() == [0, 1]      # the documented rule: first two faces
    c, rep = clean(m)
    from furpipe.mesh.topology import unique_edges
    e, inv = unique_edges(c.faces, c.n_points)
    assert np.bincount(inv).max() <= 2
    assert c.n_faces == k


def test_vertex_fans_find_the_points_pymeshlab_repairs():
    """clean runs pymeshlab's non-manifold-vertex repair only where vertex_fans finds a point
    with two fans: a bowtie, two closed surfaces touching at a point, a fan broken open in the
    middle; a closed sphere, an open grid and a non-orientable band have one fan per point."""
    from furpipe.convert.clean import vertex_fans
    bow_p = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]
    bow_f = [[0, 1, 2], [0, 3, 4]]
    tet = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    tets_p = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1]]
    tets_f = np.concatenate([tet, np.where(tet == 0, 0, tet + 3)])
    sp, sf, _, _ = uv_sphere(12, 6)
    gp, gf, _ = grid(3)
    # a fan around the centre of a hexagon with two opposite triangles removed: two fans there
    ang = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    hex_p = np.concatenate([[[0, 0, 0]], np.stack([np.cos(ang), np.sin(ang), 0 * ang], 1)])
    hex_f = np.array([[0, 1 + k, 1 + (k + 1) % 6] for k in (0, 1, 3, 4)])
    cases = {"bowtie": (bow_p, bow_f, 1), "touching tetrahedra": (tets_p, tets_f, 1), "broken fan": (hex_p, hex_f, 1),
             "sphere": (sp, sf, 0), "grid": (gp, gf, 0)}
    for name, (p, f, extra) in cases.items():
        f = np.asarray(f)
        used = len(np.unique(f))
        assert vertex_fans(f, len(p)) == used + extra, name
        c, rep = clean(_mesh(p, f))
        added = sum(n for step, what, n in rep.rows if step == "non-manifold vertices")
        assert added == extra, (name, rep.rows)
        assert vertex_fans(c.faces, c.n_points) == len(np.unique(c.faces)), name


def test_vertex_fans_walk_counts_as_the_graph_search():
    """vertex_fans walks round each point where every point may have one fan, and searches the
    corners' graph where one may not: both count the fans of the search, on seeded soups of few
    points (non-manifold points, edges of three faces, opposite windings), on closed and open
    meshes, and on a fan of more corners than a walk takes (left to the search)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from furpipe.convert.clean import _FAN_WALK, _corner_links, _manifold_pairs, _one_fan_each, vertex_fans

    def searched(f, n):          # the corners joined across two-face edges, searched
        m = len(f)
        out, inc = _corner_links(_manifold_pairs(f, n), m)
        u = np.concatenate([np.arange(3 * m)[out >= 0], np.arange(3 * m)[inc >= 0]])
        w = np.concatenate([out[out >= 0], inc[inc >= 0]])
        return connected_components(coo_matrix((np.ones(len(u)), (u, w)), shape=(3 * m, 3 * m)), directed=False)[0]

    rng = np.random.default_rng(7)
    cases = []
    for n in (4, 5, 6, 8, 12):
        for _ in range(40):
            f = rng.integers(0, n, size=(int(rng.integers(1, 3 * n)), 3))
            cases.append(f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])])
    cases += [uv_sphere(12, 6)[1], grid(3)[1], uv_sphere(12, 6)[1][:-5]]
    k = _FAN_WALK + 8            # a disc of k triangles round point 0
    ring = np.arange(k)
    cases.append(np.stack([np.zeros(k, np.int64), 1 + ring, 1 + (ring + 1) % k], 1))
    singles = 0
    for f in cases:
        if not len(f):
            continue
        n = int(f.max()) + 1
        used = len(np.unique(f))
        got, want = vertex_fans(f, n), searched(f, n)
        assert got == want, f.tolist()
        one = _one_fan_each(f, _corner_links(_manifold_pairs(f, n), len(f)))
        assert one == (want == used) or (not one and np.bincount(f.reshape(-1)).max() > _FAN_WALK)
        singles += one
    assert 10 < singles < len(cases) - 10          # both kinds were met


def test_open_strip_has_boundary_fins():
    p, f, st = grid(1)
    p = np.concatenate([p, [[2, 0, 0], [2, 1, 0]]])
    f = np.concatenate([f, [[1, 4, 5], [1, 5, 3]]])
    g = build_geometry(_mesh(p, f, p[:, :2], f))
    check_fin_contract(g)
    assert (g.fins.faces[:, 1] == -1).sum() == 6


def test_moebius_band_is_reported_not_crashed():
    n = 24
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = []
    for s in (-0.3, 0.3):
        pts.append(np.stack([(1 + s * np.cos(t / 2)) * np.cos(t), (1 + s * np.cos(t / 2)) * np.sin(t),
                             s * np.sin(t / 2)], 1))
    p = np.concatenate(pts)
    i = np.arange(n)
    j = (i + 1) % n
    # the last quad joins with a half twist: (n-1) -> 0 swaps the two rows
    a, b, c, d = i, j, np.where(j == 0, i * 0, j + n), i + n
    c = np.where(j == 0, 0, j + n)
    b = np.where(j == 0, n, j)
    f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    m = _mesh(p, f)
    from furpipe.convert.clean import vertex_fans
    assert vertex_fans(f, len(p)) == len(np.unique(f))          # one fan per point, twist or not
    c_mesh, rep = clean(m)
    assert not rep.orientable
    assert any("non-orientable" in w for _, w, _ in rep.rows)
    g = build_geometry(m)
    check_fin_contract(g)


def test_single_triangle():
    g = build_geometry(_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]))
    check_fin_contract(g)
    assert g.fins.count == 3 and (g.fins.faces[:, 1] == -1).all()


def test_every_st_equal_keeps_the_albedo_st_and_gives_the_fur_its_own():
    p, f, st, si = uv_sphere()
    g = build_geometry(_mesh(p, f, np.full_like(st, 0.5), si))
    assert g.uv_report.source == "input" and "degenerate" in g.uv_report.reason
    assert g.fur_st is not None and g.fur_report["fur_st"]["spread"] <= 1.5
    check_fin_contract(g)


def test_no_faces():
    m = _mesh([[0, 0, 0]], np.zeros((0, 3)))
    with pytest.raises(InputError, match="no faces"):
        build_geometry(m)
    fins = build_fins(m.points, m.faces, np.zeros((0, 2)), np.zeros((0, 3), np.int64), 1.0)
    assert fins.count == 0


def test_nan_and_out_of_range_in_arrays_are_input_errors():
    with pytest.raises(InputError, match="NaN"):
        _mesh([[0, 0, np.nan], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], source="x.obj")
    with pytest.raises(InputError, match="out of range"):
        _mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 3]])
    with pytest.raises(InputError, match="texture coordinate"):
        _mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], [[0, 0], [np.inf, 0], [0, 1]], [[0, 1, 2]])


def test_drop_bald_fins():
    p, f, st = grid(4)
    fins = build_fins(p, f, st, f, 1.0)
    dens = np.ones((8, 8))
    dens[:, :4] = 0    # left half of the picture bald
    bald = bald_fins(fins, dens)
    s = fins.st.reshape(-1, 2, 2)
    assert bald.any() and (~bald).any()
    assert (s[bald, :, 0] < 0.5 + 1e-9).all()


def test_no_clean_option_keeps_input():
    m = load(shared("bun_zipper_res2.ply"))[0]
    g = build_geometry(m, GeometryParams(clean=False))
    assert g.mesh.n_faces == m.n_faces and not g.clean_report.rows


def test_orientation_made_coherent():
    m = load(shared("triple_vierbein.obj"))[0]
    c, rep = clean(m)
    assert orientation_conflicts(c.faces, c.n_points) == 0 and rep.orientable


def test_a_meshs_areas_are_measured_once_and_again_for_new_arrays():
    """MeshData.face_areas / st_areas: the formulas' values, read-only (shared by the quality
    checks), and a mesh made by with_ measures its own."""
    from furpipe.fixtures.shapes import torus
    from furpipe.mesh.quality import signed_areas
    from furpipe.mesh.topology import face_areas_doubled
    m = torus(12, 6)
    assert m.face_areas is m.face_areas and not m.face_areas.flags.writeable
    assert np.array_equal(m.face_areas, 0.5 * face_areas_doubled(m.points, m.faces))
    assert np.array_equal(m.st_areas, signed_areas(m.st, m.st_indices))
    with pytest.raises(ValueError):
        m.st_areas[0] = 1.0
    big = m.with_(points=m.points * 2.0, st=m.st * 3.0)
    assert np.allclose(big.face_areas, 4.0 * m.face_areas) and np.allclose(big.st_areas, 9.0 * m.st_areas)
    assert m.with_(st=None, st_indices=None).st_areas is None


def test_row_groups_give_equal_rows_one_id():
    from furpipe.mesh.topology import row_groups
    rng = np.random.default_rng(7)
    a = rng.integers(-3, 3, (500, 3))            # many repeats, negative values too
    ids, n = row_groups(a)
    uniq, inv = np.unique(a, axis=0, return_inverse=True)
    assert n == len(uniq) and np.array_equal(ids, inv.reshape(-1))     # the same ids, in row order
    same = (a[:, None] == a[None]).all(axis=2)
    assert np.array_equal(same, ids[:, None] == ids[None])
    e, k = row_groups(np.zeros((0, 2), np.int64))
    assert k == 0 and e.shape == (0,)


def test_bounds_are_numpys_column_minima_and_maxima():
    from furpipe.mesh.topology import bounds, box_centre
    rng = np.random.default_rng(11)
    for a in (rng.normal(size=(1000, 3)) * 1e6, rng.normal(size=(7, 2)).astype(np.float32),
              rng.integers(-9, 9, (50, 3))):
        lo, hi = bounds(a)
        assert lo.dtype == a.dtype and np.array_equal(lo, a.min(axis=0)) and np.array_equal(hi, a.max(axis=0))
        assert np.array_equal(box_centre(a), (a.max(axis=0) + a.min(axis=0)) * 0.5)
    a = rng.normal(size=(20, 3))
    a[4, 1] = np.nan                              # NaN propagates, as numpy's reductions give it
    lo, hi = bounds(a)
    assert np.isnan(lo[1]) and np.isnan(hi[1]) and np.isfinite(lo[[0, 2]]).all()


def test_levels_built_in_a_callers_pool_are_the_levels_built_in_place():
    """build_geometry(pool=...) leaves the levels of detail building (convert writes meanwhile):
    the same levels, waited for on reading them, timed apart from the stages."""
    from concurrent.futures import ThreadPoolExecutor
    from furpipe.fixtures.shapes import torus
    m = torus(48, 24)
    here = build_geometry(m)
    assert "levels of detail" in here.timings and len(here.levels) >= 1
    with ThreadPoolExecutor(max_workers=1) as pool:
        there = build_geometry(m, pool=pool)
        assert "levels of detail" not in there.timings
        assert there.levels_seconds > 0 and len(there.levels) == len(here.levels)
    for a, b in zip(here.levels, there.levels):
        assert np.array_equal(a.corners, b.corners) and a.error == b.error
        assert np.array_equal(a.fins.edges, b.fins.edges)
    none = build_geometry(m, GeometryParams(lod_levels=0))
    assert none.levels == [] and none.levels_seconds == 0.0


@pytest.mark.parametrize("shape", ["torus", "spot"])
def test_levels_started_on_the_first_charts_are_the_levels_over_fur_st(shape, monkeypatch):
    """build_geometry starts the levels before the charts are flattened, over the first charts'
    seams. Where the density rounds split no chart (the torus) those levels are kept, else (spot)
    built again: either way they are the levels over fur:st's own seams, and the normals and
    fins, built beside the fur coordinates, are the ones built after them."""
    from concurrent.futures import ThreadPoolExecutor
    from furpipe.convert.furcoords import first_charts
    from furpipe.convert.lod import LOD_RATIOS, build_levels
    from furpipe.fixtures.shapes import torus
    from furpipe.mesh.topology import unique_inverse
    if shape == "torus":
        m = torus(64, 32)
    else:
        from furpipe.convert.run import bundled_sample
        m = load(bundled_sample())[0]          # spot: its density rounds split charts
    cleaned, _ = clean(m)
    monkeypatch.setattr("furpipe.convert.stages.GUESS_FACES", 0)     # guessed at any size here
    with ThreadPoolExecutor(max_workers=1) as pool:
        g = build_geometry(m, pool=pool)
        levels = g.levels
    assert g.fur_st is not None and len(levels) == len(LOD_RATIOS)
    first = first_charts(cleaned.points, cleaned.faces).chart
    kept = np.array_equal(unique_inverse(first)[1], g.fur_st.chart)
    assert kept == (shape == "torus")              # the case each mesh is here to test
    want = build_levels(g.mesh, g.fur_st.st_indices, g.fin_tiling)
    for a, b in zip(levels, want, strict=True):
        assert np.array_equal(a.corners, b.corners) and a.error == b.error
        assert np.array_equal(a.fins.edges, b.fins.edges) and np.array_equal(a.fins.dudv, b.fins.dudv)
    assert np.array_equal(g.normals, vertex_normals(g.mesh.points, g.mesh.faces, g.mesh.up_axis))
    f = build_fins(g.mesh.points, g.mesh.faces, g.mesh.st, g.mesh.st_indices, g.fin_tiling)
    assert np.array_equal(g.fins.edges, f.edges) and np.array_equal(g.fins.albedo_dudv, f.albedo_dudv)


def test_stages_queued_behind_another_meshs_levels_run_in_the_callers_thread():
    """A pool still busy (another mesh's levels) when the fur coordinates are done: the st
    report, normals and fins queued there run in the caller's thread, with the same results."""
    import threading
    from concurrent.futures import ThreadPoolExecutor
    from furpipe.fixtures.shapes import torus
    m = torus(64, 32)
    here = build_geometry(m)
    gate = threading.Event()
    with ThreadPoolExecutor(max_workers=1) as pool:
        busy = pool.submit(gate.wait, 60)
        g = build_geometry(m, pool=pool)
        assert not busy.done()                       # the pool never ran the side stages
        gate.set()
        levels = g.levels
    assert np.array_equal(g.normals, here.normals) and np.array_equal(g.fins.edges, here.fins.edges)
    assert g.uv_report == here.uv_report and {"parameterize", "normals", "fins"} <= set(g.timings)
    assert [lv.corners.tolist() for lv in levels] == [lv.corners.tolist() for lv in here.levels]


def test_seam_labels_split_vertices_as_fur_st_does():
    """A corner's chart splits and orders a point's corners as fur:st's indices do, so the GPU
    vertices (what the levels simplify) are the same from either."""
    from furpipe.convert.furcoords import fur_coordinates, seam_labels
    from furpipe.mesh.topology import gpu_vertices
    from furpipe.convert.run import bundled_sample
    m, _ = clean(load(bundled_sample())[0])
    fc = fur_coordinates(m.points, m.faces)
    for sets in ((m.st_indices,), ()):
        vp, *_, tris = gpu_vertices(m.faces, *sets, fc.st_indices)
        vp2, *_, tris2 = gpu_vertices(m.faces, *sets, seam_labels(fc.chart))
        assert np.array_equal(vp, vp2) and np.array_equal(tris, tris2)
        assert len(vp) > m.n_points                  # the seams did split vertices


def test_label_sums_equal_np_add_at_bit_for_bit():
    from furpipe.mesh.topology import label_sums
    rng = np.random.default_rng(3)
    lab = rng.integers(0, 40, 5000)
    v = rng.normal(size=(5000, 3)) * 10.0 ** rng.integers(-8, 8, (5000, 1))   # sums that round
    ref = np.zeros((45, 3))
    np.add.at(ref, lab, v)
    assert np.array_equal(label_sums(lab, v, 45), ref)
    assert label_sums(lab[:0], v[:0], 2).shape == (2, 3)


def test_stable_order_is_a_stable_argsort():
    from furpipe.mesh.topology import stable_order
    rng = np.random.default_rng(4)
    for key in (rng.integers(0, 7, 4000), rng.integers(0, 2 ** 40, 3000), np.zeros(9, np.int64),
                rng.integers(-5, 5, 300), np.array([2 ** 62, 1, 3, 1]), rng.integers(0, 9, 50).astype(np.uint32)):
        assert np.array_equal(stable_order(key), np.argsort(key, kind="stable"))    # ties in input order
        # (negative keys and keys too large for key x n + position: argsort itself)
    assert stable_order(np.zeros(0, np.int64)).shape == (0,)


def test_unique_inverse_is_numpys():
    from furpipe.mesh.topology import unique_inverse
    rng = np.random.default_rng(6)
    for key in (rng.integers(0, 50, 3000), rng.integers(-9, 9, 500), rng.integers(0, 2 ** 62, 300),
                np.zeros(0, np.int64), np.array([5], np.int32)):
        u, inv = unique_inverse(key)
        want_u, want_inv = np.unique(key, return_inverse=True)
        assert np.array_equal(u, want_u) and np.array_equal(inv, want_inv.reshape(-1)) and inv.dtype == np.int64


def test_label_argmin_is_the_first_of_a_stable_sort():
    from furpipe.mesh.topology import label_argmin
    rng = np.random.default_rng(7)
    for n, k in ((5000, 40), (300, 1), (50, 80)):
        lab = rng.integers(0, k, n)
        v = np.round(rng.normal(size=n), 1)                  # many ties
        v[rng.random(n) < 0.1] = np.inf                      # and infinities, as zero-area faces get
        o = np.lexsort((v, lab))
        starts = np.flatnonzero(np.r_[True, lab[o][1:] != lab[o][:-1]])
        want = np.full(k, -1)
        want[lab[o][starts]] = o[starts]
        assert np.array_equal(label_argmin(lab, v, k), want)   # a label with no rows: -1
    assert label_argmin(np.zeros(0, np.int64), np.zeros(0), 3).tolist() == [-1, -1, -1]


def test_morton_codes_interleave_the_axes():
    from furpipe.mesh.topology import morton_codes, quantize_box
    unit = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1023, 1023, 1023]])
    assert morton_codes(unit).tolist() == [1, 2, 4, 2 ** 30 - 1]
    cube = np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), -1).reshape(-1, 3)
    assert sorted(morton_codes(cube).tolist()) == list(range(64))      # one code per cell of a 4^3 block
    q = quantize_box(np.array([[0.0, -5.0, 1.0], [2.0, 5.0, 1.0], [np.nan, 0.0, 1.0]]))
    # a flat axis sits at 0; a NaN spoils its column's box, and the column then sits at 0 too: finite
    assert q.tolist() == [[0.0, 0.0, 0.0], [0.0, 1023.0, 0.0], [0.0, 511.5, 0.0]]


def test_levels_do_not_depend_on_how_the_mesh_is_numbered():
    """The simplifier takes the vertices in spatial order: a mesh renumbered at random gets
    levels of the same sizes and errors within a few percent, over valid base corners."""
    from furpipe.convert.lod import build_levels
    from furpipe.fixtures.shapes import torus
    m = torus(48, 24)
    rng = np.random.default_rng(5)
    pp, fp = rng.permutation(m.n_points), rng.permutation(m.n_faces)
    back = np.argsort(pp)
    m2 = m.with_(points=m.points[pp], faces=back[m.faces[fp]], st_indices=m.st_indices[fp])
    a, b = build_levels(m, None, 1.0), build_levels(m2, None, 1.0)
    assert len(a) == len(b) == 2
    for la, lb in zip(a, b):
        assert len(la.corners) == len(lb.corners)
        assert abs(lb.error - la.error) <= 0.1 * la.error
        f = m2.faces.reshape(-1)[lb.corners].reshape(-1, 3)
        assert lb.corners.max() < 3 * m2.n_faces and (f[:, 0] != f[:, 1]).all() and (f[:, 1] != f[:, 2]).all()


@pytest.mark.parametrize("chunk", [None, 7])
def test_obj_floats_equal_a_correctly_rounding_parse_bit_for_bit(monkeypatch, chunk):
    """ingest.numbers reads plain decimals as integers over a power of ten (Clinger's fast path)
    and hands the rest to np.fromstring: every bit equal, -0.0 included (and with chunks of 7
    tokens, so the slow ones fall across chunks)."""
    import furpipe.ingest.numbers as numbers
    from furpipe.ingest.numbers import parse_floats
    if chunk:
        monkeypatch.setattr(numbers, "_CHUNK", chunk)
    rng = np.random.default_rng(12)
    x = rng.normal(size=3000) * 10.0 ** rng.integers(-9, 9, 3000)
    toks = [f"{v:.{d}g}" for v, d in zip(x, rng.integers(1, 18, 3000))]        # some with exponents
    toks += [f"{v:.6f}" for v in x[:500]] + [f"{v:.12f}" for v in x[500:900]]
    toks += ["-0.0", "-0", "0", "+.5", "-.5", "5.", "007.25", "1e-05", "1E+3", "nan", "-inf", "123456789012345",
             "1234567890123456", "0.000000000000001", "9007199254740993", "-999999999999999.9"]
    text = ("  ".join(" ".join(toks[i:i + 3]) + "\n" for i in range(0, len(toks), 3))).encode()
    buf = np.frombuffer(text, np.uint8)
    sep = (buf == 32) | (buf == 10)
    starts = np.flatnonzero(~sep & np.r_[True, sep[:-1]])
    ends = np.flatnonzero(~sep & np.r_[sep[1:], True]) + 1
    got, fast = parse_floats(buf, starts, ends)
    want = np.fromstring(text, dtype=np.float64, sep=" ")     # noqa: NPY201 (Python's dtoa: correctly rounded)
    assert len(got) == len(want) == len(toks)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
    # most plain; the exponents and the long ones not (with chunks of 7, a chunk mostly of those is read whole)
    assert (0.5 * len(toks) if chunk is None else 0) < fast < len(toks)
    for bad, at in ((b"1.5 2..5 3\n", 1), (b"1e5 2 3.5x 4e1\n", 2),           # the token that is not a number,
                    (b"0.12345678901234567 1.5x 0.12345678901234567\n", 1)):   # among others off the fast path
        sep = np.frombuffer(bad, np.uint8) == 32
        sep[-1] = True
        s = np.flatnonzero(~sep & np.r_[True, sep[:-1]])
        with pytest.raises(ValueError) as e:
            parse_floats(np.frombuffer(bad, np.uint8), s, np.flatnonzero(~sep & np.r_[sep[1:], True]) + 1)
        assert e.value.args[0] == at
    # a chunk mostly off the fast path is read whole: the same bits
    longs = (" ".join(repr(v) for v in x[:2000].tolist()) + " 1.5 -0.0\n").encode()
    sep = np.frombuffer(longs, np.uint8) == 32
    sep[-1] = True
    got, fast = parse_floats(np.frombuffer(longs, np.uint8), np.flatnonzero(~sep & np.r_[True, sep[:-1]]),
                             np.flatnonzero(~sep & np.r_[sep[1:], True]) + 1)
    want = np.fromstring(longs, dtype=np.float64, sep=" ")     # noqa: NPY201
    assert fast < len(got) // 2 and np.array_equal(got.view(np.int64), want.view(np.int64))


@pytest.mark.parametrize("faces", [
    "f 1/1 2/2 3/3\nf 1/1 3/3 4/4 5/5\nf -1/-1 -2/-2 -3/-3\n",              # v/t, a polygon, relative
    "f 1/1/1 2/2/1 3/3/1\nf 4/4/2 5/5/2 1/1/2\n",                          # v/t/n
    "f 1 2 3\nf 3 4 5\n",                                                # v alone
    "f 1//1 2//1 3//1\n",                                                # v//n
    "f 1/1 2/2 3/3\nf 3 4 5\n",                                          # v/t and v mixed
    "f 1/1/1 2/2 3/3/1 4/4\nf 1/1 2/2 3/3\n",                            # two and three fields mixed
    "f 1/1 2/2/ 3/3\n",                                                  # a trailing slash
    "f 1/1 /2 3/3\n",                                                    # a leading one: no vertex
    "f 1/1 2/2 3/x\n",                                                   # not a number
    "f 1/1 2/2 0/3\n",                                                   # vertex 0
])
def test_obj_faces_read_by_stride_equal_the_counted_read(tmp_path, monkeypatch, faces):
    """Where every vertex group has the same slashes ("v/t", "v/t/n") the reader takes the
    numbers by stride: the same faces, st indices and notes as counting each group's fields,
    and the same message where the file is bad."""
    import furpipe.ingest.obj as obj
    p = tmp_path / "m.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 2 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0 2\n"
                 "vn 0 0 1\nvn 0 0 1\n" + faces)

    def read():
        try:
            m = obj.read_obj(p)
        except InputError as e:
            return str(e)
        return m.faces.tolist(), None if m.st_indices is None else m.st_indices.tolist(), m.notes
    calls = []
    real = obj._groups_counted
    monkeypatch.setattr(obj, "_groups_counted", lambda *a: calls.append(1) or real(*a))
    strided = read()
    assert (not calls) == (faces.startswith(("f 1/1 2/2 3/3\nf 1/1 3", "f 1/1/1 2/2/1")) or "0/3" in faces)
    monkeypatch.setattr(obj, "_slashes_each", lambda *a: 0)     # every group's fields counted
    assert read() == strided and calls[-1:] == [1]


def test_nearest_source_is_dijkstras_nearest_seed():
    """Rounds of relaxation give the labels of scipy's multi-source dijkstra (min_only): on
    random weighted graphs with nodes no seed reaches, and on a face graph."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra
    from furpipe.convert.furcoords import _face_frames, face_graph
    from furpipe.fixtures.shapes import torus
    from furpipe.mesh.topology import nearest_source
    rng = np.random.default_rng(8)
    graphs = []
    for n, e in ((3000, 6000), (500, 400), (40, 0)):           # sparse ones leave nodes unreached
        i, j = rng.integers(0, n, e), rng.integers(0, n, e)
        w = rng.random(e) + 1e-3
        g = csr_matrix((np.r_[w, w], (np.r_[i, j], np.r_[j, i])), shape=(n, n))
        graphs.append((g, np.unique(rng.integers(0, n, max(1, n // 50)))))
    m = torus(64, 32)
    frames = _face_frames(m.points, m.faces)
    g = face_graph(m.points, m.faces, frames[0], frames[2], 2.0)
    graphs.append((g, np.arange(0, m.n_faces, 97)))
    for g, seeds in graphs:
        _, _, src = dijkstra(g, directed=False, indices=seeds, min_only=True, return_predecessors=True)
        want = np.where(src < 0, -1, np.searchsorted(seeds, src))
        for rounds_from in (0, 10 ** 9):                       # the rounds, and dijkstra itself
            got = nearest_source(g, seeds, rounds_from)
            assert got.dtype == np.int64 and np.array_equal(got, want)
    assert (nearest_source(*graphs[2], 0) >= 0).sum() == len(graphs[2][1])   # no edges: the seeds only


def _charting_threads(monkeypatch, fail_beside: bool = False):
    """Record the thread of every first_charts call build_geometry makes (True: this one); with
    fail_beside, those in the pool raise."""
    import threading
    from furpipe.convert import stages
    calls, real = [], stages.first_charts

    def counted(*a, **k):
        calls.append(threading.current_thread() is threading.main_thread())
        if fail_beside and not calls[-1]:
            raise MemoryError("a failure beside clean")
        return real(*a, **k)
    monkeypatch.setattr(stages, "first_charts", counted)
    return calls


@pytest.mark.parametrize("case", ["unchanged", "repaired", "queued", "failed"])
def test_charts_grown_beside_clean_give_the_same_geometry(case, monkeypatch):
    """The first charts grow in the pool while clean runs, on its guess that it changes nothing.
    Where it does not (a torus), they are used and the fur coordinates, normals, fins and levels
    are those of the path without them; where clean repairs the mesh (a duplicate face), the
    pool is still busy with another mesh, or the work beside clean fails, they are grown again
    here, with the same results."""
    import threading
    from concurrent.futures import ThreadPoolExecutor
    from furpipe.fixtures.shapes import torus
    m = torus(64, 32)
    if case == "repaired":
        m = m.with_(faces=np.r_[m.faces, m.faces[:1]], st_indices=np.r_[m.st_indices, m.st_indices[:1]])
    monkeypatch.setattr("furpipe.convert.stages.EARLY_CHARTS_FACES", 10 ** 9)
    monkeypatch.setattr("furpipe.convert.stages.GUESS_FACES", 0)
    want = build_geometry(m)
    want_levels = want.levels
    monkeypatch.setattr("furpipe.convert.stages.EARLY_CHARTS_FACES", 0)
    calls = _charting_threads(monkeypatch, fail_beside=case == "failed")
    gate = threading.Event()
    with ThreadPoolExecutor(max_workers=1) as pool:
        if case == "queued":
            busy = pool.submit(gate.wait, 60)
        g = build_geometry(m, pool=pool)
        gate.set()
        levels = g.levels
    assert calls == {"unchanged": [False], "repaired": [False, True], "queued": [True], "failed": [False, True]}[case]
    a, b = g.fur_st, want.fur_st
    assert np.array_equal(a.st, b.st) and np.array_equal(a.st_indices, b.st_indices) and np.array_equal(a.chart, b.chart)
    assert np.array_equal(g.normals, want.normals) and np.array_equal(g.mesh.faces, want.mesh.faces)
    assert np.array_equal(g.fins.edges, want.fins.edges) and np.array_equal(g.fins.albedo_dudv, want.fins.albedo_dudv)
    assert g.uv_report == want.uv_report and {"parameterize", "normals", "fins"} <= set(g.timings)
    assert g.fur_report == want.fur_report            # the st's quality too, measured beside clean or not
    from furpipe.mesh.quality import signed_areas
    from furpipe.mesh.topology import face_areas_doubled
    assert np.array_equal(g.mesh.face_areas, 0.5 * face_areas_doubled(g.mesh.points, g.mesh.faces))  # taken or not
    assert np.array_equal(g.mesh.st_areas, signed_areas(g.mesh.st, g.mesh.st_indices))
    for x, y in zip(levels, want_levels, strict=True):
        assert np.array_equal(x.corners, y.corners) and x.error == y.error
    if case == "queued":
        assert busy.done()


def test_no_charts_grow_beside_clean_where_the_fur_uses_st(monkeypatch):
    monkeypatch.setattr("furpipe.convert.stages.EARLY_CHARTS_FACES", 0)
    calls = _charting_threads(monkeypatch)
    from furpipe.fixtures.shapes import torus
    g = build_geometry(torus(64, 32), GeometryParams(fur_on_st=True))
    assert g.fur_st is None and calls == []


def test_gpu_vertices_number_corners_as_a_sort_per_index_set():
    """One sort over (point, index, ...) keys numbers the GPU vertices as sorting set by set
    did, where the keys fit int64 and where they must be numbered between sets."""
    from furpipe.mesh.topology import gpu_vertices, unique_inverse
    rng = np.random.default_rng(9)
    f = rng.integers(0, 900, (3000, 3))
    for sets in ((rng.integers(0, 5, (3000, 3)),), (rng.integers(0, 5, (3000, 3)), rng.integers(0, 9000, (3000, 3))),
                 (rng.integers(0, 2 ** 40, (3000, 3)), rng.integers(0, 2 ** 40, (3000, 3)))):   # the last overflows
        inv = f.reshape(-1)
        for ix in sets:
            _, inv = unique_inverse(inv * (int(ix.max()) + 1) + ix.reshape(-1))
        vp, *per_set, tris = gpu_vertices(f, *sets)
        assert np.array_equal(tris.reshape(-1), inv) and np.array_equal(vp[tris], f)
        for ix, v in zip(sets, per_set):
            assert np.array_equal(v[tris], ix)


def test_is_renumbering_is_unique_inverse_compared():
    """is_renumbering(a, b) says whether b is unique_inverse(a)[1], by a table where a's values
    are dense and by the sort where they are sparse or negative."""
    from furpipe.mesh.topology import is_renumbering, unique_inverse
    rng = np.random.default_rng(10)
    for _ in range(400):
        n = int(rng.integers(0, 40))
        a = rng.integers(-3 if rng.random() < 0.1 else 0, int(rng.choice([5, 30, 10 ** 6])), n)
        b = unique_inverse(a)[1]
        cases = [b]
        if n:
            c = b.copy()
            c[rng.integers(0, n)] += int(rng.choice([-1, 1, 2]))
            cases += [c, rng.permutation(int(b.max()) + 1)[b], b - 1, b[::-1]]
        for c in cases:
            assert is_renumbering(a, c) == np.array_equal(b, c)
    assert not is_renumbering(np.zeros(3, int), np.zeros(2, int))


def test_unordered_components_count_and_group_as_the_ordered():
    """face_components(ordered=False) skips the renumbering: the same count (unused points
    are no component) and the same faces together."""
    from furpipe.mesh.topology import face_components
    rng = np.random.default_rng(11)
    for _ in range(20):
        n = int(rng.integers(3, 200))
        f = rng.integers(0, n, (int(rng.integers(1, 60)), 3))
        k, lab = face_components(f, n + 7)                 # seven unused points at the end
        k2, lab2 = face_components(f, n + 7, ordered=False)
        assert k == k2 and len(np.unique(np.stack([lab, lab2], 1), axis=0)) == k
    assert face_components(np.zeros((0, 3), int), 4, ordered=False)[0] == 0


def test_manifold_pairs_from_the_edges_order_equal_a_sort_of_them():
    """clean pairs each two-face edge's directed edges from unique_edges' stable order: the
    pairs a stable sort of those directed edges by edge gives, on meshes with boundaries,
    non-manifold edges and repeated faces."""
    from furpipe.convert.clean import _manifold_pairs
    from furpipe.fixtures.shapes import torus
    from furpipe.mesh.topology import stable_order, unique_edges
    rng = np.random.default_rng(12)
    t = torus(24, 12)
    for f in (t.faces, t.faces[:-40], np.r_[t.faces, t.faces[:5], t.faces[3:9, ::-1]], rng.integers(0, 30, (200, 3))):
        n = int(f.max()) + 1
        edges, inv = unique_edges(f, n)
        cnt = np.bincount(inv, minlength=len(edges))
        rows = np.flatnonzero(cnt[inv] == 2)
        pair = rows[stable_order(inv[rows])].reshape(-1, 2)
        ok = pair[:, 0] // 3 != pair[:, 1] // 3
        mp = _manifold_pairs(f, n)
        assert np.array_equal(mp.rows, pair[ok]) and np.array_equal(mp.fa, pair[ok, 0] // 3)


@pytest.mark.parametrize("layout", ["blocks", "interleaved", "crlf and tabs"])
def test_obj_layouts_read_the_same_arrays(tmp_path, layout):
    """The reader copies a block of records whole and masks records spread between others;
    CR and tab bytes are blanks. Each layout reads the arrays of the plain one."""
    from furpipe.fixtures.shapes import torus
    from furpipe.ingest.obj import read_obj
    m = torus(6, 4)
    v = ["v " + " ".join(map(repr, map(float, q))) for q in m.points]
    vt = ["vt " + " ".join(map(repr, map(float, q))) for q in m.st]
    f = [f"f {a + 1}/{d + 1} {b + 1}/{e + 1} {c + 1}/{g + 1}" for (a, b, c), (d, e, g) in zip(m.faces, m.st_indices)]
    plain = tmp_path / "plain.obj"
    plain.write_text("\n".join(v + vt + f) + "\n")
    if layout == "blocks":
        text = "# blocks\n" + "\n".join(v + vt + ["o x"] + f) + "\n"
    elif layout == "interleaved":
        text = "\n".join(sum(([a, "# c"] for a in v), []) + sum(([a, "g g"] for a in vt), []) + f) + "\n"
    else:
        text = "\r\n".join(line.replace(" ", "\t", 1) for line in v + vt + f) + "\r\n"
    other = tmp_path / "other.obj"
    other.write_bytes(text.encode())
    a, b = read_obj(plain), read_obj(other)
    for x, y in ((a.points, b.points), (a.faces, b.faces), (a.st, b.st), (a.st_indices, b.st_indices)):
        assert x.dtype == y.dtype and np.array_equal(x, y)
    assert np.array_equal(a.points, m.points) and np.array_equal(a.faces, m.faces)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_obj_mapped_and_piped_read_the_same_and_the_map_goes(tmp_path):
    """A regular file is mapped, a pipe read (no mapping there): the same arrays and notes, and
    the same messages; no array read keeps the mapping, which is gone once the reader returns."""
    import threading
    from furpipe.fixtures.shapes import torus
    from furpipe.ingest.obj import _file_bytes, read_obj
    m = torus(6, 4)
    maps = Path("/proc/self/maps")                  # Linux: the process's mappings, by file
    text = "\n".join(["mtllib a.mtl"] + ["v " + " ".join(map(repr, map(float, q))) for q in m.points]
                     + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in m.faces]) + "\n"

    def read(p):
        try:
            r = read_obj(p)
        except InputError as e:
            return str(e).replace(str(p), "FILE")
        return [None if a is None else (a.dtype.str, a.shape, a.tobytes()) for a in (r.points, r.faces, r.st)], \
            r.notes, r.mtllib
    for body in (text, text[:-1], "  \n\n", "f 1 2 3\n"):
        plain, pipe = tmp_path / "plain.obj", tmp_path / "pipe.obj"
        plain.write_text(body)
        if pipe.exists():
            pipe.unlink()
        os.mkfifo(pipe)
        writer = threading.Thread(target=pipe.write_text, args=(body,))
        writer.start()
        got_pipe, got_plain = read(pipe), read(plain)
        writer.join()
        assert got_pipe == got_plain
        if maps.exists():
            assert str(plain) not in maps.read_text()
    held = _file_bytes(plain)
    assert type(held).__name__ == "mmap" and held[:1] == b"f"
    assert not maps.exists() or str(plain) in maps.read_text()     # so the checks above can fail


def test_fur_coordinates_measures_are_made_beside(monkeypatch):
    """build_geometry's flattening leaves its report's measures (seams, quality) to the pool,
    after the levels, or makes them itself where the pool is still on the levels: once, in one
    thread or the other, equal to those fur_coordinates makes at once. A Later is made once."""
    import threading
    from concurrent.futures import ThreadPoolExecutor
    from furpipe.convert import furcoords
    from furpipe.fixtures.shapes import torus
    here = []
    real = furcoords.coordinate_quality
    monkeypatch.setattr(furcoords, "coordinate_quality",
                        lambda *a, **k: here.append(threading.current_thread() is threading.main_thread()) or real(*a, **k))
    with ThreadPoolExecutor(max_workers=1) as pool:           # no levels: the pool is free for them
        build_geometry(torus(64, 32), GeometryParams(lod_levels=0), pool=pool)
    assert here == [False]
    here.clear()
    with ThreadPoolExecutor(max_workers=1) as pool:
        g = build_geometry(torus(64, 32), pool=pool)
        g.levels
    assert len(here) == 1
    want = furcoords.fur_coordinates(g.mesh.points, g.mesh.faces)
    assert len(here) == 2 and g.fur_st.report() == want.report() and g.fur_report["fur_st"]["charts"] == want.charts
    calls = []
    later = furcoords.Later(lambda: calls.append(1) or len(calls))
    assert [later(), later()] == [1, 1] and calls == [1]


OBJ_CASES = [
    "f 1/1 2/2 3/3\nf 1/1 3/3 4/4 5/5\nf -1/-1 -2/-2 -3/-3\n",
    "f 1/1/1 2/2/1 3/3/1\nf 4/4/2 5/5/2 1/1/2\n",
    "f 1 2 3\nf 3 4 5\n",
    "f 1//1 2//1 3//1\n",
    "f 1/1 2/2 3/3\nf 3 4 5\n",
    "f 1/1/1 2/2 3/3/1 4/4\nf 1/1 2/2 3/3\n",
    "f 1/1 2/2/ 3/3\n",
    "f 1/1 /2 3/3\n",
    "f 1/1 2/2 3/x\n",
    "f 1/1 2/2 0/3\n",
    "f / / /\nf 1 2 3\n",
    "f / / /\n",
    "f \nf 1 2 3\nf \n",
    "v 9 9\nf 1 2 3\n",
    "vt 0.5\nf 1/1 2/2 3/3\n",
    "v 1 2 nan\nf 1 2 3\n",
    "v 1e400 0 0\nv 0 x 0\nf 1 2 3\n",
]


@pytest.mark.parametrize("faces", OBJ_CASES)
def test_obj_read_in_spans_equals_the_whole_read(tmp_path, monkeypatch, faces):
    """The reader scans and reads its records a few MB of whole lines at a time (_SCAN). Spans
    of a few bytes give the arrays, notes and messages of one span for the whole file."""
    import furpipe.ingest.obj as obj
    p = tmp_path / "m.obj"
    body = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 2 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0 2\n"
    p.write_text(body + "# a comment\n" + faces * 3 + body.replace("v", "v", 1))

    def read():
        try:
            m = obj.read_obj(p)
        except InputError as e:
            return str(e)
        return [None if a is None else (a.dtype.str, a.shape, a.tobytes()) for a in (m.points, m.faces, m.st, m.st_indices)], \
            m.notes
    whole = read()
    for scan in (1, 7, 64):
        monkeypatch.setattr(obj, "_SCAN", scan)
        assert read() == whole, scan


def test_signed_areas_by_columns_are_the_corner_gathers_bit_for_bit():
    """signed_areas takes corner_signed_areas' arithmetic one column at a time: the same bits
    in either float, through NaN and overflow, and integer coordinates measured as floats."""
    from furpipe.mesh.quality import corner_signed_areas, signed_areas
    rng = np.random.default_rng(13)
    for dt in (np.float64, np.float32):
        with np.errstate(all="ignore"):
            st = (rng.normal(size=(400, 2)) * 10.0 ** rng.integers(-150, 150, (400, 1))).astype(dt)
            st[3] = np.nan
            idx = rng.integers(0, 400, (3000, 3))
            got, want = signed_areas(st, idx), corner_signed_areas(np.take(st, idx, axis=0))
        assert got.dtype == want.dtype and np.array_equal(got.view(np.uint8), want.view(np.uint8))
    assert signed_areas(np.array([[0, 0], [2, 0], [0, 2]]), np.array([[0, 1, 2]])).tolist() == [2.0]
    assert signed_areas(np.zeros((0, 2)), np.zeros((0, 3), int)).shape == (0,)


def test_fins_made_here_while_the_charts_grow(monkeypatch):
    """Where the charts beside clean still grow when the st report and the normals are done,
    this thread makes the fins over the charts' sorted edges (the pool goes on to the levels):
    the fins, fur coordinates and levels of the path without the guess."""
    import threading
    from concurrent.futures import ThreadPoolExecutor
    from furpipe.convert import stages
    from furpipe.fixtures.shapes import torus
    m = torus(64, 32)
    monkeypatch.setattr(stages, "EARLY_CHARTS_FACES", 10 ** 9)
    monkeypatch.setattr(stages, "GUESS_FACES", 0)
    want = build_geometry(m)
    want_levels = want.levels
    monkeypatch.setattr(stages, "EARLY_CHARTS_FACES", 0)
    gate, here = threading.Event(), []
    real_charts, real_fins = stages.first_charts, stages.build_fins

    def charts(*a, **k):
        gate.wait(30)                    # the charts grow until the fins are made
        return real_charts(*a, **k)

    def fins(*a, **k):
        here.append(threading.current_thread() is threading.main_thread())
        out = real_fins(*a, **k)
        gate.set()
        return out
    monkeypatch.setattr(stages, "first_charts", charts)
    monkeypatch.setattr(stages, "build_fins", fins)
    with ThreadPoolExecutor(max_workers=1) as pool:
        g = build_geometry(m, pool=pool)
        levels = g.levels
    assert here == [True]
    assert np.array_equal(g.fins.edges, want.fins.edges) and np.array_equal(g.fins.st, want.fins.st)
    assert np.array_equal(g.fins.albedo_dudv, want.fins.albedo_dudv) and np.array_equal(g.fur_st.st, want.fur_st.st)
    for x, y in zip(levels, want_levels, strict=True):
        assert np.array_equal(x.corners, y.corners)
