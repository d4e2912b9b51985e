"""Render benchmark: frame time on this machine's OpenGL, and fur length as a uniform against
re-extruding shells on the CPU.

    python -m furpipe.bench.render [--asset DIR] [--frames N] [--size WxH]

Without --asset, spot (the bundled sample, preset 'long') is converted first. Times are medians
of --frames frames after two warm-up frames, in this process.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np


def _median_frame(r, cam, size, opts, frames, per_frame=None):
    ts = []
    for i in range(frames + 2):
        if per_frame:
            per_frame(i)
        t0 = time.perf_counter()
        r.render(cam, size, opts)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts[2:]))


def main(argv=None) -> None:
    from furpipe.convert.run import ConvertOptions, bundled_sample, convert
    from furpipe.preview.gl import RenderOptions
    from furpipe.preview.render import Renderer

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--asset")
    ap.add_argument("--frames", type=int, default=7)
    ap.add_argument("--size", default="512x512")
    a = ap.parse_args(argv)
    size = tuple(int(x) for x in a.size.split("x"))
    with tempfile.TemporaryDirectory() as tmp:
        asset = a.asset
        if asset is None:
            rep = convert(bundled_sample(), tmp, ConvertOptions(name="spot", preset="long",
                                                                set={"shells": 32}))
            asset = rep.asset
        r = Renderer(asset)
        cam = r.default_camera(azimuth=150.0)
        print(f"## Frame time, {size[0]}x{size[1]}, {Path(asset).name}, renderer {r.ctx.info['GL_RENDERER']}\n")
        print("| shells | fins | ms / frame |\n|---|---|---|")
        for n in (8, 16, 32):
            for fins in (True, False):
                ms = 1000 * _median_frame(r, cam, size, RenderOptions(shells=n, fins=fins), a.frames)
                print(f"| {n} | {'on' if fins else 'off'} | {ms:.1f} |")
        skin = 1000 * _median_frame(r, cam, size, RenderOptions(fur=False), a.frames)
        print(f"| 0 (skin only) | - | {skin:.1f} |")

        # fur length changing every frame: a uniform, against CPU extrusion + upload of every shell
        prim = next(iter(r.index.prims.values()))
        n = 16
        base = prim.params.length
        lengths = base * (1 + 0.5 * np.sin(np.arange(a.frames + 2)))
        opts = RenderOptions(shells=n)
        holder = {}

        def uniform(i):
            holder["opts"] = opts.__class__(shells=n, fur_length=float(lengths[i]))

        def cpu(i):
            # what a renderer without vertex-shader extrusion must do: every shell's vertices
            # moved on the CPU and sent to the GPU again
            pos = prim.points[prim.vert_point]
            nrm = prim.normals[prim.vert_point]
            h = (np.arange(1, n + 1) / n)[:, None, None] * lengths[i]
            shells = (pos[None] + nrm[None] * h).astype(np.float32)
            buf = prim.buf.get("cpu_shells")
            if buf is None or buf.size != shells.nbytes:
                prim.buf["cpu_shells"] = r.ctx.buffer(shells.tobytes())
            else:
                buf.write(shells.tobytes())
            holder["opts"] = opts.__class__(shells=n, fur_length=float(lengths[i]))

        def timed(per_frame):
            ts = []
            for i in range(a.frames + 2):
                t0 = time.perf_counter()
                per_frame(i)
                r.render(cam, size, holder["opts"])
                ts.append(time.perf_counter() - t0)
            return float(np.median(ts[2:]))
        tu, tc = timed(uniform), timed(cpu)
        cpu_only = []
        for i in range(a.frames + 2):
            t0 = time.perf_counter()
            cpu(i)
            r.ctx.finish()
            cpu_only.append(time.perf_counter() - t0)
        cpu_only = float(np.median(cpu_only[2:]))
        verts = len(prim.vert_point)
        print(f"\n## Fur length animated every frame ({n} shells, {verts} vertices per shell)\n")
        print("| method | ms / frame |\n|---|---|")
        print(f"| vertex-shader extrusion (fur:length is a uniform) | {1000 * tu:.1f} |")
        print(f"| CPU re-extrusion of {n} shells + upload ({n * verts * 12 / 2**20:.1f} MiB/frame) | {1000 * tc:.1f} |")
        print(f"| ratio CPU / uniform | {tc / tu:.2f}x |")
        print(f"| the CPU path's extrusion + upload alone | {1000 * cpu_only:.1f} |")
        print("\nThe CPU path draws the same instanced shells after its upload, so the ratio isolates what"
              " extrusion on the CPU adds per frame.")
        r.release()

        # animation against the static frame: wind (uniforms only), and a skinned Fox (points per frame)
        from pxr import Gf

        from furpipe import furapi as fa
        r = Renderer(asset)
        cam = r.default_camera(azimuth=150.0)
        static = _median_frame(r, cam, size, RenderOptions(), a.frames)
        from ..asset import fur_prims
        mesh = fur_prims(r.stage)[0]
        mesh.GetAttribute(fa.WIND).Set(Gf.Vec3f(0.6, 0.0, 0.3))
        mesh.GetAttribute(fa.WIND_GUSTINESS).Set(0.8)
        windy = _median_frame(r, cam, size, RenderOptions(), a.frames)
        r.release()
        rows = [("static (spot)", static, 1.0), ("wind and gusts (spot, uniforms only)", windy, windy / static)]
        fox = Path(__file__).resolve().parents[2].parent / "shared" / "meshes" / "Fox.glb"
        if fox.is_file():
            rep = convert(fox, tmp, ConvertOptions(preset="long"))
            r = Renderer(rep.asset)
            cam = r.default_camera(azimuth=60.0)
            start, end, _ = r.scene.time_range()
            fstatic = _median_frame(r, cam, size, RenderOptions(), a.frames)
            tcs = np.linspace(start, end, a.frames + 2)
            fanim = _median_frame(r, cam, size, RenderOptions(), a.frames, per_frame=lambda i: r.set_time(tcs[i]))
            r.release()
            rows += [("static (Fox, frame 0)", fstatic, 1.0),
                     ("skinned Fox playing (points, normals, tangents, fins re-uploaded per frame)", fanim, fanim / fstatic)]
        print(f"\n## Animation: per-frame cost against the static frame ({size[0]}x{size[1]})\n")
        print("| case | ms / frame | ratio to its static frame |\n|---|---|---|")
        for label, t, ratio in rows:
            print(f"| {label} | {1000 * t:.1f} | {ratio:.2f}x |")


if __name__ == "__main__":
    main()
