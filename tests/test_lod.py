"""Level of detail and modelling only what a frame needs: shells from the projected fur length,
fins only near the silhouette (losslessly), and the shells' oblique opacity correction, which
keeps coverage independent of the shell count so that fewer shells stay honest."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import requires_gl, uv_sphere

from furpipe.convert.run import ConvertOptions, convert
from furpipe.preview.geometry import silhouette_fins
from furpipe.fixtures.shapes import torus, write_obj

SMALL = {"hairs": 600, "resolution": 64, "shells": 32, "fin_width": 64, "fin_height": 16}


def test_silhouette_fins_keep_every_fin_the_shader_would_draw():
    p, f, _, _ = uv_sphere(48, 24)
    a, b = f[:, [0, 1, 2]].reshape(-1), f[:, [1, 2, 0]].reshape(-1)
    e = np.unique(np.sort(np.stack([a, b], 1), axis=1), axis=0)
    centre = 0.5 * (p[e[:, 0]] + p[e[:, 1]])
    normal = centre / np.linalg.norm(centre, axis=1, keepdims=True)      # a sphere's edge normals
    half = 0.5 * np.linalg.norm(p[e[:, 1]] - p[e[:, 0]], axis=1)
    eye, reach = np.array([0.3, 0.2, 4.0]), 0.05
    keep = silhouette_fins(centre, normal, half, np.eye(4), eye, reach=reach, fade_out=0.45)
    # the fin shader's test at each of a fin's four vertices (roots, and tips along the normal):
    # it draws the fin where |dot(edge normal, view)| < 0.45 at any of them
    s = []
    for end in (0, 1):
        root = p[e[:, end]]
        for q in (root, root + reach * root / np.linalg.norm(root, axis=1, keepdims=True)):
            v = eye - q
            s.append(np.abs(np.einsum("ij,ij->i", normal, v)) / np.linalg.norm(v, axis=1))
    drawn = np.min(s, axis=0) < 0.45
    assert np.isin(np.flatnonzero(drawn), keep).all()                    # nothing visible dropped
    assert 0.3 < len(keep) / len(e) < 0.7                                # and about half culled
    # moved and scaled by the model matrix: the same selection as transforming the data
    m = np.diag([2.0, 2.0, 2.0, 1.0])
    m[:3, 3] = (5.0, -1.0, 2.0)
    keep2 = silhouette_fins(centre, normal, half, m, eye * 2 + m[:3, 3], reach=2 * reach, fade_out=0.45)
    np.testing.assert_array_equal(keep, keep2)


def test_silhouette_fins_keep_fins_whose_view_or_normal_is_undefined():
    c = np.zeros((3, 3))
    n = np.array([[0.0, 0, 0], [np.nan, 0, 0], [0, 0, 1.0]])
    # the eye on the edges: no view direction, so every fin is kept (the safe answer)
    assert silhouette_fins(c, n, np.zeros(3), np.eye(4), np.zeros(3), 0.0, 0.45).tolist() == [0, 1, 2]
    # seen from afar along +z: the zero normal counts as edge-on (kept); the facing one is culled
    keep = silhouette_fins(c, n, np.zeros(3), np.eye(4), np.array([0.0, 0, 10.0]), 0.0, 0.45)
    assert 0 in keep and 2 not in keep


@pytest.fixture(scope="module")
def torus_asset(tmp_path_factory):
    out = tmp_path_factory.mktemp("lod")
    write_obj(torus(32, 16, name="torus"), out / "torus.obj")
    convert(out / "torus.obj", out, ConvertOptions(preset="long", set=SMALL, fur_color=(0.7, 0.5, 0.3)))
    return out / "torus"


@requires_gl
def test_fin_selection_changes_no_pixel(ctx, torus_asset):
    from furpipe.preview.gl import RenderOptions
    from furpipe.preview.render import Renderer
    r = Renderer(torus_asset, ctx=ctx)
    prim = next(iter(r.index.prims.values()))
    for az, dolly in ((20.0, 1.0), (110.0, 0.4), (250.0, 3.0)):
        cam = r.default_camera(azimuth=az).dolly(dolly)
        culled = r.render(cam, (128, 128), RenderOptions(shells=8))
        n = prim.fins_drawn
        full = r.render(cam, (128, 128), RenderOptions(shells=8, fin_cull=False))
        assert n < 0.8 * prim.fins_drawn
        assert np.abs(culled - full).max() < 1e-6


@requires_gl
def test_oblique_correction_keeps_coverage_across_shell_counts(ctx, torus_asset):
    from furpipe.preview.gl import RenderOptions
    from furpipe.preview.render import Renderer
    r = Renderer(torus_asset, ctx=ctx)
    assert r.index.prims[next(iter(r.index.prims))].params.hair_radius > 0
    cam = r.default_camera(azimuth=30.0, elevation=35.0)
    skin = r.render(cam, (128, 128), RenderOptions(fur=False), background=None)[..., 3]
    region = skin > 0.5                                # over the body, where the fur hides the skin

    def hidden(n, oblique):
        img = r.render(cam, (128, 128), RenderOptions(shells=n, fins=False, oblique=oblique), background=None)
        skin_seen = r.render(cam, (128, 128), RenderOptions(shells=n, fins=False, oblique=oblique, skin_darken=0.0),
                             background=None)
        # how much of the skin still shows through the fur: the part of the image that changes
        # with the skin's shade
        return np.abs(img[..., :3] - skin_seen[..., :3]).sum(-1)[region].mean()
    on = [hidden(n, True) for n in (4, 8, 32)]
    off = [hidden(n, False) for n in (4, 8, 32)]
    assert all(np.isfinite(on + off))
    # without it, 4 shells show the skin far more than 32 do; with it, the change is a tenth
    assert max(on) - min(on) < 0.1 * (max(off) - min(off)), (on, off)
    assert all(a < b for a, b in zip(on, off))


def test_even_shells_divide_the_layers():
    from furpipe.preview.gl import even_shells
    assert [even_shells(w, 16, 16) for w in (1, 3, 5, 9, 16, 40)] == [1, 4, 8, 16, 16, 16]
    assert [even_shells(w, 12, 12) for w in (0, 5, 7)] == [1, 6, 12]
    assert even_shells(5, 13, 13) == 13                        # a prime count: only all of them
    assert even_shells(9, 16, 12) == 12                        # no divisor from 9 to the asset's 12: all drawn


@requires_gl
def test_lod_follows_projected_length_and_drops_fins_when_fur_is_subpixel(ctx, torus_asset):
    from furpipe.preview.gl import RenderOptions
    from furpipe.preview.render import Renderer
    r = Renderer(torus_asset, ctx=ctx)
    prim = next(iter(r.index.prims.values()))
    opts = RenderOptions(lod=True, lod_pixels_per_shell=2.0, lod_min_shells=3, lod_fin_pixels=1.0)
    drawn, fur_px = [], []
    for d in (0.3, 1.0, 3.0, 30.0):
        cam = r.default_camera().dolly(d)
        img = r.render(cam, (160, 160), opts)
        assert np.isfinite(img).all()
        drawn.append(r.last_drawn[prim.path])
        fur_px.append(r.delegate.projected_fur_pixels(prim, cam, (160, 160), opts))
    assert drawn == sorted(drawn, reverse=True) and drawn[0] > drawn[-1]
    assert drawn[-2] == 4 and max(drawn) <= 32                  # at least min shells (3), evened to 4 of 32 layers
    layers = prim.layers
    for n, px in zip(drawn, fur_px):                            # fur under a pixel: the skin alone
        want = int(np.clip(np.ceil(px / 2.0), 3, 32))
        assert n == (0 if px < opts.lod_subpixel else min(k for k in range(want, 33) if layers % k == 0))
    assert fur_px[-1] < 1.0 and prim.fins_drawn == 0 and drawn[-1] == 0   # the last, far frame
