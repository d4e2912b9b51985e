"""Level-of-detail benchmark alone: the report's camera path (bench.report's lod_section) on
spot's default asset against the real strands, with the levels each step draws.

    python -m furpipe.bench.lod [--steps N] [--runs N] [--size N]

The whole report (`python -m furpipe.bench.report`) runs this section too; this runs it alone.
"""
from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

from . import report


def main(argv=None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..preview.render import Renderer, headless_context
    from .strands import StrandRenderer
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=report.FULL.path_steps)
    ap.add_argument("--runs", type=int, default=report.FULL.runs)
    ap.add_argument("--size", type=int, default=report.FULL.size[0])
    a = ap.parse_args(argv)
    plan = dataclasses.replace(report.FULL, path_steps=a.steps, runs=a.runs, size=(a.size, a.size), lod_grid=())
    ctx = headless_context()
    with tempfile.TemporaryDirectory() as tmp:
        r = Renderer(report._asset(Path(tmp), "spot_default", 256, report.DEFAULT_SHELLS, plan.hairs), ctx=ctx)
        ls = report.lod_section({"default": r, "sr": StrandRenderer(r)}, plan, Path(tmp), plt)
        fx, lod = ls["fixed"], ls["lod"]
        print("| step | fur px | shells fixed | shells LOD | level: faces | RMSE fixed | RMSE LOD | DSSIM fixed | DSSIM LOD |")
        print("|---|---|---|---|---|---|---|---|---|")
        for i in range(len(ls["path"])):
            print(f"| {i} | {lod['px'][i]:.1f} | {fx['drawn'][i]} | {lod['drawn'][i]} | {lod['levels'][i]}: "
                  f"{lod['faces'][i]:,} | {fx['frame_rmse'][i]:.4f} | {lod['frame_rmse'][i]:.4f} | "
                  f"{fx['frame_dssim'][i]:.4f} | {lod['frame_dssim'][i]:.4f} |")
        print(f"\nfixed {1000 * fx['s']:.0f} ms, LOD {1000 * lod['s']:.0f} ms: {lod['speedup']:.2f}x; RMSE "
              f"{100 * lod['drmse']:+.1f}%, DSSIM {100 * lod['ddssim']:+.1f}% (bound +{100 * report.LOD_RMSE_BOUND:.0f}%, "
              f"+{100 * report.LOD_DSSIM_BOUND:.0f}%): {'met' if lod['ok'] else 'NOT met'}")
        r.release()
    ctx.release()


if __name__ == "__main__":
    main()
