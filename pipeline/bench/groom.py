"""Grooming benchmark: shells and fins against the real strands, uncombed and combed.

    python -m furpipe.bench.groom [--size N] [--hairs N]

The strand reference grows the asset's own hairs with the same comb (furpipe.preview.strands),
so the error it measures is the shells' and fins' error at drawing bent fur; the issue's bound:
combed within +10% of the uncombed error.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from .metrics import dssim, rmse_linear

BG = (0.045, 0.05, 0.06)


def measure(size: int = 256, hairs: int = 1500, views=(150.0, 60.0, 270.0), supersample: int = 8) -> list[dict]:
    from ..convert import ConvertOptions, bundled_sample, convert
    from ..preview.render import Renderer, display_transform, headless_context
    from ..preview.strands import StrandRenderer
    rows = []
    ctx = headless_context()
    with tempfile.TemporaryDirectory() as tmp:
        for i, (label, extra) in enumerate((("uncombed", {}), ("combed: down and back, 0.6 rad", {"comb": (0.0, -1.0, -0.6)}),
                             ("combed: guides (tests/data/spot_guides.json)", {"comb_guides": str(
                                 Path(__file__).resolve().parents[2] / "tests" / "data" / "spot_guides.json")}))):
            if "comb_guides" in extra and not Path(extra["comb_guides"]).is_file():
                continue
            # a name of its own each: USD keeps a layer it has opened, so a path must not be reused
            rep = convert(bundled_sample(), tmp, ConvertOptions(name=f"spot{i}", preset="long", overrides={"hairs": hairs},
                                                                comb_strength=0.6, **extra))
            r = Renderer(rep.asset, ctx=ctx)
            sr = StrandRenderer(r)
            e_r, e_d = [], []
            for az in views:
                cam = r.default_camera(azimuth=az, elevation=20.0)
                a = r.render(cam, (size, size), background=BG)
                b = sr.render(cam, (size, size), supersample, background=BG)
                e_r.append(rmse_linear(a, b))
                e_d.append(dssim(display_transform(a), display_transform(b)))
            rows.append({"case": label, "strands": sr.count, "rmse": float(np.mean(e_r)), "dssim": float(np.mean(e_d))})
            r.release()
    ctx.release()
    return rows


def table(rows: list[dict]) -> list[str]:
    base = rows[0]
    out = ["| case | strands | RMSE to strands | DSSIM to strands | RMSE vs uncombed | DSSIM vs uncombed |",
           "|---|---|---|---|---|---|"]
    for x in rows:
        out.append(f"| {x['case']} | {x['strands']:,} | {x['rmse']:.4f} | {x['dssim']:.4f} | "
                   f"{100 * (x['rmse'] / base['rmse'] - 1):+.1f}% | {100 * (x['dssim'] / base['dssim'] - 1):+.1f}% |")
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--hairs", type=int, default=1500)
    a = ap.parse_args(argv)
    print("\n".join(table(measure(a.size, a.hairs))))


if __name__ == "__main__":
    main()
