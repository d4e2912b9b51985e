"""Culling benchmark: the clusters, triangles and fragments a frame draws with and without the
shells' cluster cull (preview.clusters), and what it costs.

    python -m furpipe.bench.culling [--size N] [--runs N]

Default assets of spot (bundled) and bunny (../shared, where present), at the default views
(azimuths 35 and 150), a close-up and a far view. Fragments are the samples that pass the depth
test over the whole frame (a GL query). Times are draw times to the finished frame, culled and
not culled alternating, medians; the picture difference is the mean over the frame's RGB.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from .groom import SHARED


def _draw(r, cam, size, opts) -> tuple[float, int]:
    q = r.ctx.query(samples=True)
    t0 = time.perf_counter()
    with q:
        r.draw(cam, size, opts)
    return time.perf_counter() - t0, int(q.samples)


def measure(assets: dict, size: int = 512, runs: int = 7) -> list[dict]:
    from ..preview.gl import RenderOptions
    from ..preview.render import Renderer
    rows = []
    for name, asset in assets.items():
        r = Renderer(asset)
        p = next(iter(r.index.prims.values()))
        views = {"default, azimuth 35": r.default_camera(35.0), "default, azimuth 150": r.default_camera(150.0),
                 "close-up": r.close_up(150.0, 20.0), "far (x4)": r.default_camera(150.0, distance=4.0)}
        for view, cam in views.items():
            on, off = RenderOptions(), RenderOptions(cull=False)
            img_on = r.render(cam, (size, size), on)
            kept, kept_tris = p.clusters_drawn, p.shell_triangles_drawn
            img_off = r.render(cam, (size, size), off)
            n = r.delegate.shells_for(p, cam, (size, size), on)
            t_on, t_off, f_on, f_off = [], [], 0, 0
            for _ in range(2):                       # warm-up
                _draw(r, cam, (size, size), on)
                _draw(r, cam, (size, size), off)
            for _ in range(runs):
                s, f_on = _draw(r, cam, (size, size), on)
                t_on.append(s)
                s, f_off = _draw(r, cam, (size, size), off)
                t_off.append(s)
            rows.append({"asset": name, "view": view, "clusters": len(p.clusters), "kept": kept,
                         "tris_on": kept_tris * n, "tris_off": len(p.tris) * n, "frags_on": f_on, "frags_off": f_off,
                         "ms_on": 1000 * float(np.median(t_on)), "ms_off": 1000 * float(np.median(t_off)),
                         "diff": float(np.abs(img_on[..., :3] - img_off[..., :3]).mean() * 255)})
        r.release()
    return rows


def table(rows: list[dict]) -> list[str]:
    out = ["| asset | view | clusters kept | shell triangles drawn (culled / all) | fragments (culled / all) | "
           "ms culled | ms all | ratio | picture difference (mean, /255) |", "|---|---|---|---|---|---|---|---|---|"]
    for x in rows:
        out.append(f"| {x['asset']} | {x['view']} | {x['kept']} / {x['clusters']} | {x['tris_on']:,} / {x['tris_off']:,} | "
                   f"{x['frags_on']:,} / {x['frags_off']:,} | {x['ms_on']:.1f} | {x['ms_off']:.1f} | "
                   f"{x['ms_on'] / max(x['ms_off'], 1e-9):.2f} | {x['diff']:.4f} |")
    return out


def default_assets(tmp: Path) -> dict:
    from ..convert.run import ConvertOptions, bundled_sample, convert
    out = {"spot": convert(bundled_sample(), tmp / "spot", ConvertOptions(name="spot", fallback_shells=0)).asset}
    bunny = SHARED / "bunny.obj"
    if bunny.is_file():
        out["bunny"] = convert(bunny, tmp / "bunny", ConvertOptions(name="bunny", fallback_shells=0)).asset
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--runs", type=int, default=7)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        rows = measure(default_assets(Path(tmp)), a.size, a.runs)
    print("\n".join(table(rows)))


if __name__ == "__main__":
    main()
