"""Fur texture benchmark: synthesis time and memory, growth, hole filling against push-pull.

    python -m furpipe.bench.furtex [--repeat N] [--quick]

Times are medians of --repeat runs in this process; memory is tracemalloc's peak of numpy's
allocations during one run (numpy reports its buffers to tracemalloc).
"""
from __future__ import annotations

import argparse
import os
import tracemalloc

import numpy as np

from .metrics import median_time


def _peak_mb(fn) -> float:
    tracemalloc.start()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2 ** 20


def fill_comparison(res: int, layers: int, runs: int) -> list[dict]:
    """furpipe's fill at radii 1, 2, 3, 5 and OIIO push-pull on the same raw shell layers (20k
    curly slanted hairs, res^2 x layers): each a dict of name, radius (None for push-pull),
    s (median seconds) and err (mip_direction_error per level of the filled layers' mips)."""
    from furpipe.furtex import SHELL_CHANNELS, HairParams
    from furpipe.bench.fill import fill_pushpull, mip_direction_error
    from furpipe.furtex.fill import DEFAULT_FILL_RADIUS, fill_holes, mip_chain
    from furpipe.furtex.hairs import generate
    from furpipe.furtex.raster import shell_layers
    p = HairParams(hairs=20000, resolution=res, shells=layers, root_radius=0.0015, slant=20.0,
                   curl_radius=0.005, curl_turns=1.5)
    raw = shell_layers(generate(p))
    cases = [(f"furpipe r={k}{' (default)' if k == DEFAULT_FILL_RADIUS else ''}", k,
              (lambda k=k: fill_holes(raw, SHELL_CHANNELS, k))) for k in (1, 2, 3, 5)]
    cases.append(("OIIO push-pull", None, lambda: fill_pushpull(raw, SHELL_CHANNELS)))
    rows = []
    for name, radius, fn in cases:
        t, filled = median_time(fn, runs)
        rows.append(dict(name=name, radius=radius, s=t, err=mip_direction_error(raw, mip_chain(filled), SHELL_CHANNELS)))
    return rows


def main(argv=None) -> None:
    from furpipe.furtex import HairParams, synthesize

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    rep = a.repeat

    base = HairParams(hairs=20000, resolution=256, shells=32, slant=20.0, curl_radius=0.005, curl_turns=1.0)
    t, _ = median_time(lambda: synthesize(base), rep)
    mb = _peak_mb(lambda: synthesize(base))
    print("## Synthesis, 256x256 x 32 layers, 20k hairs (target < 3 s)\n")
    print("| hairs | resolution | layers | time s | peak MB |\n|---|---|---|---|---|")
    print(f"| 20000 | 256 | 32 | {t:.3f} | {mb:.0f} |")
    print("\n## Growth (one parameter varied from the case above)\n")
    print("| varied | value | time s | s per unit growth |\n|---|---|---|---|")
    grid = {"hairs": [5000, 20000, 80000], "resolution": [128, 256, 512], "shells": [8, 32, 64]}
    if a.quick:
        grid = {k: v[:2] for k, v in grid.items()}
    for key, vals in grid.items():
        prev = None
        for v in vals:
            p = HairParams(**{**base.as_dict(), key: v})
            tv, _ = median_time(lambda: synthesize(p), max(1, rep - 1))
            ratio = "" if prev is None else f"x{tv / prev[1]:.2f} for x{v / prev[0]:.0f}"
            print(f"| {key} | {v} | {tv:.3f} | {ratio} |")
            prev = (v, tv)

    res = 256 if a.quick else 512
    print(f"\n## Hole filling, {res}x{res} x 32 layers: furpipe against OIIO fillholes_pushpull\n")
    rows = fill_comparison(res, 32, max(1, rep - 1))
    nlev = min(7, len(rows[0]["err"]))
    print("| fill | time s | " + " | ".join(f"L{e} mean / p95 deg" for e in range(1, nlev)) + " |")
    print("|---|---|" + "---|" * (nlev - 1))
    for x in rows:
        print(f"| {x['name']} | {x['s']:.2f} | " + " | ".join(f"{e['mean']:.2f} / {e['p95']:.2f}" for e in x["err"][1:nlev]) + " |")
    print("\nmip error: angle between each mip texel's direction (box mips of the filled layers) and the"
          " opacity-weighted mean direction of the covered level-0 pixels in its footprint.")
    print(f"\nmachine: {os.cpu_count()} cores, numpy {np.__version__}")


if __name__ == "__main__":
    main()
