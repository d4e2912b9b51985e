"""Guides at groom scale: the guided comb's time and peak memory from 10 to 100,000 guides, and
a whole convert of spot with 10,000 guides (optionally against another furpipe, side by side).

    python -m furpipe.bench.guides [--counts 10,100,...] [--baseline-path DIR]

Each measurement runs in its own process (peak memory is the process's). Guides are seeded:
random used points, heading in random tangent directions. --baseline-path puts another
installation of furpipe first on PYTHONPATH (`pip install --no-deps --target DIR <checkout>`)
and runs the same convert through its CLI, alternating with this one.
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

from .metrics import loglog_slope

COUNTS = (10, 100, 1000, 10_000, 100_000)
MESHES = ("spot", "torus100k")
CONVERT_GUIDES = 10_000


def _mesh(name: str):
    from ..convert.clean import clean
    from ..convert.run import bundled_sample
    from ..fixtures.shapes import torus_with_faces
    from ..ingest import load
    if name == "spot":
        return clean(load(bundled_sample())[0])[0]
    return torus_with_faces(100_000)


def seeded_guides(points: np.ndarray, faces: np.ndarray, normals: np.ndarray, count: int, seed: int = 1):
    """`count` guides at random used points, each heading in a random tangent direction."""
    from ..convert.guides import GuideArrays
    rng = np.random.default_rng(seed)
    used = np.unique(faces)
    pick = used[rng.integers(0, len(used), count)]
    d = np.cross(normals[pick], rng.standard_normal((count, 3)))
    d = np.where(np.linalg.norm(d, axis=1, keepdims=True) > 1e-9, d, normals[pick][:, [1, 2, 0]])
    return GuideArrays(points[pick].astype(np.float64), d, np.full(count, np.nan))


def _peak_mb(rusage) -> float:
    return rusage.ru_maxrss / 1024.0


def comb_case(mesh: str, count: int) -> dict:
    """comb_from_guides alone, in this process."""
    from ..convert.groom import comb_from_guides
    from ..mesh.normals import vertex_normals
    m = _mesh(mesh)
    n = vertex_normals(m.points, m.faces)
    g = seeded_guides(m.points, m.faces, n, count)
    t0 = time.perf_counter()
    comb = comb_from_guides(m.points, m.faces, n, g, 0.6).comb
    s = time.perf_counter() - t0
    import resource
    return {"mesh": mesh, "faces": int(len(m.faces)), "points": int(len(m.points)), "guides": count, "s": s,
            "peak_mb": _peak_mb(resource.getrusage(resource.RUSAGE_SELF)), "finite": bool(np.isfinite(comb).all())}


def child_json(*args) -> dict:
    r = subprocess.run([sys.executable, "-m", "furpipe.bench.guides", *args], capture_output=True, text=True)
    if r.returncode:
        raise RuntimeError(f"guides bench case {args} failed: {r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def convert_case(guides_json: Path, out: Path, pythonpath: str | None) -> dict:
    """A whole `furpipe convert` of spot with the guides, in a child (its own peak memory)."""
    from ..convert.run import bundled_sample
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, "-m", "furpipe", "convert", str(bundled_sample()), "-o", str(out),
           "--comb-guides", str(guides_json), "--fallback-shells", "0"]
    if pythonpath:                 # an older furpipe may not know the flag
        cmd = cmd[:-2]
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    _, status, ru = os.wait4(p.pid, 0)
    s = time.perf_counter() - t0
    err = p.stderr.read()
    p.stderr.close()
    if os.waitstatus_to_exitcode(status):
        raise RuntimeError(f"convert with {guides_json} failed: {err[-1500:]}")
    return {"s": s, "peak_mb": _peak_mb(ru)}


def converts(baseline: str | None, runs: int = 3) -> list[dict]:
    """spot with CONVERT_GUIDES guides: this furpipe (and the baseline), alternating, medians."""
    from ..mesh.normals import vertex_normals
    m = _mesh("spot")
    n = vertex_normals(m.points, m.faces)
    g = seeded_guides(m.points, m.faces, n, CONVERT_GUIDES)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        gj = Path(tmp) / "guides.json"
        gj.write_text(json.dumps({"guides": [{"point": p.tolist(), "direction": d.tolist()}
                                             for p, d in zip(g.points, g.directions)]}))
        who = [("this furpipe", None)] + ([("baseline", baseline)] if baseline else [])
        got = {w: [] for w, _ in who}
        for k in range(runs):
            for w, path in who:
                got[w].append(convert_case(gj, Path(tmp) / f"{w.replace(' ', '_')}_{k}", path))
            if any(x[-1]["s"] > 120 for x in got.values()):    # minutes a run: one round is enough
                break
        for w, _ in who:
            xs = sorted(got[w], key=lambda x: x["s"])
            rows.append({"who": w, "runs": len(xs), **xs[len(xs) // 2]})
    return rows


def table(rows: list[dict]) -> list[str]:
    out = ["| mesh | faces | guides | seconds | peak MB |", "|---|---|---|---|---|"]
    out += [f"| {r['mesh']} | {r['faces']:,} | {r['guides']:,} | {r['s']:.2f} | {r['peak_mb']:.0f} |" for r in rows]
    out.append("")
    for mesh in dict.fromkeys(r["mesh"] for r in rows):
        xs = [r for r in rows if r["mesh"] == mesh and r["guides"] >= 100]
        if len(xs) >= 2:
            out.append(f"Log-log slope of time against guides, {mesh}, {xs[0]['guides']:,} to {xs[-1]['guides']:,}: "
                       f"{loglog_slope([r['guides'] for r in xs], [r['s'] for r in xs]):.2f}.")
    return out


def convert_table(rows: list[dict]) -> list[str]:
    out = ["", f"Whole convert of spot (default preset) with {CONVERT_GUIDES:,} guides, each run its own process "
               "(median of the runs):", "", "| furpipe | runs | seconds | peak MB |", "|---|---|---|---|"]
    out += [f"| {r['who']} | {r['runs']} | {r['s']:.1f} | {r['peak_mb']:.0f} |" for r in rows]
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--counts", default=",".join(map(str, COUNTS)))
    ap.add_argument("--meshes", default=",".join(MESHES))
    ap.add_argument("--baseline-path", help="another furpipe installation (pip install --target DIR) to compare")
    ap.add_argument("--no-convert", action="store_true")
    ap.add_argument("--case", nargs=2, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.case:
        print(json.dumps(comb_case(a.case[0], int(a.case[1]))))
        return
    rows = [child_json("--case", mesh, str(c)) for mesh in a.meshes.split(",") for c in map(int, a.counts.split(","))]
    lines = table(rows)
    if not a.no_convert:
        lines += convert_table(converts(a.baseline_path))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
