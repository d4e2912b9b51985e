"""The default frame against another furpipe: spot's default asset, each furpipe converting and
drawing its own, at 512x512 and azimuths 35 and 150, alternating in their own processes.

    python -m furpipe.bench.frame [--baseline-path DIR] [--rounds N] [--frames N]

DIR holds another installation of furpipe (`pip install --no-deps --target DIR <checkout>`),
put first on PYTHONPATH for its runs. Each run converts the bundled spot with its own defaults
(no fallback shells, which no renderer of furpipe's draws), then times `draw` (to the finished
frame) over --frames frames after two warm-up frames. The two furpipes alternate, the order
flipped each round; the table gives the medians over rounds and the median of the rounds' ratios.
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
    print("\n".join(table(*rounds(a.frames, a.rounds, a.baseline_path))))


def rounds(frames: int, n: int, baseline_path: str | None) -> tuple[list, list | None]:
    """Each round's per-view frame times of this furpipe and of the baseline (None without one),
    the two alternated with the order flipped each round."""
    if not baseline_path:
        return [_child(frames, None) for _ in range(n)], None
    from .metrics import alternated      # here, not at the top: the child runs this file alone, as `frame`
    return alternated(lambda: _child(frames, None), lambda: _child(frames, baseline_path), n)


def table(this: list, base: list | None) -> list[str]:
    """Medians over rounds per view, and this / baseline as the median of the rounds' ratios."""
    keys = [f"{az:g}" for az in AZIMUTHS]
    out = ["| furpipe | " + " | ".join(f"azimuth {k}, ms" for k in keys) + " |", "|---|" + "---|" * len(keys)]
    for who, xs in (("this furpipe", this), ("baseline", base)):
        if xs:
            out.append(f"| {who} | " + " | ".join(f"{np.median([x[k] for x in xs]):.1f}" for k in keys) + " |")
    if base:
        from .metrics import round_ratio
        out += ["", "this / baseline, the median of the rounds' ratios: " + ", ".join(
            f"azimuth {k} {round_ratio(this, base, k):.2f}x" for k in keys)]
    return out


if __name__ == "__main__":
    main()
