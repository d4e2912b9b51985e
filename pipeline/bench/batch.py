"""Batch benchmark: assets per minute with 1 and 2 local workers, and the Dask path's overhead.

    python -m furpipe.bench.batch [--assets N] [--faces F]

The same batch (N generated tori with st, default fur) runs into fresh output folders:
local pool with 1 worker, with 2, then a Dask LocalCluster of 2 single-threaded worker
processes (cluster start-up is timed apart from the batch).
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path


def main(argv=None) -> None:
    from distributed import LocalCluster

    from furpipe.batch import run_batch, summary, tasks_from
    from furpipe.fixtures.shapes import torus_with_faces, write_obj

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--assets", type=int, default=8)
    ap.add_argument("--faces", type=int, default=20000)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "in"
        src.mkdir()
        for i in range(a.assets):
            write_obj(torus_with_faces(a.faces + 1000 * i, name=f"t{i}"), src / f"t{i}.obj")
        rows = []

        def run(label, **kw):
            out = Path(tmp) / label.replace(" ", "_")
            t0 = time.perf_counter()
            res = run_batch(tasks_from(src, "convert"), out, **kw)
            dt = time.perf_counter() - t0
            assert summary(res)["done"] == a.assets, [r.message for r in res if r.status == "failed"]
            rows.append((label, dt, a.assets / dt * 60))
            return dt
        t1 = run("local, 1 worker", jobs=1)
        t2 = run("local, 2 workers", jobs=2)
        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=40)
        start = time.perf_counter() - t0
        td = run("dask LocalCluster, 2 workers", scheduler=cluster.scheduler_address)
        cluster.close()
    print(f"## Batch convert: {a.assets} tori of {a.faces}..{a.faces + 1000 * (a.assets - 1)} faces, default fur\n")
    print("| executor | seconds | assets / minute |\n|---|---|---|")
    for label, dt, apm in rows:
        print(f"| {label} | {dt:.1f} | {apm:.1f} |")
    print(f"\nspeed-up of 2 local workers over 1: {t1 / t2:.2f}x; Dask (2 workers) / local pool (2 workers): "
          f"{td / t2:.2f}x time; cluster start-up {start:.1f} s (not in the batch time). {os.cpu_count()} cores.")


if __name__ == "__main__":
    main()
