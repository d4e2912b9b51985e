"""Geometry benchmark: per-stage time and peak memory; fins side by side with trimesh.

    python -m furpipe.bench.geometry [--shared DIR] [--repeat N]

Each case runs in its own process so its peak RSS is its own. Medians of --repeat runs.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


# build_geometry's stages (it runs parameterize's st report after the fur coordinates); the
# levels of detail are left out (lod.md and furcoords.md measure them): they would run beside
# the report, normals and fins and slow them by sharing the cores
STAGES = ("ingest", "clean", "parameterize", "fur coordinates", "normals", "fins")


def _case(path: str, repeat: int) -> dict:
    from furpipe.convert.stages import build_geometry
    from furpipe.ingest import load
    from furpipe.params import GeometryParams

    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        m = load(path)[0]
        t = {"ingest": time.perf_counter() - t0}
        g = build_geometry(m, GeometryParams(lod_levels=0))   # its own per-stage timings, as convert reports them
        t.update({s: g.timings.get(s, 0.0) for s in STAGES[1:]})
        t["total"] = sum(t[s] for s in STAGES)
        runs.append(t)
    med = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
    med["faces"] = g.mesh.n_faces
    med["uv"] = g.uv_report.source
    med["fur"] = g.fur_report["fur_st"]["source"]
    med["peak_mb"] = _peak_rss_mb()
    return med


def _peak_rss_mb() -> float:
    """This process's peak RSS. Linux keeps ru_maxrss across exec (a child started from a big
    parent would report the parent's peak), so VmHWM, which is per address space, comes first."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _fins_vs_trimesh(n_faces: int, repeat: int, shuffle: bool) -> dict:
    import trimesh

    from furpipe.convert.fins import build_fins
    from furpipe.fixtures.shapes import torus_with_faces
    m = torus_with_faces(n_faces)
    f, si = m.faces, m.st_indices
    if shuffle:   # no spatial coherence at all: the worst case for every sort and gather
        perm = np.random.default_rng(0).permutation(m.n_faces)
        f, si = f[perm], si[perm]
    # Each side runs its own loop after one warm-up call: interleaving them makes each call
    # page-fault the memory the other just returned, which costs more than the work here.
    ours, theirs = [], []
    for i in range(repeat + 1):
        t0 = time.perf_counter()
        build_fins(m.points, f, m.st, si, 1.0)
        ours.append(time.perf_counter() - t0)
    for i in range(repeat + 1):
        tm = trimesh.Trimesh(m.points, f, process=False)
        t0 = time.perf_counter()
        tm.edges_unique  # noqa: B018 (cached property: this is the work)
        tm.face_adjacency  # noqa: B018
        theirs.append(time.perf_counter() - t0)
    ours, theirs = ours[1:], theirs[1:]
    return dict(faces=int(m.n_faces), ours=float(np.median(ours)), trimesh=float(np.median(theirs)))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--shared", default=str(Path(__file__).resolve().parents[2].parent / "shared" / "meshes"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--case", help=argparse.SUPPRESS)
    ap.add_argument("--fins", type=int, help=argparse.SUPPRESS)  # negative: shuffled faces
    a = ap.parse_args(argv)
    if a.case:
        print(json.dumps(_case(a.case, a.repeat)))
        return
    if a.fins:
        print(json.dumps(_fins_vs_trimesh(abs(a.fins), a.repeat, a.fins < 0)))
        return
    from furpipe.fixtures.shapes import torus_with_faces, write_obj
    tmp = Path(tempfile.mkdtemp(prefix="furpipe-bench-"))
    cases = []
    sh = Path(a.shared)
    for name in ("spot_triangulated.obj", "skull.obj"):
        if (sh / name).is_file():
            cases.append((name, str(sh / name)))
    for n in (100_000, 1_000_000):
        p = tmp / f"torus_{n // 1000}k.obj"
        write_obj(torus_with_faces(n), p)
        cases.append((p.name + " (st)", str(p)))

    def child(*args):
        r = subprocess.run([sys.executable, "-m", "furpipe.bench.geometry", *args], capture_output=True, text=True)
        if r.returncode:
            raise SystemExit(r.stderr)
        return json.loads(r.stdout)

    stages = [*STAGES, "total"]
    print(f"## Geometry stages (median of {a.repeat}, seconds; peak RSS of the process)\n")
    print("| mesh | faces | st | " + " | ".join(stages) + " | peak MB |")
    print("|---" * (len(stages) + 4) + "|")
    res = {}
    for label, path in cases:
        r = child("--case", path, "--repeat", str(a.repeat))
        res[label] = r
        print(f"| {label} | {r['faces']} | {r['uv']} | " + " | ".join(f"{r[s]:.3f}" for s in stages)
              + f" | {r['peak_mb']:.0f} |")
    k100, k1m = "torus_100k.obj (st)", "torus_1000k.obj (st)"
    if k100 in res and k1m in res:
        print(f"\ntime(1M) / time(100k), whole pipeline with valid st: "
              f"{res[k1m]['total'] / res[k100]['total']:.1f} (target <= 12)")
    print("\n## Fins (finEdges, finFaces, finSt, du/dv) against trimesh edges_unique + face_adjacency\n")
    print("| faces | face order | furpipe s | trimesh s | speed-up |")
    print("|---|---|---|---|---|")
    for n in (100_000, 1_000_000):
        for shuffled in (False, True):
            r = child("--fins", str(-n if shuffled else n), "--repeat", str(a.repeat))
            print(f"| {r['faces']} | {'shuffled' if shuffled else 'as generated'} | {r['ours']:.3f} | "
                  f"{r['trimesh']:.3f} | {r['trimesh'] / r['ours']:.2f}x |")
    for f in tmp.iterdir():
        f.unlink()
    tmp.rmdir()
    print(f"\nmachine: {os.cpu_count()} cores, numpy {np.__version__}")


if __name__ == "__main__":
    main()
