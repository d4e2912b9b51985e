"""Grooming benchmark: shells and fins against the real strands, uncombed and combed; and
(--field) how smooth the guided comb is against its cost.

    python -m furpipe.bench.groom [--size N] [--hairs N] [--seeds N] [--field]

The strand reference grows the asset's own hairs with the same comb (furpipe.bench.strands),
so the error it measures is the shells' and fins' error at drawing bent fur; the issue's bound:
combed within +10% of the uncombed error. Each case is measured on several fur tiles (the tile's
seed): one tile's hairs move its ratio by a few points, so the table gives the mean and range.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from .metrics import dssim, rmse_linear

BG = (0.045, 0.05, 0.06)
SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "meshes"
GUIDES = Path(__file__).resolve().parents[2] / "tests" / "data" / "spot_guides.json"
FIELD_MESHES = ("spot_triangulated.obj", "bunny.obj", "hand_lowres.obj", "Fox.glb", "fandisk.obj")
# the guided field's variants: the spread's reweighting rounds (None: no spread)
FIELD_ROUNDS = (None, 0, 2, 4, 8)


CASES = (("uncombed", {}), ("combed: down and back, 0.6 rad", {"comb": (0.0, -1.0, -0.6)}),
         ("combed: guides (tests/data/spot_guides.json)", {"comb_guides": str(GUIDES)}))


def measure(size: int = 256, hairs: int = 1500, views=(150.0, 60.0, 270.0), supersample: int = 8,
            seeds=(1, 2, 3, 4)) -> list[dict]:
    """One row per case: per-seed errors (means over the views) against the strands."""
    from ..convert.run import ConvertOptions, bundled_sample, convert
    from ..preview.render import Renderer, display_transform, headless_context
    from .strands import StrandRenderer
    rows = []
    ctx = headless_context()
    with tempfile.TemporaryDirectory() as tmp:
        for i, (label, extra) in enumerate(CASES):
            if "comb_guides" in extra and not Path(extra["comb_guides"]).is_file():
                continue
            row = {"case": label, "strands": [], "rmse": [], "dssim": []}
            for seed in seeds:
                # a name of its own each: USD keeps a layer it has opened, so a path must not be reused
                rep = convert(bundled_sample(), tmp, ConvertOptions(
                    name=f"spot{i}_{seed}", preset="long", set={"hairs": hairs, "seed": seed},
                    comb_strength=0.6, **extra))
                r = Renderer(rep.asset, ctx=ctx)
                sr = StrandRenderer(r)
                e_r, e_d = [], []
                for az in views:
                    cam = r.default_camera(azimuth=az, elevation=20.0)
                    a = r.render(cam, (size, size), background=BG)
                    b = sr.render(cam, (size, size), supersample, background=BG)
                    e_r.append(rmse_linear(a, b))
                    e_d.append(dssim(display_transform(a), display_transform(b)))
                row["strands"].append(sr.count)
                row["rmse"].append(float(np.mean(e_r)))
                row["dssim"].append(float(np.mean(e_d)))
                r.release()
            rows.append(row)
    ctx.release()
    return rows


def table(rows: list[dict]) -> list[str]:
    """Mean errors over the seeds, the ratio of the means to the uncombed, and the range of the
    per-seed ratios (each seed against the uncombed asset of the same tile)."""
    base = rows[0]
    out = [f"Fur tiles (seeds): {len(base['rmse'])}; errors are their means.", "",
           "| case | strands (mean) | RMSE to strands | DSSIM to strands | RMSE vs uncombed (per-seed range) | "
           "DSSIM vs uncombed (per-seed range) |", "|---|---|---|---|---|---|"]

    def rel(x, key):
        r = 100 * (np.array(x[key]) / np.array(base[key]) - 1)
        return f"{100 * (np.mean(x[key]) / np.mean(base[key]) - 1):+.1f}% ({r.min():+.1f} .. {r.max():+.1f})"
    for x in rows:
        out.append(f"| {x['case']} | {np.mean(x['strands']):,.0f} | {np.mean(x['rmse']):.4f} | {np.mean(x['dssim']):.4f} | "
                   f"{rel(x, 'rmse')} | {rel(x, 'dssim')} |")
    return out


def guide_sets(points: np.ndarray, faces: np.ndarray, seeds=range(1, 6)) -> list[list]:
    """Per seed, three guides at random used points, heading in random directions."""
    from ..convert.guides import Guide
    used = np.unique(faces)
    out = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        pick = rng.choice(used, 3, replace=False)
        out.append([Guide(points[p], rng.standard_normal(3), None) for p in pick])
    return out


def measure_field(folder: Path = SHARED, rounds=FIELD_ROUNDS) -> list[dict]:
    """Per variant, summed over the guide sets (spot's test set and five seeded sets on each of
    FIELD_MESHES): singular points, edges turning more than TOL.comb_turn_deg by rings out from
    the singular faces' corners (1+: the first loop and beyond; 2+: beyond the first loops, where
    the bound holds; 3+), and the time comb_from_guides takes."""
    import time

    from ..convert.clean import clean
    from ..convert.groom import comb_from_guides
    from ..convert.guides import read_guides
    from ..mesh.tangent import edge_turns, singular_faces, singular_rings
    from ..ingest import load
    from ..mesh.normals import vertex_normals
    from ..params import TOL
    rows = {r: {"rounds": r, "sets": 0, "singular": 0, "rings": np.zeros(3, np.int64), "seconds": 0.0} for r in rounds}
    for name in FIELD_MESHES:
        if not (folder / name).is_file():
            continue
        m, _ = clean(load(folder / name)[0])
        n = vertex_normals(m.points, m.faces)
        sets = ([read_guides(GUIDES)] if name.startswith("spot") else []) + guide_sets(m.points, m.faces)
        for guides in sets:            # a loop over guide sets and variants: each a whole solve
            for r in rounds:
                t = time.perf_counter()
                comb = comb_from_guides(m.points, m.faces, n, guides, 0.6, spread_rounds=r).comb
                rows[r]["seconds"] += time.perf_counter() - t
                sing = singular_faces(m.faces, n, comb)
                e, deg = edge_turns(m.faces, n, comb)
                hops = singular_rings(m.faces, m.n_points, sing, e, 3)
                rows[r]["rings"] += [int(((deg > TOL.comb_turn_deg) & (hops >= k)).sum()) for k in (1, 2, 3)]
                rows[r]["singular"] += len(sing)
                rows[r]["sets"] += 1
    return list(rows.values()) if any(x["sets"] for x in rows.values()) else []


def field_table(rows: list[dict]) -> list[str]:
    from ..params import TOL
    deg = f"{TOL.comb_turn_deg:g}"
    out = [f"Guide sets: {rows[0]['sets']}; edges over {deg} degrees by rings out from the singular faces' corners, "
           "summed over the sets.", "",
           "| guided field | singular points | first loop and beyond (1+ rings) | beyond the first loops (2+: the bound) "
           "| 3+ rings | seconds, all sets |", "|---|---|---|---|---|---|"]
    for x in rows:
        r = x["rounds"]
        label = "flow and taper, no spread" if r is None else f"spread, {r} reweighting round{'s' if r != 1 else ''}"
        if r == 4:
            label += " (the default)"
        a, b, c = x["rings"]
        out.append(f"| {label} | {x['singular']} | {a} | {b} | {c} | {x['seconds']:.1f} |")
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--hairs", type=int, default=1500)
    ap.add_argument("--seeds", type=int, default=4, help="fur tiles measured (seeds 1..N)")
    ap.add_argument("--field", action="store_true", help="only the guided field's smoothness against its time "
                                                          "(needs ../shared/meshes; about a minute)")
    a = ap.parse_args(argv)
    if a.field:
        rows = measure_field()
        print("\n".join(field_table(rows)) if rows else f"no meshes of {', '.join(FIELD_MESHES)} in {SHARED}")
        return
    print("\n".join(table(measure(a.size, a.hairs, seeds=tuple(range(1, a.seeds + 1))))))


if __name__ == "__main__":
    main()
