"""Validation benchmark: a 100k-face asset, split between USD's validators and furpipe's rules.

    python -m furpipe.bench.validate [--faces N] [--repeat N]
"""
from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np


def main(argv=None) -> None:
    from furpipe.convert.run import ConvertOptions, convert
    from furpipe.fixtures.shapes import torus_with_faces, write_obj
    from furpipe.validate.run import validate_asset

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--faces", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "torus.obj"
        write_obj(torus_with_faces(a.faces, name="torus"), src)
        rep = convert(src, Path(tmp) / "out", ConvertOptions())
        runs = [validate_asset(rep.asset) for _ in range(a.repeat + 1)][1:]   # first run warms caches
        keys = list(runs[0].timings)
        med = {k: float(np.median([r.timings[k] for r in runs])) for k in keys}
        total = sum(med.values())
        print(f"## Validation of a {rep.meshes[0]['faces']}-face asset ({rep.meshes[0]['fins']} fins, "
              f"{rep.textures['shells'][0]} shells of {rep.textures['shells'][1]}^2), median of {a.repeat}\n")
        print("| part | seconds | share |\n|---|---|---|")
        for k in keys:
            print(f"| {k} | {med[k]:.3f} | {med[k] / total:.0%} |")
        print(f"| total | {total:.3f} | (target < 5 s) |")
        print(f"\nfindings: {len(runs[0].findings)}; machine: {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
