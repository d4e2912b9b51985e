"""Grooming benchmark: shells and fins against the real strands, uncombed and combed.

    python -m furpipe.bench.groom [--size N] [--hairs N] [--seeds N]

The strand reference grows the asset's own hairs with the same comb (furpipe.preview.strands),
so the error it measures is the shells' and fins' error at drawing bent fur; the issue's bound:
combed within +10% of the uncombed error. Each case is measured on several fur tiles (the tile's
seed): one tile's hairs move its ratio by a few points, so the table gives the mean and range.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from .metrics import dssim, rmse_linear

BG = (0.045, 0.05, 0.06)


CASES = (("uncombed", {}), ("combed: down and back, 0.6 rad", {"comb": (0.0, -1.0, -0.6)}),
         ("combed: guides (tests/data/spot_guides.json)", {"comb_guides": str(
             Path(__file__).resolve().parents[2] / "tests" / "data" / "spot_guides.json")}))


def measure(size: int = 256, hairs: int = 1500, views=(150.0, 60.0, 270.0), supersample: int = 8,
            seeds=(1, 2, 3, 4)) -> list[dict]:
    """One row per case: per-seed errors (means over the views) against the strands."""
    from ..convert import ConvertOptions, bundled_sample, convert
    from ..preview.render import Renderer, display_transform, headless_context
    from ..preview.strands import StrandRenderer
    rows = []
    ctx = headless_context()
    with tempfile.TemporaryDirectory() as tmp:
        for i, (label, extra) in enumerate(CASES):
            if "comb_guides" in extra and not Path(extra["comb_guides"]).is_file():
                continue
            row = {"case": label, "strands": [], "rmse": [], "dssim": []}
            for seed in seeds:
                # a name of its own each: USD keeps a layer it has opened, so a path must not be reused
                rep = convert(bundled_sample(), tmp, ConvertOptions(
                    name=f"spot{i}_{seed}", preset="long", overrides={"hairs": hairs, "seed": seed},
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
                row["strands"].append(sr.count)
                row["rmse"].append(float(np.mean(e_r)))
                row["dssim"].append(float(np.mean(e_d)))
                r.release()
            rows.append(row)
    ctx.release()
    return rows


def table(rows: list[dict]) -> list[str]:
    """Mean errors over the seeds, the ratio of the means to the uncombed, and the range of the
    per-seed ratios (each seed against the uncombed asset of the same tile)."""
    base = rows[0]
    out = [f"Fur tiles (seeds): {len(base['rmse'])}; errors are their means.", "",
           "| case | strands (mean) | RMSE to strands | DSSIM to strands | RMSE vs uncombed (per-seed range) | "
           "DSSIM vs uncombed (per-seed range) |", "|---|---|---|---|---|---|"]

    def rel(x, key):
        r = 100 * (np.array(x[key]) / np.array(base[key]) - 1)
        return f"{100 * (np.mean(x[key]) / np.mean(base[key]) - 1):+.1f}% ({r.min():+.1f} .. {r.max():+.1f})"
    for x in rows:
        out.append(f"| {x['case']} | {np.mean(x['strands']):,.0f} | {np.mean(x['rmse']):.4f} | {np.mean(x['dssim']):.4f} | "
                   f"{rel(x, 'rmse')} | {rel(x, 'dssim')} |")
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--hairs", type=int, default=1500)
    ap.add_argument("--seeds", type=int, default=4, help="fur tiles measured (seeds 1..N)")
    a = ap.parse_args(argv)
    print("\n".join(table(measure(a.size, a.hairs, seeds=tuple(range(1, a.seeds + 1))))))


if __name__ == "__main__":
    main()
