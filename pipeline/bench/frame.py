"""The default frame against another furpipe: spot's default asset, each furpipe converting and
drawing its own, at 512x512 and azimuths 35 and 150, alternating in their own processes.

    python -m furpipe.bench.frame [--baseline-path DIR] [--rounds N] [--frames N]

DIR holds another installation of furpipe (`pip install --no-deps --target DIR <checkout>`),
put first on PYTHONPATH for its runs. Each run converts the bundled spot with its own defaults
(no fallback shells, which no renderer of furpipe's draws), then times `draw` (to the finished
frame) over --frames frames after two warm-up frames; the table gives the median over rounds.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

AZIMUTHS = (35.0, 150.0)


def frame_case(frames: int) -> dict:
    """In this process: convert spot, time its default frames."""
    import inspect

    try:
        from furpipe.convert.run import ConvertOptions, bundled_sample, convert
    except ImportError:         # furpipe before its stage folders (39417c1): convert was one module
        from furpipe.convert import ConvertOptions, bundled_sample, convert
    from furpipe.preview.render import Renderer
    kw = {"fallback_shells": 0} if "fallback_shells" in inspect.signature(ConvertOptions).parameters else {}
    with tempfile.TemporaryDirectory() as tmp:
        rep = convert(bundled_sample(), Path(tmp), ConvertOptions(name="spot", **kw))
        r = Renderer(rep.asset)
        out = {}
        for az in AZIMUTHS:
            cam = r.default_camera(az)
            ts = []
            for i in range(frames + 2):
                t0 = time.perf_counter()
                r.draw(cam, (512, 512))
                ts.append(time.perf_counter() - t0)
            out[f"{az:g}"] = 1000 * float(np.median(ts[2:]))
        r.release()
    return out


def _child(frames: int, pythonpath: str | None) -> dict:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    code = (f"import json, sys; sys.path.insert(0, {str(Path(__file__).resolve().parent)!r}); "
            f"import frame; print(json.dumps(frame.frame_case({frames})))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    if r.returncode:
        raise RuntimeError(f"frame case failed: {r.stderr[-1500:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline-path")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--frames", type=int, default=7)
    a = ap.parse_args(argv)
    who = [("this furpipe", None)] + ([("baseline", a.baseline_path)] if a.baseline_path else [])
    got = {w: [] for w, _ in who}
    for _ in range(a.rounds):
        for w, path in who:
            got[w].append(_child(a.frames, path))
    print("| furpipe | " + " | ".join(f"azimuth {az:g}, ms" for az in AZIMUTHS) + " |")
    print("|---|" + "---|" * len(AZIMUTHS))
    med = {w: {k: float(np.median([x[k] for x in xs])) for k in xs[0]} for w, xs in got.items()}
    for w, m in med.items():
        print(f"| {w} | " + " | ".join(f"{m[f'{az:g}']:.1f}" for az in AZIMUTHS) + " |")
    if a.baseline_path:
        print("\nthis / baseline: " + ", ".join(f"azimuth {az:g} {med['this furpipe'][f'{az:g}'] / med['baseline'][f'{az:g}']:.2f}x"
                                                for az in AZIMUTHS))


if __name__ == "__main__":
    main()
