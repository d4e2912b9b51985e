"""Frame cost against the fill floor: the same draws, blending and depth test with fragment
programs that return a constant at once, so what remains is the shading's own cost.

    python -m furpipe.bench.fillfloor [--size N] [--runs N]

The floor programs are built here from the shipped ones (their fragment `main` returns a
constant first), so they take the same inputs through the same vertex stage. Times are draw
times (to the finished frame), medians of alternating runs (real, floor, real, ...) so the
machine's drift cancels; the ratio is per view. Where the time goes: the skin alone, shells
alone, fins alone; and the whole frame without the oblique correction (an option), without
colour sourcing (the albedo fetched at the fragment's own st) and without specular (programs
built here from the shipped ones, like the floor's).
"""
from __future__ import annotations

import argparse
import re
import tempfile
import time
from pathlib import Path

import numpy as np

VIEWS = (150.0, 60.0, 270.0)


def floor_sources() -> dict:
    """{program: (vertex, fragment)}: the shipped programs with a fragment main that returns a
    constant before it does anything (shell and fin; the skin stays real)."""
    from ..preview.programs import program_sources
    out = {}
    for name in ("shell", "fin"):
        vs, fs = program_sources(f"{name}.glsl")
        fs = re.sub(r"(#elif defined FRAGMENT_SHADER.*?void main\(\) \{)", r"\1\n    f_color = vec4(0.2, 0.15, 0.1, 0.5); return;",
                    fs, count=1, flags=re.S)
        out[name] = (vs, fs)
    return out


# Cost-share variants: (program, pattern, replacement) applied to the shipped sources.
ABLATIONS = {
    "no colour sourcing": (("shell", r"v_st \+ mat2\(v_jac\.xy, v_jac\.zw\) \* \(b\.xy / max\(u_tiling, 1e-6\)\)", "v_st"),
                           ("fin", r"v_albedo_st \+ b\.x \* v_dudv", "v_albedo_st")),
    "no specular": (("shell", r"vec3 spec = 0\.08 \*[^;]*;", "vec3 spec = vec3(0.0);"),
                    ("fin", r"vec3 spec = 0\.08 \*[^;]*;", "vec3 spec = vec3(0.0);")),
    # the fetch-free bound: every texture read a constant, all other shading kept (no fragment
    # is discarded, so it blends more than the real frame does)
    "no texture fetches": tuple((prog, rf"vec4 {v} = [^;]*texture\({tex}[^;]*;", f"vec4 {v} = {c};")
                                for prog, tex_a, tex_b in (("shell", "u_shell_a", "u_shell_b"), ("fin", "u_fin_a", "u_fin_b"))
                                for v, tex, c in (("a", tex_a, "vec4(0.0, 0.0, 1.0, 0.5)"), ("b", tex_b, "vec4(0.0)"),
                                                  ("alb", "u_albedo", "vec4(0.4, 0.3, 0.2, 1.0)"))),
}


def ablated_sources(name: str) -> dict:
    """{program: (vertex, fragment)} with one ABLATIONS entry applied (each pattern must match)."""
    from ..preview.programs import program_sources
    out = {}
    for prog, pattern, repl in ABLATIONS[name]:
        vs, fs = out.get(prog) or program_sources(f"{prog}.glsl")
        fs, n = re.subn(pattern, repl, fs)
        if n == 0:
            raise ValueError(f"ablation {name!r}: {pattern!r} not found in {prog}.glsl")
        out[prog] = (vs, fs)
    return out


def _time(r, cam, size, opts) -> float:
    t0 = time.perf_counter()
    r.draw(cam, size, opts)
    return time.perf_counter() - t0


def measure(assets: dict, size: int = 512, runs: int = 7) -> list[dict]:
    from dataclasses import replace

    from ..preview.gl import RenderOptions
    from ..preview.render import Renderer, headless_context
    rows = []
    ctx = headless_context()
    floor_src = floor_sources()
    for label, asset in assets.items():
        real, floor = Renderer(asset, ctx=ctx), Renderer(asset, ctx=ctx, sources=floor_src)
        ablated = {k: Renderer(asset, ctx=ctx, sources=ablated_sources(k)) for k in ABLATIONS}
        opts = RenderOptions()
        for az in VIEWS:
            cam = real.default_camera(azimuth=az, elevation=20.0)
            variants = {"real": (real, opts), "floor": (floor, opts), "skin": (real, replace(opts, fur=False)),
                        "no fins": (real, replace(opts, fins=False)),
                        "no oblique": (real, replace(opts, oblique=False)),
                        **{k: (r, opts) for k, r in ablated.items()}}
            for r, o in variants.values():          # warm-up: programs compile, buffers settle
                _time(r, cam, (size, size), o)
            ts = {k: [] for k in variants}
            for _ in range(runs):
                for k, (r, o) in variants.items():
                    ts[k].append(_time(r, cam, (size, size), o))
            med = {k: float(np.median(v)) for k, v in ts.items()}
            ratio = float(np.median(np.array(ts["real"]) / np.array(ts["floor"])))
            nofetch = float(np.median(np.array(ts["no texture fetches"]) / np.array(ts["floor"])))
            rows.append({"asset": label, "azimuth": az, **{f"{k}_ms": 1000 * v for k, v in med.items()}, "ratio": ratio,
                         "nofetch_ratio": nofetch})
        for r in (real, floor, *ablated.values()):
            r.release()
    ctx.release()
    return rows


def table(rows) -> list[str]:
    out = ["| asset | view | frame ms | floor ms | frame / floor | skin ms | shells only ms (no fins) | fins ms | "
           "no oblique correction ms | no colour sourcing ms | no specular ms | no texture fetches ms | "
           "no fetches / floor |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for x in rows:
        out.append(f"| {x['asset']} | {x['azimuth']:g} | {x['real_ms']:.1f} | {x['floor_ms']:.1f} | {x['ratio']:.2f}x | "
                   f"{x['skin_ms']:.1f} | {x['no fins_ms']:.1f} | {x['real_ms'] - x['no fins_ms']:.1f} | "
                   f"{x['no oblique_ms']:.1f} | {x['no colour sourcing_ms']:.1f} | {x['no specular_ms']:.1f} | "
                   f"{x['no texture fetches_ms']:.1f} | {x['nofetch_ratio']:.2f}x |")
    for a in dict.fromkeys(x["asset"] for x in rows):
        r = [x["ratio"] for x in rows if x["asset"] == a]
        nf = [x["nofetch_ratio"] for x in rows if x["asset"] == a]
        target = "issue 20's target <= 2x" + ("; issue 30's <= 2.5x" if a == "bunny" else "")
        out.append(f"\n{a}: frame / fill floor, median over views {np.median(r):.2f}x ({target}); "
                   f"with no texture fetches at all {np.median(nf):.2f}x")
    return out


def default_assets(tmp: Path) -> dict:
    from ..convert.run import ConvertOptions, bundled_sample, convert
    out = {"spot": convert(bundled_sample(), tmp, ConvertOptions(name="spot")).asset}
    bunny = Path(__file__).resolve().parents[2].parent / "shared" / "meshes" / "bunny.obj"
    if bunny.is_file():
        out["bunny"] = convert(bunny, tmp, ConvertOptions(name="bunny")).asset
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--runs", type=int, default=7)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        print("\n".join(table(measure(default_assets(Path(tmp)), a.size, a.runs))))


if __name__ == "__main__":
    main()
