"""Level-of-detail benchmark alone: the report's camera path (bench.report's lod_section)
against the real strands, with the levels each step draws, on three assets of spot:

- `long`: the report's own, the long preset's fur at report.HAIRS hairs a tile (sparse, so its
  strands stay quick), at 320x320;
- `default`: spot as `furpipe convert` makes it by default (12,000 hairs a tile: 4M strands, a
  minute to grow and half a minute a frame), at 512x512, the asset and size issue 30 names;
- `short`: the same with the short preset (20,000 hairs a tile, half as long), at 512x512.

    python -m furpipe.bench.lod [--asset long|default|short|all] [--steps N] [--runs N] [--size N]
                                [--counts 3,4,6,8] [--pps 2,2.5,3,4]

The whole report (`python -m furpipe.bench.report`) runs the `long` section too; this runs it
alone. --counts adds each fixed shell count's error at every step (which counts LOD may draw),
and the LOD default against the same with shell counts that need not divide the layers
(lod_even off); --pps sweeps the pixels per shell, the other LOD settings the defaults.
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


def _assets(tmp: Path):
    """name -> (a function making the asset, its frame size)."""
    def converted(preset: str):
        def make():
            from ..convert.run import ConvertOptions, bundled_sample, convert
            return convert(bundled_sample(), tmp, ConvertOptions(name=f"spot_preset_{preset}", preset=preset,
                                                                  fallback_shells=0)).asset
        return make
    return {"long": (lambda: report._asset(tmp, "spot_default", 256, report.DEFAULT_SHELLS, report.HAIRS),
                     report.FULL.size[0]),
            "default": (converted("default"), 512), "short": (converted("short"), 512)}


def main(argv=None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..preview.gl import RenderOptions
    from ..preview.render import Renderer, headless_context
    from .strands import StrandRenderer
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--asset", choices=("long", "default", "short", "all"), default="all")
    ap.add_argument("--steps", type=int, default=report.FULL.path_steps)
    ap.add_argument("--runs", type=int, default=report.FULL.runs)
    ap.add_argument("--size", type=int, help="frame width = height (default: the asset's, 320 or 512)")
    ap.add_argument("--counts", help="comma-separated fixed shell counts to tabulate per step")
    ap.add_argument("--pps", help="comma-separated pixels per shell to sweep (other LOD settings the defaults)")
    a = ap.parse_args(argv)
    d = RenderOptions()
    grid = tuple((float(p), d.lod_min_shells, d.lod_fin_pixels, d.lod_even) for p in a.pps.split(",")) if a.pps else ()
    if a.counts:
        # the default with counts that need not divide the layers, and the setting used before even
        # counts: once where they are the same (the default is now 2 px a shell too)
        grid += tuple(dict.fromkeys(((d.lod_pixels_per_shell, d.lod_min_shells, d.lod_fin_pixels, False),
                                     (2.0, 3, 1.0, False))))
    ctx = headless_context()
    with tempfile.TemporaryDirectory() as tmp:
        for name, (make, size) in _assets(Path(tmp)).items():
            if a.asset not in (name, "all"):
                continue
            size = a.size or size
            plan = dataclasses.replace(report.FULL, path_steps=a.steps, runs=a.runs, size=(size, size), lod_grid=grid)
            r = Renderer(make(), ctx=ctx)
            print(f"\n## {name}: {size}x{size}\n")
            sr = StrandRenderer(r)
            ls = report.lod_section({"default": r, "sr": sr}, plan, Path(tmp), plt)
            _print_section(ls, a.counts and [int(x) for x in a.counts.split(",")], r, plan)
            sr.release()            # the next asset's strands: 4-7M of them fill this machine's memory
            r.release()
            del ls, sr, r
    ctx.release()


def _print_section(ls, counts, r, plan) -> None:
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
    if ls["grid"]:
        print("\nswept (px per shell, min shells, fin px, even counts):\n")
        print("| px per shell | even | shells per step | speed-up | RMSE added | DSSIM added | within bound |\n|---|---|---|---|---|---|---|")
        for u in ls["grid"]:
            print(f"| {u['pps']:g} | {'yes' if u['even'] else 'no'} | {', '.join(map(str, u['drawn']))} | {u['speedup']:.2f}x | "
                  f"{100 * u['drmse']:+.1f}% | {100 * u['ddssim']:+.1f}% | {'yes' if u['ok'] else 'no'} |")
    if counts:
        print("\nEach fixed shell count's RMSE / DSSIM against the strands:\n")
        print("\n".join(count_table(r, ls["path"], ls["strands"], plan.size, counts)))


if __name__ == "__main__":
    main()
