"""`furpipe bench`: speed against error, measured against real strands, in one report.

    furpipe bench [--quick] [-o docs/benchmarks]

Renders spot (the bundled sample) with shells and fins at several shell counts, tile
resolutions and with fins on or off; compares each against the real-strand reference of the same
views (furpipe.preview.strands) and against a 128-shell render; plots frame time against error
with the Pareto front; and follows a camera path from close-up to far with level of detail
against the fixed shell count. All numbers come from one process and session: medians of runs.
"""
from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

BG = (0.045, 0.05, 0.06)


def _median_time(fn, runs: int):
    ts, out = [], None
    for _ in range(runs + 1):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts[1:])), out


def _asset(tmp: Path, name: str, res: int, shells: int, hairs: int):
    from furpipe.convert import ConvertOptions, bundled_sample, convert
    rep = convert(bundled_sample(), tmp, ConvertOptions(name=name, preset="long",
                                                        overrides={"resolution": res, "shells": shells, "hairs": hairs}))
    return rep.asset


def run(out: Path, quick: bool) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from furpipe.bench.metrics import dssim, rmse_linear
    from furpipe.preview.gl import RenderOptions
    from furpipe.preview.render import Renderer, display_transform, headless_context, write_png
    from furpipe.preview.strands import StrandRenderer

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    size = (192, 192) if quick else (320, 320)
    runs = 2 if quick else 3
    azimuths = (150.0,) if quick else (150.0, 60.0, 270.0)
    resolutions = (256,) if quick else (128, 256, 512)
    counts = (4, 8, 16, 32, 64)
    hairs = 1500
    ctx = headless_context()
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ref_asset = _asset(tmp, "spot_ref", 256, 128, hairs)
        r128 = Renderer(ref_asset, ctx=ctx)
        cams = [r128.default_camera(azimuth=a).dolly(0.75) for a in azimuths]
        sr = StrandRenderer(r128)
        strand_time, strands = _median_time(lambda: [sr.render(c, size, 2, BG) for c in cams], 1)
        strand_disp = [display_transform(s) for s in strands]
        ref128 = [r128.render(c, size, RenderOptions(shells=128)) for c in cams]
        ref128_disp = [display_transform(x) for x in ref128]
        write_png(out / "strands.png", np.concatenate(strand_disp, axis=1))
        rows = []
        for res in resolutions:
            asset = ref_asset if res == 256 else _asset(tmp, f"spot_{res}", res, 64, hairs)
            r = r128 if res == 256 else Renderer(asset, ctx=ctx)
            for n in counts:
                for fins in (True, False):
                    opts = RenderOptions(shells=n, fins=fins)
                    t, imgs = _median_time(lambda: [r.render(c, size, opts) for c in cams], runs)
                    disp = [display_transform(x) for x in imgs]
                    rows.append(dict(res=res, shells=n, fins=fins, ms=1000 * t / len(cams),
                                     rmse=float(np.mean([rmse_linear(a, b) for a, b in zip(imgs, strands)])),
                                     dssim=float(np.mean([dssim(a, b) for a, b in zip(disp, strand_disp)])),
                                     rmse128=float(np.mean([rmse_linear(a, b) for a, b in zip(imgs, ref128)])),
                                     dssim128=float(np.mean([dssim(a, b) for a, b in zip(disp, ref128_disp)]))))
                    if res == 256 and n == 16 and fins:
                        write_png(out / "shells16.png", np.concatenate(disp, axis=1))
        # level of detail over a camera path, close-up to far
        path = [r128.default_camera(azimuth=150.0).dolly(d) for d in np.geomspace(0.35, 4.0, 5 if quick else 8)]
        fixed = RenderOptions(shells=16)
        lod = RenderOptions(lod=True, lod_pixels_per_shell=2.0)
        t_fixed, f_imgs = _median_time(lambda: [r128.render(c, size, fixed) for c in path], runs)
        t_lod, l_imgs = _median_time(lambda: [r128.render(c, size, lod) for c in path], runs)
        drawn = []
        for c in path:
            r128.render(c, size, lod)
            drawn.append(next(iter(r128.last_drawn.values())))
        lod_err = [rmse_linear(a, b) for a, b in zip(l_imgs, f_imgs)]
    elapsed = time.perf_counter() - t_start

    # Pareto front of frame time against RMSE to the strands
    pts = sorted(rows, key=lambda x: x["ms"])
    front, best = [], np.inf
    for p in pts:
        if p["rmse"] < best:
            front.append(p)
            best = p["rmse"]
    fig, ax = plt.subplots(figsize=(6, 4))
    for res in resolutions:
        for fins, mk in ((True, "o"), (False, "x")):
            sel = [p for p in rows if p["res"] == res and p["fins"] == fins]
            ax.plot([p["ms"] for p in sel], [p["rmse"] for p in sel], mk + "-", label=f"{res}px, fins {'on' if fins else 'off'}")
    ax.plot([p["ms"] for p in front], [p["rmse"] for p in front], "k--", lw=1, label="Pareto front")
    ax.set_xlabel("ms per frame (llvmpipe)" if "llvmpipe" in ctx.info["GL_RENDERER"] else "ms per frame")
    ax.set_ylabel("RMSE to real strands (linear)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "pareto.png", dpi=110)
    plt.close(fig)

    default = next(p for p in rows if p["res"] == 256 and p["shells"] == 16 and p["fins"])
    lines = ["# furpipe: speed against error", "",
             f"**Headline:** shells and fins at the default settings (16 shells, 256^2 tile, fins on) render spot "
             f"in {default['ms']:.0f} ms per {size[0]}x{size[1]} frame against {1000 * strand_time / len(cams):.0f} ms "
             f"for the real-strand reference of the same hairs ({sr.count:,} strands), a speed-up of "
             f"{strand_time / len(cams) * 1000 / default['ms']:.1f}x, at an image error of RMSE {default['rmse']:.3f} "
             f"(linear light) and DSSIM {default['dssim']:.3f} against the strands.", "",
             f"Regenerate with `furpipe bench{' --quick' if quick else ''} -o {out}` (this run: {elapsed:.0f} s). "
             f"Machine: {platform.machine()}, {os.cpu_count()} cores, renderer {ctx.info['GL_RENDERER']}, "
             f"Python {platform.python_version()}, numpy {np.__version__}. Medians of {runs} runs, one process.", "",
             "## Render: shell count x fins x tile resolution", "",
             "Error is the mean over the views of RMSE (scene-linear RGB, over the same background) and DSSIM "
             "((1 - SSIM) / 2 on display luminance) against the real strands, and against a 128-shell render.", "",
             "| tile | shells | fins | ms/frame | RMSE strands | DSSIM strands | RMSE 128-shell | DSSIM 128-shell |",
             "|---|---|---|---|---|---|---|---|"]
    for p in rows:
        lines.append(f"| {p['res']} | {p['shells']} | {'on' if p['fins'] else 'off'} | {p['ms']:.1f} | {p['rmse']:.4f} | "
                     f"{p['dssim']:.4f} | {p['rmse128']:.4f} | {p['dssim128']:.4f} |")
    lines += ["", "![frame time against error](pareto.png)", "",
              "Pareto front (fastest first): " + ", ".join(f"{p['shells']} shells/{p['res']}px/fins {'on' if p['fins'] else 'off'}"
                                                         for p in front), "",
              "Views: real strands `strands.png`, 16 shells with fins `shells16.png`.", "",
              "## Level of detail over a camera path", "",
              "The LOD renderer picks the shell count from the fur's projected length (2 pixels per shell, at least 2, at "
              "most the texture's layers). Error added is RMSE between the LOD frame and the fixed 16-shell frame.", "",
              "| camera step | shells drawn | RMSE added |", "|---|---|---|"]
    for i, (n, e) in enumerate(zip(drawn, lod_err)):
        lines.append(f"| {i} | {n} | {e:.4f} |")
    lines += ["", f"Over the path: fixed 16 shells {1000 * t_fixed:.0f} ms, LOD {1000 * t_lod:.0f} ms "
              f"({t_fixed / t_lod:.2f}x), mean RMSE added {np.mean(lod_err):.4f}.", ""]
    (out / "README.md").write_text("\n".join(lines) + "\n")
    ctx.release()
    return out / "README.md"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("-o", "--output", default="docs/benchmarks")
    a = ap.parse_args(argv)
    print(run(Path(a.output), a.quick).read_text())


if __name__ == "__main__":
    main()
