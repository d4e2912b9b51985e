"""The fallback for viewers without FurAPI, measured in a real one: Blender's USD importer and
Cycles (bench/blender_render.py, run by a Python that has bpy; bpy pins its own numpy and USD,
so it gets its own environment, never furpipe's).

For N fallback shells from 0 to 16 on spot's default asset, the table gives:
- the silhouette's growth over the skin alone in a 256x256 Cycles render;
- the asset's size against the asset without the fallback;
- the render's time.
furpipe's own preview of the same asset gives its growth for comparison, in its own framing.

    python -m furpipe.bench.fallback --blender-python /path/to/venv-with-bpy/bin/python
"""
from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time
from pathlib import Path

RENDER = Path(__file__).with_name("blender_render.py")
COUNTS = (0, 2, 4, 8, 16)


def _size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def blender_coverage(python: str, asset: Path, out: Path, size: int = 256) -> tuple[float, float]:
    """(coverage, seconds) of a Cycles render of the asset."""
    t0 = time.perf_counter()
    r = subprocess.run([python, str(RENDER), str(asset), str(out), str(size)], capture_output=True, text=True,
                       timeout=600)
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("{")]
    if r.returncode or not line:
        raise RuntimeError(f"Blender render failed: {(r.stderr or r.stdout)[-500:]}")
    return json.loads(line[-1])["coverage"], time.perf_counter() - t0


def preview_growth(asset: Path, size: int = 256) -> float:
    """furpipe preview's silhouette growth over the skin alone, at its default view."""
    from ..preview.gl import RenderOptions
    from ..preview.render import Renderer, headless_context
    from .metrics import silhouette_growth
    ctx = headless_context()
    try:
        r = Renderer(asset, ctx=ctx)
        cam = r.default_camera()
        full, skin = (r.render(cam, (size, size), RenderOptions(fur=f)) for f in (True, False))
        r.release()
    finally:
        ctx.release()
    return silhouette_growth(full, skin)


def measure(python: str, counts=COUNTS) -> list[dict]:
    from ..convert.run import ConvertOptions, bundled_sample, convert
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for n in counts:
            rep = convert(bundled_sample(), tmp / f"n{n}", ConvertOptions(name="spot", fallback_shells=n))
            cov, sec = blender_coverage(python, rep.root_layer, tmp / f"n{n}.png")
            rows.append({"shells": n, "coverage": cov, "seconds": sec, "bytes": _size(rep.asset),
                         "preview_growth": preview_growth(rep.asset) if n == 0 else None})
    skin, base = rows[0]["coverage"], rows[0]["bytes"]
    for r in rows:
        r["growth"] = r["coverage"] / max(skin, 1e-12) - 1
        r["size_ratio"] = r["bytes"] / base
    return rows


def table(rows: list[dict]) -> list[str]:
    out = ["| fallback shells | silhouette growth over the skin (Cycles, 256x256) | asset size vs none | "
           "Blender import + render (s) |", "|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['shells']} | {r['growth']:+.3f} | {r['size_ratio']:.2f}x | {r['seconds']:.1f} |")
    pg = rows[0].get("preview_growth")
    if pg is not None:
        out.append("")
        out.append(f"furpipe's own preview of the same asset, at its default view and 256x256: {pg:+.3f}.")
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--blender-python", required=True, help="a Python interpreter that can import bpy")
    ap.add_argument("--shells", type=int, nargs="*", default=list(COUNTS))
    a = ap.parse_args(argv)
    print("\n".join(table(measure(a.blender_python, [0, *[n for n in a.shells if n]]))))


if __name__ == "__main__":
    main()
