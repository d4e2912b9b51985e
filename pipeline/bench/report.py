"""`furpipe bench`: speed against error, measured against real strands, in one report.

    furpipe bench [--quick] [-o docs/benchmarks]

Sections, each a table and a plot: render (shell count x fins x tile resolution, against the
real-strand reference of the same views and against a 128-shell render, with the Pareto
front), level of detail over a camera path from close-up to far, hole filling against OIIO
push-pull, geometry stages against face count (log-log slopes), xatlas options against
distortion, synthesis against hair count and layers; then the defaults the curves choose. All
numbers come from one process and session: medians of several runs.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .geometry import STAGES
from .metrics import loglog_slope, median_time

BG = (0.045, 0.05, 0.06)
HAIRS = 1500            # hairs per tile (full and quick): 511k strands on spot keep the reference tractable
SUPERSAMPLE = 8         # strands: 8x8 samples per pixel (hairs are far thinner than a pixel)
DEFAULT_SHELLS = 16     # HairParams().shells: the asset's fur:shellCount, the fixed default
# The stated LOD bound: over the camera path, LOD may raise the mean error against the strands
# by at most these fractions of the fixed default's.
LOD_RMSE_BOUND = 0.10
LOD_DSSIM_BOUND = 0.20
# A default is the cheapest setting whose error is within this fraction of the best measured.
KNEE = 0.05


@dataclass(frozen=True)
class Plan:
    """How much one run measures."""

    size: tuple
    runs: int
    azimuths: tuple
    resolutions: tuple
    counts: tuple
    path_steps: int
    lod_grid: tuple          # (pixels per shell, min shells, fin pixels[, even counts])
    fill_res: int
    fill_layers: int
    synth_hairs: tuple
    synth_layers: tuple
    geo_faces: tuple
    xatlas_grid: tuple       # (max_cost, max_iterations)
    fur_levels: tuple = (5, 6, 7, 8)     # blob subdivision levels: 20k .. 1.3M faces
    fur_xatlas_levels: tuple = (5, 6)    # whole-mesh xatlas beside them
    hairs: int = HAIRS       # per tile, in the rendered assets


FULL = Plan(size=(320, 320), runs=5, azimuths=(150.0, 60.0, 270.0), resolutions=(128, 256, 512),
            counts=(4, 8, 16, 32, 64), path_steps=8,
            lod_grid=tuple((p, m, f) for p in (2.0, 3.0, 4.0, 5.0) for m in (2, 3) for f in (1.0, 4.0)),
            fill_res=512, fill_layers=32, synth_hairs=(2000, 8000, 32000), synth_layers=(8, 16, 32, 64),
            geo_faces=(10_000, 30_000, 100_000, 300_000, 1_000_000),
            xatlas_grid=tuple((c, i) for c in (0.5, 1.0, 2.0, 4.0, 8.0) for i in (1, 4)))
QUICK = Plan(size=(160, 160), runs=3, azimuths=(150.0,), resolutions=(256,), counts=(4, 16, 64),
             path_steps=4, lod_grid=((3.0, 3, 3.0),), fill_res=128, fill_layers=8, synth_hairs=(2000, 8000),
             synth_layers=(8,), geo_faces=(10_000, 30_000), xatlas_grid=((2.0, 1),), fur_levels=(4, 5),
             fur_xatlas_levels=(4,), hairs=1000)
# the smallest run that still exercises every section: for the test of the report itself
TINY = Plan(size=(64, 64), runs=1, azimuths=(150.0,), resolutions=(256,), counts=(4, 16), path_steps=3,
            lod_grid=((2.0, 3, 1.0),), fill_res=64, fill_layers=4, synth_hairs=(500, 1000), synth_layers=(4,),
            geo_faces=(2_000, 4_000), xatlas_grid=((2.0, 1),), fur_levels=(3, 4), fur_xatlas_levels=(3,), hairs=150)


# -- pure helpers (tested) --------------------------------------------------------------------
def pareto_front(cost, err) -> list[int]:
    """Indices of the points no other point beats in both cost and error, cheapest first."""
    order = np.lexsort((np.asarray(err), np.asarray(cost)))
    front, best = [], np.inf
    for i in order:
        if err[i] < best:
            front.append(int(i))
            best = err[i]
    return front


def knee(cost, err, tol: float = KNEE) -> int:
    """Index of the cheapest point whose error is within `tol` (relative) of the least error."""
    err = np.asarray(err, np.float64)
    ok = np.flatnonzero(err <= err.min() * (1.0 + tol) + 1e-15)
    return int(ok[np.argmin(np.asarray(cost, np.float64)[ok])])


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _table(header: list[str], rows: list[list]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + \
        ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]


def _asset(tmp: Path, name: str, res: int, shells: int, hairs: int = HAIRS):
    from ..convert.run import ConvertOptions, bundled_sample, convert
    rep = convert(bundled_sample(), tmp, ConvertOptions(name=name, preset="long", set={
        "resolution": res, "shells": shells, "hairs": hairs}))
    return rep.asset


# -- render ------------------------------------------------------------------------------------
def strand_runs(plan: Plan) -> int:
    """Timed runs of the strand reference (seconds a frame, so fewer than the shells get)."""
    return max(1, plan.runs - 2)


def render_section(ctx, tmp: Path, plan: Plan, out: Path, plt) -> dict:
    from ..preview.gl import RenderOptions
    from ..preview.render import Renderer, display_transform, write_png
    from .strands import StrandRenderer
    from .metrics import dssim, rmse_linear

    size = plan.size
    r128 = Renderer(_asset(tmp, "spot_ref", 256, 128, plan.hairs), ctx=ctx)
    cams = [r128.default_camera(azimuth=a).dolly(0.75) for a in plan.azimuths]
    sr = StrandRenderer(r128)
    # frame times are draw times (to the finished frame, not reading it back), for every renderer
    t_strand, _ = median_time(lambda: [sr.draw(c, size, SUPERSAMPLE) for c in cams], strand_runs(plan))
    strands = [sr.render(c, size, SUPERSAMPLE, BG) for c in cams]
    sdisp = [display_transform(s) for s in strands]
    fine = sr.render(cams[0], size, 2 * SUPERSAMPLE, BG)
    t_coarse, _ = median_time(lambda: sr.draw(cams[0], size, 2), strand_runs(plan))
    noise = (rmse_linear(strands[0], fine), dssim(sdisp[0], display_transform(fine)))
    ref128 = [r128.render(c, size, RenderOptions(shells=128)) for c in cams]
    rdisp = [display_transform(x) for x in ref128]

    def measure(r, opts, **tags):
        t, _ = median_time(lambda: [r.draw(c, size, opts) for c in cams], plan.runs)
        imgs = [r.render(c, size, opts) for c in cams]
        disp = [display_transform(x) for x in imgs]
        return dict(tags, ms=1000 * t / len(cams),
                    rmse=float(np.mean([rmse_linear(a, b) for a, b in zip(imgs, strands)])),
                    dssim=float(np.mean([dssim(a, b) for a, b in zip(disp, sdisp)])),
                    rmse128=float(np.mean([rmse_linear(a, b) for a, b in zip(imgs, ref128)])),
                    dssim128=float(np.mean([dssim(a, b) for a, b in zip(disp, rdisp)])), disp=disp)

    default = Renderer(_asset(tmp, "spot_default", 256, DEFAULT_SHELLS, plan.hairs), ctx=ctx)
    head = measure(default, RenderOptions(), res=256, shells=DEFAULT_SHELLS, fins=True, oblique=True)
    write_png(out / "strands.png", np.concatenate(sdisp, axis=1))
    write_png(out / "default.png", np.concatenate(head["disp"], axis=1))
    rows = []
    for res in plan.resolutions:
        r = r128 if res == 256 else Renderer(_asset(tmp, f"spot_{res}", res, 64, plan.hairs), ctx=ctx)
        for n in plan.counts:
            for fins in (True, False):
                for oblique in ((True, False) if res == 256 and fins else (True,)):
                    rows.append(measure(r, RenderOptions(shells=n, fins=fins, oblique=oblique),
                                        res=res, shells=n, fins=fins, oblique=oblique))
        if r is not r128:
            r.release()
    for x in rows + [head]:
        x.pop("disp")

    main = [x for x in rows if x["oblique"]]
    front = [main[i] for i in pareto_front([x["ms"] for x in main], [x["rmse"] for x in main])]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, key, label in ((axes[0], "rmse", "RMSE to real strands (linear)"), (axes[1], "dssim", "DSSIM to real strands")):
        for res in plan.resolutions:
            for fins, mk in ((True, "o"), (False, "x")):
                sel = [x for x in main if x["res"] == res and x["fins"] == fins]
                ax.plot([x["ms"] for x in sel], [x[key] for x in sel], mk + "-", label=f"{res}px tile, fins {'on' if fins else 'off'}")
        sel = [x for x in rows if not x["oblique"]]
        ax.plot([x["ms"] for x in sel], [x[key] for x in sel], "s:", color="grey", label="256px, fins on, no oblique correction")
        if key == "rmse":
            ax.plot([x["ms"] for x in front], [x["rmse"] for x in front], "k--", lw=1, label="Pareto front")
        ax.set_xscale("log")
        ax.set_xlabel("ms per frame")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=7)
    _save(fig, out / "render.png")
    return dict(rows=rows, front=front, head=head, strand_ms=1000 * t_strand / len(cams), strands=sr.count,
                strand_coarse_ms=1000 * t_coarse,
                noise=noise, r128=r128, sr=sr, default=default)


def lod_section(rs: dict, plan: Plan, out: Path, plt) -> dict:
    from ..preview.gl import RenderOptions
    from ..preview.render import display_transform
    from .metrics import dssim, rmse_linear

    r, sr, size = rs["default"], rs["sr"], plan.size
    # the framing camera at each distance: its clipping planes follow it (a dolly kept the framing
    # distance's far plane, so the far steps were clipped away and drew nothing)
    path = [r.default_camera(azimuth=150.0, distance=d) for d in np.geomspace(0.3, 4.0, plan.path_steps)]
    strands = [sr.render(c, size, SUPERSAMPLE, BG) for c in path]
    sdisp = [display_transform(s) for s in strands]
    prim = next(iter(r.index.prims.values()))

    fixed_opts = RenderOptions(shells=DEFAULT_SHELLS)

    def frames(opts):
        return [r.draw(c, size, opts) for c in path]

    def measure(opts):
        """Error of each frame, and the speed-up over the fixed default timed in pairs (fixed,
        this, fixed, this, ...): the median of the per-pair ratios cancels the machine's drift."""
        imgs, drawn, fins, px, levels, clusters = [], [], [], [], [], []
        for c in path:
            imgs.append(r.render(c, size, opts))
            drawn.append(r.last_drawn[prim.path])
            fins.append(getattr(prim, "fins_drawn", 0) if opts.fins else 0)
            levels.append(getattr(prim, "level_drawn", 0))
            clusters.append((getattr(prim, "clusters_drawn", 0), len(prim.clusters)))
            px.append(r.delegate.projected_fur_pixels(prim, c, size, opts))
        frames(fixed_opts)
        ratios, ts = [], []
        for _ in range(plan.runs):
            t0 = time.perf_counter()
            frames(fixed_opts)
            t1 = time.perf_counter()
            frames(opts)
            t2 = time.perf_counter()
            ratios.append((t1 - t0) / (t2 - t1))
            ts.append(t2 - t1)
        e = [rmse_linear(a, b) for a, b in zip(imgs, strands)]
        d = [dssim(display_transform(a), b) for a, b in zip(imgs, sdisp)]
        return dict(s=float(np.median(ts)), speedup=float(np.median(ratios)), rmse=float(np.mean(e)),
                    dssim=float(np.mean(d)), frame_rmse=e, frame_dssim=d, drawn=drawn, fins=fins, px=px,
                    levels=levels, clusters=clusters, faces=[len(prim.tris) if k == 0 else len(prim.levels[k - 1].tris)
                                                             for k in levels])

    fixed = measure(fixed_opts)
    lod = measure(RenderOptions(lod=True))
    grid = []
    for p, m, f, *even in plan.lod_grid:
        x = measure(RenderOptions(lod=True, lod_pixels_per_shell=p, lod_min_shells=m, lod_fin_pixels=f,
                                  lod_even=even[0] if even else True))
        grid.append(dict(x, pps=p, min=m, finpx=f, even=even[0] if even else True))
    for x in [lod] + grid:
        x["drmse"] = x["rmse"] / fixed["rmse"] - 1.0
        x["ddssim"] = x["dssim"] / fixed["dssim"] - 1.0
        x["ok"] = x["drmse"] <= LOD_RMSE_BOUND and x["ddssim"] <= LOD_DSSIM_BOUND
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.6))
    steps = np.arange(len(path))
    ax[0].plot(steps, fixed["drawn"], "o-", label=f"fixed {DEFAULT_SHELLS}")
    ax[0].plot(steps, lod["drawn"], "s-", label="LOD")
    ax[0].set_xlabel("camera step (close-up to far)")
    ax[0].set_ylabel("shells drawn")
    ax[0].legend(fontsize=8)
    ax[1].plot(steps, fixed["frame_rmse"], "o-", label=f"fixed {DEFAULT_SHELLS}")
    ax[1].plot(steps, lod["frame_rmse"], "s-", label="LOD")
    ax[1].set_xlabel("camera step (close-up to far)")
    ax[1].set_ylabel("RMSE to real strands")
    ax[1].legend(fontsize=8)
    _save(fig, out / "lod.png")
    ok = [x for x in grid if x["ok"]]
    best = max(ok, key=lambda x: x["speedup"]) if ok else None
    return dict(fixed=fixed, lod=lod, grid=grid, best=best, path=path, strands=strands)


# -- textures ----------------------------------------------------------------------------------
def fill_section(plan: Plan, out: Path, plt) -> dict:
    from ..furtex.fill import DEFAULT_FILL_RADIUS
    from .furtex import fill_comparison

    rows = []
    for x in fill_comparison(plan.fill_res, plan.fill_layers, plan.runs):
        err = x["err"][1:7]
        rows.append(dict(name=x["name"], radius=x["radius"], s=x["s"], mean=float(np.mean([e["mean"] for e in err])),
                         p95=float(np.mean([e["p95"] for e in err])), levels=[e["mean"] for e in err]))
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for x in rows:
        ax.plot(x["s"], x["mean"], "o" if x["radius"] else "s")
        ax.annotate(x["name"], (x["s"], x["mean"]), fontsize=7, xytext=(4, 2), textcoords="offset points")
    ax.set_xlabel("seconds")
    ax.set_ylabel("mip direction error, mean over levels 1-6 (deg)")
    _save(fig, out / "fill.png")
    ours = [x for x in rows if x["radius"]]
    pick = ours[knee([x["s"] for x in ours], [x["mean"] for x in ours], 2 * KNEE)]
    return dict(rows=rows, pick=pick, code_default=DEFAULT_FILL_RADIUS)


def synthesis_section(plan: Plan, out: Path, plt) -> dict:
    from ..furtex import HairParams, synthesize
    rows = []
    for layers in plan.synth_layers:
        for n in plan.synth_hairs:
            p = HairParams(hairs=n, shells=layers, resolution=256)
            t, _ = median_time(lambda: synthesize(p), max(1, plan.runs - 2))
            rows.append(dict(hairs=n, layers=layers, s=t))
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    slopes = {}
    for layers in plan.synth_layers:
        sel = [x for x in rows if x["layers"] == layers]
        slopes[layers] = loglog_slope([x["hairs"] for x in sel], [x["s"] for x in sel])
        ax.loglog([x["hairs"] for x in sel], [x["s"] for x in sel], "o-", label=f"{layers} layers (slope {_slope(slopes[layers])})")
    ax.set_xlabel("hairs per tile")
    ax.set_ylabel("seconds (256^2 tile, with fill)")
    ax.legend(fontsize=7)
    _save(fig, out / "synthesis.png")
    layer_slope = {n: loglog_slope(plan.synth_layers, [x["s"] for x in rows if x["hairs"] == n]) for n in plan.synth_hairs}
    return dict(rows=rows, hair_slope=slopes, layer_slope=layer_slope)


# -- geometry ----------------------------------------------------------------------------------


def geometry_section(plan: Plan, out: Path, plt, repeat: int) -> dict:
    from ..fixtures.shapes import torus_with_faces, write_obj
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in plan.geo_faces:
            path = Path(tmp) / f"torus_{n}.obj"
            write_obj(torus_with_faces(n), path)
            # each size in its own process, so one size's memory does not slow the next
            r = subprocess.run([sys.executable, "-m", "furpipe.bench.geometry", "--case", str(path), "--repeat",
                                str(repeat)], capture_output=True, text=True)
            if r.returncode:
                raise RuntimeError(f"geometry bench failed at {n} faces: {r.stderr[-2000:]}")
            rows.append(json.loads(r.stdout))
            path.unlink()
    faces = [x["faces"] for x in rows]
    slopes = {s: loglog_slope(faces, [x[s] for x in rows]) for s in (*STAGES, "total")}
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for s in (*STAGES, "total"):
        ax.loglog(faces, [max(x[s], 1e-5) for x in rows], "o-", label=f"{s} (slope {_slope(slopes[s])})")
    ax.set_xlabel("faces")
    ax.set_ylabel("seconds")
    ax.legend(fontsize=7)
    _save(fig, out / "geometry.png")
    return dict(rows=rows, slopes=slopes)


def furcoords_section(plan: Plan, out: Path, plt) -> dict:
    """Fur coordinates against whole-mesh xatlas (time, quality, seams) and the shared meshes'
    st against their fur coordinates (furpipe.bench.furcoords)."""
    from . import furcoords as fb
    sc = fb.scaling(plan.fur_levels, plan.fur_xatlas_levels)
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for meth, slope in sc["slopes"].items():
        sel = [x for x in sc["rows"] if x["method"] == meth]
        ax.loglog([x["faces"] for x in sel], [x["s"] for x in sel], "o-", label=f"{meth} (slope {_slope(slope)})")
    ax.set_xlabel("faces (organic blobs, no st)")
    ax.set_ylabel("seconds")
    ax.legend(fontsize=7)
    _save(fig, out / "furcoords.png")
    shared = fb.shared_meshes()
    return {"scaling": sc, "shared": shared, "tables": fb.tables(sc, [], shared, None)}


def xatlas_section(plan: Plan, out: Path, plt) -> dict:
    import xatlas

    from ..convert.clean import clean
    from ..convert.run import bundled_sample
    from ..ingest import load
    from ..convert.parameterize import st_quality
    from ..mesh.topology import bbox_diagonal, box_centre
    m, _ = clean(load(str(bundled_sample()))[0])
    c = box_centre(m.points)
    pos = ((m.points - c) / bbox_diagonal(m.points)).astype(np.float32)
    faces = m.faces.astype(np.uint32)
    inp, _, _ = st_quality(m)
    rows = []
    for cost, iters in plan.xatlas_grid:
        co = xatlas.ChartOptions()
        co.max_cost, co.max_iterations = float(cost), int(iters)

        def unwrap():
            a = xatlas.Atlas()
            a.add_mesh(pos, faces)
            a.generate(chart_options=co)
            return a
        t, atlas = median_time(unwrap, max(1, plan.runs - 2))
        vmap, idx, uvs = atlas.get_mesh(0)
        rep, _, _ = st_quality(m.with_(st=uvs.astype(np.float64), st_indices=idx.astype(np.int64)))
        rows.append(dict(max_cost=cost, iters=iters, s=t, charts=int(atlas.chart_count),
                         spread=rep.area_ratio_spread, angle=rep.angle_distortion_deg,
                         util=float(np.mean(atlas.utilization))))
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for iters in sorted({x["iters"] for x in rows}):
        sel = [x for x in rows if x["iters"] == iters]
        ax.plot([x["s"] for x in sel], [x["angle"] for x in sel], "o-", label=f"max_iterations {iters}")
        for x in sel:
            ax.annotate(f"cost {x['max_cost']:g}", (x["s"], x["angle"]), fontsize=6, xytext=(3, 2), textcoords="offset points")
    ax.set_xlabel("seconds (spot, 5.9k faces)")
    ax.set_ylabel("mean angle distortion (deg)")
    ax.legend(fontsize=7)
    _save(fig, out / "xatlas.png")
    return dict(rows=rows, faces=m.n_faces, input=inp)


# -- the report --------------------------------------------------------------------------------
def _f(x, d=3):
    return f"{x:.{d}f}"


def _slope(x) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.2f}"


def write_report(folder: Path, out: Path, quick: bool, plan: Plan, elapsed: float, info: dict, rs, ls, fs, ss, gs,
                 xs, cs) -> Path:
    """Write README.md into `folder`; `out` is where it will live (named in the regenerate line)."""
    from ..furtex import HairParams
    h, fx, lod = rs["head"], ls["fixed"], ls["lod"]
    speed = rs["strand_ms"] / h["ms"]
    lines = [
        "# furpipe: speed against error", "",
        f"**Headline.** At the default settings ({DEFAULT_SHELLS} shells, 256^2 tile, fins on, fill radius "
        f"{fs['code_default']}), shells and fins render spot in **{h['ms']:.0f} ms** per {plan.size[0]}x{plan.size[1]} frame "
        f"against {rs['strand_ms']:.0f} ms for the real strands they approximate ({rs['strands']:,} strands; their cost is "
        f"geometry: at 2x2 samples they still take {rs['strand_coarse_ms']:.0f} ms), "
        f"**{speed:.0f}x faster**, at an image error of **RMSE {_f(h['rmse'])}** (scene-linear) and **DSSIM "
        f"{_f(h['dssim'])}** against them (the reference's own noise: RMSE {_f(rs['noise'][0])}, DSSIM {_f(rs['noise'][1])}). "
        f"Level of detail over a camera path from close-up to far: **{lod['speedup']:.2f}x faster** than the fixed "
        f"{DEFAULT_SHELLS} shells, adding {100 * lod['drmse']:+.1f}% RMSE and {100 * lod['ddssim']:+.1f}% DSSIM against "
        f"the strands (stated bound: +{100 * LOD_RMSE_BOUND:.0f}% and +{100 * LOD_DSSIM_BOUND:.0f}%: "
        f"{'met' if lod['ok'] else 'NOT met'}).", "",
        f"Regenerate: `furpipe bench{' --quick' if quick else ''} -o {out}` (this run: {elapsed:.0f} s; "
        f"`--quick` runs fewer views and sizes). Machine: {info['machine']}. Renderer: {info['gl']}. "
        f"{info['versions']}. Times are draw times (to the finished frame, without reading it back), medians of "
        f"{plan.runs} runs after a warm-up ({strand_runs(plan)} for the strands), all in one process; "
        "no GPU: OpenGL is Mesa's llvmpipe, where a shell costs per triangle more than per pixel, so the "
        "ratios here are not a GPU's.", "",
        "## How error is measured", "",
        f"The reference is `furpipe.bench.strands`: the asset's own hairs (regenerated from the hair parameters its "
        f"root layer records) grown on the surface through fur:tiling and st, following each triangle's st gradients "
        f"and the smooth normal up to fur:length, drawn as camera-facing ribbons with the same Heidrich-Seidel lighting, "
        f"albedo at the root and density test, {SUPERSAMPLE}x{SUPERSAMPLE} samples per pixel. Ribbons thinner than "
        f"half a sample are widened and kept with probability width / drawn width (stochastic transparency), so "
        f"coverage is right in expectation; rendering one view at twice the sampling gives the reference's own noise "
        f"above. Error is the mean over the views of RMSE of scene-linear RGB over the same background, and DSSIM "
        f"((1 - SSIM) / 2, Gaussian window, on display luminance after the OCIO sRGB view). The hair model is the "
        f"'long' preset at {plan.hairs} hairs per tile so the strands stay tractable.", "",
        "## Render: shell count x fins x tile resolution", "",
        "Oblique correction (on unless the row says off): the shell texture holds each hair's cross-section, but a "
        "shell stands for a slab of fur; seen at an angle, the hair in that slab covers more than its cross-section "
        "and the shells stacked on one hair overlap. The shell shader scales the optical depth by the slab's "
        "projected hair area over the cross-section (from the hair's per-pixel direction, the view, the slab height "
        "and the hair radius), so coverage no longer depends on the shell count. The rows without it show what it "
        "fixes.", ""]
    lines += _table(["tile", "shells", "fins", "oblique", "ms/frame", "RMSE strands", "DSSIM strands", "RMSE 128-shell",
                     "DSSIM 128-shell"],
                    [[x["res"], x["shells"], "on" if x["fins"] else "off", "on" if x["oblique"] else "off",
                      _f(x["ms"], 1), _f(x["rmse"], 4), _f(x["dssim"], 4), _f(x["rmse128"], 4), _f(x["dssim128"], 4)]
                     for x in rs["rows"]])
    lines += ["", "![frame time against error](render.png)", "",
              "Pareto front of time against RMSE (cheapest first): " + ", ".join(
                  f"{x['shells']} shells / {x['res']}px / fins {'on' if x['fins'] else 'off'}" for x in rs["front"]) + ".", "",
              "Views: real strands `strands.png`; the default asset `default.png`.", "",
              "## Level of detail over a camera path", "",
              f"`--lod` picks each frame's shell count from the fur's projected length: one shell per "
              f"{info['lod'].lod_pixels_per_shell:g} pixels, at least {info['lod'].lod_min_shells}, at most the asset's "
              "fur:shellCount, raised to the next count that divides the texture's layers (so every shell is one layer "
              "and stands for an equal slab; lod.md measures counts that do not); "
              f"fins only where the fur is at least {info['lod'].lod_fin_pixels:g} px long on screen, and "
              "(always, LOD or not) only the fins whose edge is near the silhouette, selected on the CPU each frame with a "
              "margin for how far the view turns across a fin, so the image is the same as drawing them all. "
              f"Path: {len(ls['path'])} frames, camera distance x0.3 to x4 of the framing distance, spot's default asset.", ""]
    lines += _table(["camera step", "fur px", "shells (fixed)", "shells (LOD)", "level (LOD): faces",
                     "clusters kept (fixed)", "fins drawn (fixed, LOD)", "RMSE fixed", "RMSE LOD", "DSSIM fixed", "DSSIM LOD"],
                    [[i, f"{lod['px'][i]:.1f}", fx["drawn"][i], lod["drawn"][i],
                      f"{lod['levels'][i]}: {lod['faces'][i]:,}", "{} / {}".format(*fx["clusters"][i]),
                      f"{fx['fins'][i]}, {lod['fins'][i]}",
                      _f(fx["frame_rmse"][i], 4), _f(lod["frame_rmse"][i], 4),
                      _f(fx["frame_dssim"][i], 4), _f(lod["frame_dssim"][i], 4)] for i in range(len(ls["path"]))])
    lines += ["", f"Over the path: fixed {DEFAULT_SHELLS} shells {1000 * fx['s']:.0f} ms, LOD {1000 * lod['s']:.0f} ms: "
              f"**{lod['speedup']:.2f}x** (median of {plan.runs} ratios, fixed and LOD timed in pairs); mean RMSE to the strands {_f(fx['rmse'], 4)} -> {_f(lod['rmse'], 4)} "
              f"({100 * lod['drmse']:+.1f}%), DSSIM {_f(fx['dssim'], 4)} -> {_f(lod['dssim'], 4)} ({100 * lod['ddssim']:+.1f}%). "
              f"Bound: at most +{100 * LOD_RMSE_BOUND:.0f}% RMSE and +{100 * LOD_DSSIM_BOUND:.0f}% DSSIM: "
              f"{'met' if lod['ok'] else 'NOT met'}.", "", "![LOD over the path](lod.png)", "",
              "LOD settings swept, each timed in pairs against the fixed default like the row above (the product default "
              "is the fastest within the bound on this asset and on spot's default and short-preset assets at 512x512, "
              "whose denser fur needs more shells: `python -m furpipe.bench.lod`; the timing noise here is about 10%):", ""]
    lines += _table(["px per shell", "min shells", "fin px", "speed-up", "RMSE added", "DSSIM added", "within bound"],
                    [[f"{x['pps']:g}", x["min"], f"{x['finpx']:g}", f"{x['speedup']:.2f}x", f"{100 * x['drmse']:+.1f}%",
                      f"{100 * x['ddssim']:+.1f}%", "yes" if x["ok"] else "no"] for x in ls["grid"]])
    b = ls["best"]
    lines += ["", ("Fastest within the bound: " + (f"{b['pps']:g} px per shell, at least {b['min']} shells, fins from "
                                                   f"{b['finpx']:g} px ({b['speedup']:.2f}x)." if b else "none."))]
    lines += ["", "## Hole filling: furpipe against OIIO push-pull", "",
              f"{plan.fill_res}^2 x {plan.fill_layers} layers, 20k curly slanted hairs. Error: the angle between each mip "
              "texel's hair direction (box mips of the filled layers) and the opacity-weighted mean direction of the covered "
              "level-0 pixels under it, mean over mip levels 1-6 (what a minified shell shows).", ""]
    lines += _table(["fill", "seconds", "mean error deg", "p95 error deg", "per level (L1..L6) deg"],
                    [[x["name"], _f(x["s"], 2), _f(x["mean"], 2), _f(x["p95"], 2), " / ".join(f"{v:.1f}" for v in x["levels"])]
                     for x in fs["rows"]])
    lines += ["", "![fill time against mip error](fill.png)", "",
              "## Geometry: each stage's time against face count", "",
              "Tori with valid st (so parameterize measures and keeps st; their st is not even enough for the fur, so "
              "the fur coordinates are made too; xatlas is timed in its own sections), each size in its own process, "
              "medians of runs.", ""]
    lines += _table(["faces", *STAGES, "total", "peak MB"],
                    [[x["faces"], *(_f(x[s]) for s in STAGES), _f(x["total"]), f"{x['peak_mb']:.0f}"] for x in gs["rows"]])
    ratio = ""
    if len(gs["rows"]) > 2 and gs["rows"][-1]["faces"] >= 9 * gs["rows"][-3]["faces"]:
        a, b = gs["rows"][-3], gs["rows"][-1]
        ratio = f" Whole pipeline, {b['faces']:,} against {a['faces']:,} faces: {b['total'] / a['total']:.1f}x the time."
    lines += ["", "Fitted log-log slopes (1 = linear): " + ", ".join(f"{s} {_slope(gs['slopes'][s])}" for s in (*STAGES, "total"))
              + "." + ratio,
              "", "![geometry stages, log-log](geometry.png)", "",
              "## xatlas options: time against distortion", "",
              f"spot ({xs['faces']:,} faces) unwrapped with xatlas ChartOptions varied (furpipe uses xatlas's defaults: "
              "max_cost 2, max_iterations 1). Distortion as furpipe's UV report measures it: mean |3D angle - st angle| "
              "(hair directions bend by this) and the p95/p5 spread of st area over 3D area (fur density varies by this). "
              f"spot's own st, for scale: {xs['input'].angle_distortion_deg:.2f} deg, spread {xs['input'].area_ratio_spread:.2f}.", ""]
    lines += _table(["max_cost", "max_iterations", "seconds", "charts", "angle deg", "area spread", "utilization"],
                    [[f"{x['max_cost']:g}", x["iters"], _f(x["s"], 3), x["charts"], _f(x["angle"], 2), _f(x["spread"], 2),
                      _f(x["util"], 2)] for x in xs["rows"]])
    lines += ["", "![xatlas time against distortion](xatlas.png)", "",
              "## Fur coordinates: time and evenness against whole-mesh xatlas", "",
              "The fur's own coordinates (primvars:fur:st, `furpipe.convert.furcoords`): charts grown over the face graph and "
              "flattened by LSCM in bounded sparse solves, scaled to stage units, never packed. Density is coordinate "
              "area over surface area; 'off 2x' is the share of the surface whose density is off the area-weighted mean "
              "by more than 2x. `python -m furpipe.bench.furcoords --convert` adds the chart-size sweep and whole "
              "converts at scale (docs/benchmarks/furcoords.md).", ""]
    lines += cs["tables"]
    lines += ["![fur coordinates against xatlas, log-log](furcoords.png)", "",
              "## Synthesis: time against hair count and layers", "",
              "Default hair model at a 256^2 tile, shells and fin texture, with hole filling.", ""]
    lines += _table(["hairs", "layers", "seconds"], [[x["hairs"], x["layers"], _f(x["s"], 3)] for x in ss["rows"]])
    lines += ["", "Log-log slope against hairs: " + ", ".join(f"{k} layers {_slope(v)}" for k, v in ss["hair_slope"].items())
              + "; against layers: " + ", ".join(f"{k} hairs {_slope(v)}" for k, v in ss["layer_slope"].items()) + ".",
              "", "![synthesis time](synthesis.png)", ""]
    lines += ["## Defaults, chosen from these curves", ""] + defaults_lines(rs, fs, HairParams()) + [lod_default_line(ls, info["lod"]), ""]
    (folder / "README.md").write_text("\n".join(lines) + "\n")
    return folder / "README.md"


def lod_default_line(ls, o) -> str:
    lod, b = ls["lod"], ls["best"]
    mine = f"{o.lod_pixels_per_shell:g} px per shell, at least {o.lod_min_shells} shells, fins from {o.lod_fin_pixels:g} px"
    line = (f"- LOD: the code's default ({mine}) is {lod['speedup']:.2f}x faster than the fixed {DEFAULT_SHELLS} shells "
            f"over the path, {'within' if lod['ok'] else 'OUTSIDE'} the stated bound")
    if b is None:
        return line + "; no swept setting met the bound in this run."
    return line + (f"; the fastest swept setting within the bound: {b['pps']:g} px per shell, at least {b['min']} "
                   f"shells, fins from {b['finpx']:g} px ({b['speedup']:.2f}x).")


def defaults_lines(rs, fs, hp) -> list[str]:
    """The defaults each curve picks (the cheapest within KNEE of the best), beside the code's."""
    sel = [x for x in rs["rows"] if x["res"] == 256 and x["fins"] and x["oblique"]]
    err = [max(x["rmse"] / min(y["rmse"] for y in sel), x["dssim"] / min(y["dssim"] for y in sel)) for x in sel]
    n = sel[knee([x["ms"] for x in sel], err)]
    out = [f"- Shell count: {n['shells']} (the cheapest whose RMSE and DSSIM to the strands are both within "
           f"{100 * KNEE:.0f}% of the best count's, at 256^2 with fins). The code's default: {hp.shells}"
           + (", the same." if n["shells"] == hp.shells else "; the curve disagrees: see the render table.")]
    at = [x for x in rs["rows"] if x["shells"] == hp.shells and x["fins"] and x["oblique"]]
    if len({x["res"] for x in at}) > 1:
        e = [max(x["rmse"] / min(y["rmse"] for y in at), x["dssim"] / min(y["dssim"] for y in at)) for x in at]
        t = at[knee([x["res"] ** 2 for x in at], e)]
        out.append(f"- Tile resolution: {t['res']} (the smallest, by texture memory, within {100 * KNEE:.0f}% of the best "
                   f"resolution's error at {hp.shells} shells). The code's default: {hp.resolution}"
                   + (", the same." if t["res"] == hp.resolution else "; the curve disagrees: see the render table."))
    else:
        out.append("- Tile resolution: one resolution measured in this run (--quick); the full run compares 128, 256, 512.")
    p = fs["pick"]
    out.append(f"- Fill radius: {p['radius']} (the fastest within {200 * KNEE:.0f}% of the least mip direction error of "
               f"furpipe's radii). The code's default: {fs['code_default']}"
               + (", the same." if p["radius"] == fs["code_default"] else "; the curve disagrees: see the fill table."))
    return out


def run(out: Path, quick: bool, plan: Plan | None = None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import OpenImageIO as oiio
    import PyOpenColorIO as OCIO
    import xatlas
    from pxr import Usd

    from ..fsutil import staged_dir
    from ..preview.gl import RenderOptions
    from ..preview.render import headless_context

    plan = plan or (QUICK if quick else FULL)
    t0 = time.perf_counter()
    ctx = headless_context()
    info = dict(machine=f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}",
                gl=ctx.info["GL_RENDERER"], lod=RenderOptions(),
                versions=f"Python {platform.python_version()}, numpy {np.__version__}, usd-core "
                         f"{'.'.join(map(str, Usd.GetVersion()))}, OIIO {oiio.__version__}, OCIO {OCIO.__version__}, "
                         f"xatlas {getattr(xatlas, '__version__', '?')}")
    with staged_dir(Path(out)) as stage, tempfile.TemporaryDirectory() as tmp:
        rs = render_section(ctx, Path(tmp), plan, stage, plt)
        ls = lod_section(rs, plan, stage, plt)
        for k in ("r128", "default"):
            rs[k].release()
        fs = fill_section(plan, stage, plt)
        ss = synthesis_section(plan, stage, plt)
        gs = geometry_section(plan, stage, plt, 3 if plan is FULL else 1)
        xs = xatlas_section(plan, stage, plt)
        cs = furcoords_section(plan, stage, plt)
        write_report(stage, Path(out), quick, plan, time.perf_counter() - t0, info, rs, ls, fs, ss, gs, xs, cs)
    ctx.release()
    return Path(out) / "README.md"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("-o", "--output", default="docs/benchmarks")
    a = ap.parse_args(argv)
    print(run(Path(a.output), a.quick).read_text())


if __name__ == "__main__":
    main()
