"""The real-strand reference: strands land on the surface and end at fur:length; it renders."""
from __future__ import annotations

import numpy as np
from conftest import grid, requires_gl

from furpipe.furtex import HairParams
from furpipe.furtex.hairs import generate
from furpipe.mesh.normals import vertex_normals
from furpipe.bench.strands import grow, locate


def test_locate_finds_the_holding_triangle():
    tri = np.array([[[0, 0], [1, 0], [0, 1]], [[1, 0], [1, 1], [0, 1]]], np.float64)
    q = np.array([[0.2, 0.2], [0.8, 0.8], [1.5, 0.5], [0.5, 0.5]])
    face, bary = locate(tri, q)
    assert face.tolist()[:3] == [0, 1, -1] and face[3] in (0, 1)
    p = np.einsum("kc,kcd->kd", bary[:2], tri[face[:2]])
    np.testing.assert_allclose(p, q[:2], atol=1e-12)


def test_strands_land_on_the_surface_and_end_at_fur_length():
    p, f, st = grid(8)                       # the unit square, z = 0, st = xy
    n = vertex_normals(p, f, "Z")
    hp = HairParams(hairs=400, resolution=32, shells=4, slant=30.0, curl_radius=0.01, curl_turns=1.0)
    hairs = generate(hp)
    tiling, L = 2.0, 0.1
    s = grow(p, f, st, f, n, hairs, tiling, L, tile_size=1.0 / tiling, segments=6)
    assert len(s.thinning) == 4 * 400                # 2 x 2 tiles of 400 hairs cover the unit square
    roots = s.points[:, 0]
    assert np.abs(roots[:, 2]).max() < 1e-12                                 # on the surface
    np.testing.assert_allclose(roots[:, :2], s.root_st, atol=1e-12)          # where st says
    idx = np.rint((1 - s.thinning) * (hp.hairs - 1)).astype(int)
    np.testing.assert_allclose(s.points[:, -1, 2], hairs.length[idx] * L, rtol=1e-9)   # tip height
    assert (np.diff(s.points[..., 2], axis=1) > 0).all()                    # always growing outward


@requires_gl
def test_strand_reference_renders(ctx, tmp_path):
    from furpipe.convert.run import ConvertOptions, convert
    from furpipe.preview.render import Renderer
    from furpipe.bench.strands import StrandRenderer
    from furpipe.fixtures.shapes import torus, write_obj
    write_obj(torus(24, 12), tmp_path / "t.obj")
    rep = convert(tmp_path / "t.obj", tmp_path, ConvertOptions(set={"hairs": 300, "resolution": 32, "shells": 8},
                                                              tile_size=0.4, fur_color=(0.7, 0.5, 0.3)))
    r = Renderer(rep.asset, ctx=ctx)
    sr = StrandRenderer(r)
    cam = r.default_camera()
    img = sr.render(cam, (96, 96))
    shells = r.render(cam, (96, 96), background=None)
    assert sr.count > 1000 and np.isfinite(img).all()
    outside = r.render(cam, (96, 96), __import__("furpipe.preview.gl", fromlist=["RenderOptions"]).RenderOptions(fur=False),
                       background=None)[..., 3] < 0.5
    assert (img[..., 3][outside] > 0.05).sum() > 20          # strands stand out of the silhouette, like fur
    assert abs(img[..., 3].mean() - shells[..., 3].mean()) < 0.1
