"""Fur coordinates benchmark: time and quality against whole-mesh xatlas, the chart size's
trade of time against seams, the shared meshes' st against their fur coordinates, and (with
--convert) whole converts at scale against xatlas and pymeshlab.

    python -m furpipe.bench.furcoords [--quick] [--convert] [--shared DIR]

Every timed case runs in a process of its own, so its peak memory (VmHWM) is its own. Organic
test shapes are `furpipe.fixtures.shapes.blob` (an icosphere with seeded bumps: no one chart holds it).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .geometry import _peak_rss_mb
from .metrics import alternated, loglog_slope, round_ratio

LEVELS = (5, 6, 7, 8)            # blob faces: 20k, 82k, 328k, 1.3M
XATLAS_LEVELS = (5, 6)           # whole-mesh xatlas past 82k takes minutes and grows faster
CHART_SWEEP = (2048, 4096, 8192, 16384)
SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "meshes"


def _quality(points, faces, st, idx) -> dict:
    from ..convert.furcoords import seams
    from ..mesh.quality import coordinate_quality
    q = coordinate_quality(points, faces, st, idx).as_dict()
    n, length = seams(points, faces, idx)
    diag = float(np.linalg.norm(np.ptp(points, axis=0)))
    return {**q, "seam_edges": n, "seam_length_diag": length / max(diag, 1e-300)}


def _mesh(spec: str):
    from ..fixtures.shapes import blob
    if spec.startswith("blob:"):
        return blob(int(spec.split(":")[1]))
    from ..convert.clean import clean
    from ..ingest import load
    m, _ = clean(load(spec)[0])
    return m


def case(spec: str, method: str, chart_faces: int | None = None) -> dict:
    """One timed run (in this process): 'fur' coordinates or whole-mesh 'xatlas' on a mesh."""
    from ..params import FurCoordParams
    m = _mesh(spec)
    t0 = time.perf_counter()
    if method == "fur":
        from ..convert.furcoords import fur_coordinates
        p = FurCoordParams() if chart_faces is None else FurCoordParams(chart_faces=chart_faces)
        fc = fur_coordinates(m.points, m.faces, p)
        st, idx, charts = fc.st, fc.st_indices, fc.charts
    else:
        from ..convert.parameterize import st_quality, unwrap_xatlas
        out = unwrap_xatlas(m)
        st, idx = out.st, out.st_indices
        charts = st_quality(out)[0].charts
    s = time.perf_counter() - t0
    return {"faces": m.n_faces, "s": s, "peak_mb": _peak_rss_mb(), "charts": charts,
            **_quality(m.points, m.faces, st, idx)}


def convert_case(path: str, xatlas: bool) -> dict:
    """A whole convert (tiny fur tile: the geometry is what is measured) in this process, with
    the allocator as the command line sets it."""
    from ..alloc import tune_allocator
    from ..convert.run import ConvertOptions, convert
    tune_allocator()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rep = convert(path, tmp, ConvertOptions(set={"hairs": 500, "resolution": 32, "shells": 4},
                                                xatlas=xatlas))
        s = time.perf_counter() - t0
    return {"faces": rep.meshes[0]["faces"], "s": s, "peak_mb": _peak_rss_mb(), "stages": rep.timings}


def load_case(path: str) -> dict:
    """pymeshlab's bare load of a mesh file: the floor a convert is compared with."""
    import pymeshlab
    t0 = time.perf_counter()
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(path)
    n = ms.current_mesh().face_number()
    return {"faces": n, "s": time.perf_counter() - t0, "peak_mb": _peak_rss_mb()}


def child(*args) -> dict:
    r = subprocess.run([sys.executable, "-m", "furpipe.bench.furcoords", *args], capture_output=True, text=True)
    if r.returncode:
        raise RuntimeError(f"furcoords bench case {args} failed: {r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def _paired_runs(a: tuple, b: tuple, runs: int = 5) -> tuple[dict, dict, float]:
    """Child cases a and b alternated, each in its own process, the order flipped each round:
    the median a run, the median b run and the median of the rounds' a / b. One convert or load
    swings by 30-40% on this machine from one minute to the next: run in blocks (three converts,
    then three loads, as this bench did), the two met different minutes."""
    xs, ys = alternated(lambda: child(*a), lambda: child(*b), runs)
    a_run, b_run = (sorted(rs, key=lambda r: r["s"])[runs // 2] for rs in (xs, ys))
    return a_run, b_run, round_ratio(xs, ys, "s")


def scaling(levels=LEVELS, xatlas_levels=XATLAS_LEVELS) -> dict:
    rows = []
    for lvl in levels:
        rows.append({"method": "fur coordinates", **child("--case", f"blob:{lvl}", "fur")})
        if lvl in xatlas_levels:
            rows.append({"method": "xatlas (whole mesh)", **child("--case", f"blob:{lvl}", "xatlas")})
    slopes = {}
    for meth in ("fur coordinates", "xatlas (whole mesh)"):
        sel = [x for x in rows if x["method"] == meth]
        if len(sel) >= 2:
            slopes[meth] = loglog_slope([x["faces"] for x in sel], [x["s"] for x in sel])
    return {"rows": rows, "slopes": slopes}


def chart_sweep(level: int = 7, sizes=CHART_SWEEP) -> list[dict]:
    return [{"chart_faces": n, **child("--case", f"blob:{level}", "fur", "--chart-faces", str(n))} for n in sizes]


def shared_meshes(folder: Path = SHARED) -> list[dict]:
    """The input st's density against the fur coordinates', on every shared mesh."""
    from ..convert.clean import clean
    from ..convert.furcoords import fur_coordinates
    from ..mesh.quality import coordinate_quality
    from ..ingest import load
    rows = []
    for p in sorted(folder.glob("*")) if folder.is_dir() else []:
        if p.suffix.lower() not in (".obj", ".ply", ".glb"):
            continue
        m, _ = clean(load(p)[0])
        st = coordinate_quality(m.points, m.faces, m.st, m.st_indices).as_dict() if m.has_st else None
        fc = fur_coordinates(m.points, m.faces)
        rows.append({"mesh": p.name, "faces": m.n_faces, "st": st, "fur": fc.quality.as_dict(), "charts": fc.charts})
    return rows


def converts(folder: Path = SHARED) -> list[dict]:
    """Whole converts at scale, each against the comparison the fur-coordinates issue names."""
    from ..convert.furcoords import fur_coordinates
    from ..fixtures.shapes import blob, torus_with_faces, write_obj
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        skull = folder / "skull.obj"
        if skull.is_file():
            a = child("--convert", str(skull))
            x = child("--case", str(skull), "xatlas")
            rows.append({"what": "skull (100k, no UVs): convert / xatlas alone on skull", "a": a["s"], "b": x["s"],
                         "peak_mb": a["peak_mb"], "target": "<= 1/3"})
            m = _mesh(str(skull))
            from ..mesh.topology import unique_edges
            e, inv = unique_edges(m.faces, m.n_points)        # midpoint subdivision once: 400k faces
            n = m.n_points
            p = np.concatenate([m.points, 0.5 * (m.points[e[:, 0]] + m.points[e[:, 1]])])
            q = inv.reshape(-1, 3) + n
            f = m.faces
            f4 = np.concatenate([np.stack([f[:, 0], q[:, 0], q[:, 2]], 1), np.stack([f[:, 1], q[:, 1], q[:, 0]], 1),
                                 np.stack([f[:, 2], q[:, 2], q[:, 1]], 1), q])
            big = Path(tmp) / "skull400k.obj"
            write_obj(m.with_(points=p, faces=f4, st=None, st_indices=None), big)
            b = child("--convert", str(big))
            rows.append({"what": "skull x4 (400k, no UVs): convert / xatlas alone on skull's 100k", "a": b["s"],
                         "b": x["s"], "peak_mb": b["peak_mb"], "target": "< 1"})
        organic = Path(tmp) / "blob1m.obj"
        write_obj(blob(8), organic)
        c = child("--convert", str(organic))
        rows.append({"what": f"blob ({c['faces']:,} faces, no UVs): convert, seconds", "a": c["s"], "b": None,
                     "peak_mb": c["peak_mb"], "target": "< 180 s, < 2500 MB"})
        tor = Path(tmp) / "torus1m.obj"
        write_obj(torus_with_faces(1_000_000), tor)
        d, ld, ratio = _paired_runs(("--convert", str(tor)), ("--load", str(tor)))
        rows.append({"what": "torus (1M, valid UVs): convert / pymeshlab's bare load", "a": d["s"], "b": ld["s"],
                     "ratio": ratio, "peak_mb": d["peak_mb"], "target": "<= 3", "stages": d["stages"]})
        # valid and even UVs (as a careful unwrap gives): no fur coordinates, the rest of the path alone
        m = blob(8)
        fc = fur_coordinates(m.points, m.faces)
        even = Path(tmp) / "blob_even_st.obj"
        write_obj(m.with_(st=fc.st, st_indices=fc.st_indices), even)
        e, le, ratio = _paired_runs(("--convert", str(even)), ("--load", str(even)))
        rows.append({"what": f"blob ({e['faces']:,} faces, valid and even UVs): convert / pymeshlab's bare load",
                     "a": e["s"], "b": le["s"], "ratio": ratio, "peak_mb": e["peak_mb"], "target": "<= 3",
                     "stages": e["stages"]})
    return rows


def tables(sc: dict, sweep: list, shared: list, conv: list | None) -> list[str]:
    out = ["### Fur coordinates against whole-mesh xatlas (organic blobs)", "",
           "| method | faces | seconds | peak MB | charts | seam edges | seam length / diagonal | density off 2x | "
           "p95/p5 | angle deg |", "|---|---|---|---|---|---|---|---|---|---|"]
    for x in sc["rows"]:
        out.append(f"| {x['method']} | {x['faces']:,} | {x['s']:.2f} | {x['peak_mb']:.0f} | {x['charts']} | "
                   f"{x['seam_edges']:,} | {x['seam_length_diag']:.1f} | {x['off_2x']:.2%} | {x['spread']:.2f} | "
                   f"{x['angle_deg']:.2f} |")
    out += ["", "Log-log slopes of time against faces: " + ", ".join(f"{k} {v:.2f}" for k, v in sc["slopes"].items())
            + ". xatlas packs an atlas the fur never needs (its tile repeats) and grows faster than linearly; "
            "it is not run past the second size here.", ""]
    if sweep:
        out += ["### Chart size: time against seams", "",
                f"`FurCoordParams.chart_faces` (seeds are spaced for charts of about this many faces) on the "
                f"{sweep[0]['faces']:,}-face blob: bigger charts mean fewer seams (where the fur's pattern breaks) and "
                "larger sparse solves.", "",
                "| chart_faces | seconds | charts | seam length / diagonal | p95/p5 | angle deg |", "|---|---|---|---|---|---|"]
        out += [f"| {x['chart_faces']} | {x['s']:.2f} | {x['charts']} | {x['seam_length_diag']:.1f} | {x['spread']:.3f} | "
                f"{x['angle_deg']:.3f} |" for x in sweep]
        out.append("")
    if shared:
        out += ["### Hair density on the shared meshes: their st against the fur coordinates", "",
                "| mesh | faces | st: off 2x | st: p95/p5 | st: angle | fur: off 2x | fur: p95/p5 | fur: angle | fur charts |",
                "|---|---|---|---|---|---|---|---|---|"]
        for x in shared:
            s = x["st"]
            st = f"{s['off_2x']:.1%} | {s['spread']:.3g} | {s['angle_deg']:.2f}" if s else "no st | - | -"
            f = x["fur"]
            out.append(f"| {x['mesh']} | {x['faces']:,} | {st} | {f['off_2x']:.2%} | {f['spread']:.2f} | "
                       f"{f['angle_deg']:.2f} | {x['charts']} |")
        out.append("")
    if conv:
        out += ["### Whole converts at scale", "", "| case | measured | against | ratio | peak MB | target |",
                "|---|---|---|---|---|---|"]
        for x in conv:
            ratio = f"{x.get('ratio', x['a'] / x['b']):.2f}" if x["b"] else "-"
            out.append(f"| {x['what']} | {x['a']:.1f} s | {x['b']:.1f} s | {ratio} | {x['peak_mb']:.0f} | {x['target']} |"
                       if x["b"] else f"| {x['what']} | {x['a']:.1f} s | - | - | {x['peak_mb']:.0f} | {x['target']} |")
        out += ["", "Each convert and each load runs in its own process. In the rows against the bare load, "
                    "the two alternate over five rounds, the order flipped each round: the times are the median "
                    "convert and the median load (the stages are the median convert's), the ratio the median of "
                    "the rounds' ratios."]
        for x in conv:
            if "stages" in x:
                out += ["", f"Stages of the convert, {x['what'].split(':')[0]}: " + ", ".join(
                    f"{k} {v:.2f} s" for k, v in x["stages"].items()) + "."]
        out.append("")
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="two sizes, no sweep")
    ap.add_argument("--convert", nargs="?", const="__all__", help="also whole converts at scale (minutes)")
    ap.add_argument("--shared", default=str(SHARED))
    ap.add_argument("--case", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--chart-faces", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--load", help=argparse.SUPPRESS)
    ap.add_argument("--xatlas", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.case:
        print(json.dumps(case(a.case[0], a.case[1], a.chart_faces)))
        return
    if a.load:
        print(json.dumps(load_case(a.load)))
        return
    if a.convert and a.convert != "__all__":
        print(json.dumps(convert_case(a.convert, a.xatlas)))
        return
    sc = scaling(LEVELS[:2] if a.quick else LEVELS, XATLAS_LEVELS[:1] if a.quick else XATLAS_LEVELS)
    sweep = [] if a.quick else chart_sweep()
    conv = converts(Path(a.shared)) if a.convert else None
    print("\n".join(tables(sc, sweep, shared_meshes(Path(a.shared)), conv)))


if __name__ == "__main__":
    main()
