"""Level-of-detail benchmark alone: the report's camera path (bench.report's lod_section) on
spot's default asset against the real strands, with the levels each step draws.

    python -m furpipe.bench.lod [--steps N] [--runs N] [--size N] [--counts 3,4,6,8]

The whole report (`python -m furpipe.bench.report`) runs this section too; this runs it alone.
--counts adds each fixed shell count's error at every step (which counts LOD may draw), and the
LOD default against the same with shell counts that need not divide the layers (lod_even off).
"""
from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

from . import report


def count_table(r, path, strands, size, counts) -> list[str]:
    """Each fixed shell count's RMSE / DSSIM against the strands, at every step of the path."""
    from ..preview.gl import RenderOptions
    from ..preview.render import display_transform
    from .metrics import dssim, rmse_linear
    out = ["| step | " + " | ".join(f"{n} shells" for n in counts) + " |", "|---|" + "---|" * len(counts)]
    for i, (c, ref) in enumerate(zip(path, strands)):
        rd = display_transform(ref)
        cells = []
        for n in counts:
            img = r.render(c, size, RenderOptions(shells=n))
            cells.append(f"{rmse_linear(img, ref):.4f} / {dssim(display_transform(img), rd):.4f}")
        out.append(f"| {i} | " + " | ".join(cells) + " |")
    return out


def main(argv=None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..preview.gl import RenderOptions
    from ..preview.render import Renderer, headless_context
    from .strands import StrandRenderer
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=report.FULL.path_steps)
    ap.add_argument("--runs", type=int, default=report.FULL.runs)
    ap.add_argument("--size", type=int, default=report.FULL.size[0])
    ap.add_argument("--counts", help="comma-separated fixed shell counts to tabulate per step")
    a = ap.parse_args(argv)
    d = RenderOptions()
    # the default with counts that need not divide the layers, and the setting used before even counts
    uneven = ((d.lod_pixels_per_shell, d.lod_min_shells, d.lod_fin_pixels, False), (2.0, 3, 1.0, False))
    plan = dataclasses.replace(report.FULL, path_steps=a.steps, runs=a.runs, size=(a.size, a.size),
                               lod_grid=uneven if a.counts else ())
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
        if a.counts:
            print("\nshell counts that need not divide the layers (lod_even off):\n")
            print("| px per shell | shells per step | speed-up | RMSE added | DSSIM added |\n|---|---|---|---|---|")
            for u in ls["grid"]:
                print(f"| {u['pps']:g} | {', '.join(map(str, u['drawn']))} | {u['speedup']:.2f}x | "
                      f"{100 * u['drmse']:+.1f}% | {100 * u['ddssim']:+.1f}% |")
            print("\nEach fixed shell count's RMSE / DSSIM against the strands:\n")
            print("\n".join(count_table(r, ls["path"], ls["strands"], plan.size, [int(x) for x in a.counts.split(",")])))
        r.release()
    ctx.release()


if __name__ == "__main__":
    main()
