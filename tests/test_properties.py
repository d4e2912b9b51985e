"""Property-based tests (hypothesis) of the stages whose math can go wrong. Each property is in
its test's docstring; the generators make small random meshes, UVs and parameters."""
from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from furpipe.convert.fins import build_fins
from furpipe.motion import MotionParams, fur_offset
from furpipe.mesh.normals import vertex_normals

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False, width=64)


@st.composite
def meshes(draw, max_points=12, max_faces=16):
    n = draw(st.integers(3, max_points))
    pts = draw(arrays(np.float64, (n, 3), elements=finite))
    m = draw(st.integers(1, max_faces))
    faces = draw(arrays(np.int64, (m, 3), elements=st.integers(0, n - 1)))
    k = draw(st.integers(1, n + 4))
    stv = draw(arrays(np.float64, (k, 2), elements=st.floats(-2, 2, allow_nan=False, width=64)))
    sti = draw(arrays(np.int64, (m, 3), elements=st.integers(0, k - 1)))
    return pts, faces, stv, sti


def brute_fins(pts, faces, stv, sti, tiling):
    """The fin contract, the slow way: a dict of edges in face order."""
    seen = {}
    for f, (tri, si) in enumerate(zip(faces, sti)):
        for c in range(3):
            a, b = int(tri[c]), int(tri[(c + 1) % 3])
            key = (min(a, b), max(a, b))
            if key not in seen:
                seen[key] = dict(edge=(a, b), faces=[f], st=(stv[si[c]], stv[si[(c + 1) % 3]]))
            elif len(seen[key]["faces"]) < 2:
                seen[key]["faces"].append(f)
    out = {}
    for key, v in seen.items():
        a, b = v["edge"]
        ln = np.linalg.norm(pts[b] - pts[a])
        d = (v["st"][1] - v["st"][0]) / (ln * tiling) if ln * tiling > 0 else np.zeros(2)
        out[key] = (v["edge"], tuple(v["faces"] + [-1] * (2 - len(v["faces"]))), v["st"], d)
    return out


@given(meshes(), st.floats(0.01, 100))
def test_fins_match_brute_force(mesh, tiling):
    """Fins equal the contract computed edge by edge: unique edges, face-0 orientation, the first
    two faces, st from face 0, du/dv by the formula (0 for zero-length edges), all finite."""
    pts, faces, stv, sti = mesh
    fins = build_fins(pts, faces, stv, sti, tiling)
    ref = brute_fins(pts, faces, stv, sti, tiling)
    assert fins.count == len(ref)
    s = fins.st.reshape(-1, 2, 2)
    for i, e in enumerate(fins.edges):
        edge, fc, st_, d = ref[(min(e), max(e))]
        assert tuple(e) == edge and tuple(fins.faces[i]) == fc
        np.testing.assert_allclose(s[i], np.array(st_), rtol=0, atol=0)
        np.testing.assert_allclose(fins.albedo_dudv[i], d, rtol=1e-9, atol=1e-12)
    assert np.isfinite(fins.albedo_dudv).all()


@given(meshes(), st.sampled_from(["Y", "Z"]))
def test_normals_unit_and_finite(mesh, up):
    """Extrusion normals are unit length and finite for any finite input, degenerate or not."""
    pts, faces, _, _ = mesh
    n = vertex_normals(pts, faces, up)
    assert np.isfinite(n).all()
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-9)


@given(meshes())
def test_tangent_frames_orthonormal(mesh):
    """Tangents are unit, orthogonal to the normal, with handedness +-1, for any st (even degenerate)."""
    from furpipe.mesh.topology import gpu_vertices
    from furpipe.preview.geometry import tangent_frames
    pts, faces, stv, sti = mesh
    n = vertex_normals(pts, faces)
    vp, vs, tris = gpu_vertices(faces, sti)
    t = tangent_frames(pts, faces, stv, sti, n, vp, tris).astype(np.float64)
    assert np.isfinite(t).all()
    np.testing.assert_allclose(np.linalg.norm(t[:, :3], axis=1), 1.0, atol=1e-5)
    assert (np.abs(np.einsum("ij,ij->i", t[:, :3], n[vp])) < 1e-4).all()
    assert set(np.unique(t[:, 3])) <= {-1.0, 1.0}


@given(arrays(np.float32, (2, 12, 12), elements=st.floats(0, 1, width=32)), st.integers(1, 4))
def test_hole_filling_finite_and_unit(cov, radius):
    """Any coverage pattern: no NaN, unit directions, covered pixels untouched."""
    from furpipe.furtex import SHELL_CHANNELS
    from furpipe.furtex.fill import fill_holes
    rng = np.random.default_rng(0)
    img = np.zeros((2, 12, 12, 8), np.float32)
    mask = cov > 0.7
    d = rng.standard_normal((2, 12, 12, 3)).astype(np.float32)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    img[..., :3] = np.where(mask[..., None], d, 0)
    img[..., 3] = mask
    img[..., 4:6] = np.where(mask[..., None], rng.random((2, 12, 12, 2)) - 0.5, 0)
    img[..., 6] = np.where(mask, rng.random((2, 12, 12)), 0)
    img[..., 7] = mask
    out = fill_holes(img, SHELL_CHANNELS, radius)
    assert np.isfinite(out).all()
    np.testing.assert_allclose(np.linalg.norm(out[..., :3], axis=-1), 1.0, atol=1e-5)
    assert np.array_equal(out[mask], img[mask])


@given(arrays(np.float32, (8, 3), elements=st.floats(0, 4, width=32)))
def test_colour_conversion_round_trips(rgb):
    """sRGB -> ACEScg -> sRGB returns the input; output finite; neutrals stay neutral."""
    from furpipe.colour import convert
    rgb = np.clip(rgb, 0, 1)
    back = convert(convert(rgb, "srgb", "acescg"), "acescg", "srgb")
    np.testing.assert_allclose(back, rgb, atol=2e-3)
    grey = convert(np.repeat(rgb[:, :1], 3, 1), "srgb", "acescg")
    np.testing.assert_allclose(grey[:, 0], grey[:, 2], atol=1e-4)


@given(st.tuples(finite, finite, finite), st.tuples(finite, finite, finite), st.floats(0, 1),
       st.floats(0, 10), st.floats(0, 100))
def test_shader_motion_mirror_bounded(g, w, gust, freq, t):
    """For any finite gravity, wind and time: offsets finite and within h * length of the root."""
    rng = np.random.default_rng(1)
    n = rng.standard_normal((32, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    h = rng.random(32)
    off = fur_offset(n, h, 0.1, rng.standard_normal((32, 3)), rng.random(32),
                     MotionParams(gravity=g, wind=w, gustiness=gust, frequency=freq, time=t))
    assert np.isfinite(off).all()
    assert (np.linalg.norm(off, axis=1) <= 0.1 * h * (1 + 1e-9) + 1e-15).all()
