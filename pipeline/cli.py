"""The `furpipe` command line."""
from __future__ import annotations

import json
import os
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import List, Optional

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from .encode import json_text, terminal
from .errors import InputError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="furpipe: studio meshes into fur-ready USD assets for shell-and-fin fur.")
out = Console()
err = Console(stderr=True)


@app.callback()
def _root() -> None:
    """furpipe: studio meshes into fur-ready USD assets for shell-and-fin fur."""
    from .alloc import tune_allocator
    tune_allocator()          # every command is one run over big arrays (furpipe.alloc)


def fail(e: BaseException) -> None:
    """One clear line, the right exit code, no traceback (FURPIPE_DEBUG=1 shows it)."""
    if os.environ.get("FURPIPE_DEBUG"):
        raise e
    if isinstance(e, (InputError, OSError)):   # OSError: the user's disk, folder or permissions
        err.print(f"[bold red]furpipe: error:[/] {terminal(str(e))}", highlight=False, soft_wrap=True)
        raise typer.Exit(2)
    err.print(f"[bold red]furpipe: internal error:[/] {type(e).__name__}: {terminal(str(e))}", highlight=False,
              soft_wrap=True)
    raise typer.Exit(1)


def _density_table(d: dict) -> Table:
    """Hair density of the mesh's st against the fur coordinates convert makes."""
    t = Table(title="hair density (coordinate area / surface area)", title_justify="left")
    for c in ("coordinates", "p95/p5", "area off the mean > 2x", "angle distortion", "charts", "seams"):
        t.add_column(c)
    for name, q in (("st", d["st"]), ("fur coordinates", d["fur coordinates"])):
        if q is None:
            t.add_row(name, "-", "-", "-", "-", "-")
            continue
        src = " (the st)" if q.get("source") == "st" and name != "st" else ""
        t.add_row(name + src, f"{q['spread']:.3g}", f"{q['off_2x']:.1%}", f"{q['angle_deg']:.2f} deg",
                  str(q.get("charts", "-")), f"{q['seam_edges']} edges, {q['seam_length']:.3g} long"
                  if "seam_edges" in q else "-")
    return t


def _kv_table(title: str, rows) -> Table:
    t = Table(title=terminal(title), show_header=False, title_justify="left")
    t.add_column("key", style="bold")
    t.add_column("value")
    for k, v in rows:
        t.add_row(terminal(str(k)), terminal(str(v)))
    return t


@app.command()
def inspect(mesh: Path = typer.Argument(..., help="mesh file or USD layer"),
            json_out: bool = typer.Option(False, "--json", help="print JSON instead of tables"),
            prims: Optional[str] = typer.Option(None, help="USD: regex on prim paths")):
    """Counts, components, boundaries, non-manifold edges, UV status, fins, what cleaning would change."""
    try:
        from .ingest import load
        from .convert.inspect import inspect_mesh
        infos = [inspect_mesh(m) for m in load(mesh, prims)]
    except Exception as e:  # noqa: BLE001 - the CLI boundary
        fail(e)
    if json_out:
        print(json_text(infos, indent=2, default=float))
        return
    for info in infos:
        for w in info.get("warnings", []):
            err.print(f"[bold yellow]furpipe: warning:[/] {terminal(info['source'])}: {terminal(w)}", highlight=False,
                      soft_wrap=True)
        rows = [(k, v) for k, v in info.items() if k not in ("uv", "cleaning", "density", "warnings")]
        out.print(_kv_table(f"{info['name']}  ({info['source']})", rows))
        out.print(_kv_table("texture coordinates", info["uv"].items()))
        if info.get("density"):
            out.print(_density_table(info["density"]))
        t = Table(title="cleaning would change", title_justify="left")
        for c in ("step", "what", "count"):
            t.add_column(c)
        for row in info["cleaning"]:
            t.add_row(row["step"], row["what"], str(row["count"]))
        if not info["cleaning"]:
            t.add_row("-", "nothing", "0")
        out.print(t)


@app.command()
def furtex(output: Optional[Path] = typer.Option(None, "-o", "--output", help="folder for the textures"),
           preset_name: str = typer.Option("default", "--preset", help="named preset (see --list)"),
           sets: Optional[List[str]] = typer.Option(None, "--set", help="override a parameter: key=value"),
           presets_file: Optional[List[Path]] = typer.Option(None, "--presets", help="extra TOML preset file"),
           list_presets: bool = typer.Option(False, "--list", help="list presets and exit")):
    """Synthesize the fur tile: shells.exr, fins.exr and a contact sheet PNG, before any mesh."""
    try:
        from .furtex import load_presets, preset, synthesize
        from .furtex.io import contact_sheet, write_fins, write_shells
        from .fsutil import staged_dir
        if list_presets:
            t = Table(title="presets", title_justify="left")
            t.add_column("name")
            t.add_column("parameters")
            for name, table in sorted(load_presets(presets_file).items()):
                t.add_row(terminal(name), terminal(", ".join(f"{k}={v}" for k, v in table.items())) or "(defaults)")
            out.print(t)
            return
        if output is None:
            raise InputError(None, "furtex needs an output folder: -o DIR")
        from .convert.options import key_values
        params = preset(preset_name, key_values(sets or []), presets_file)
        with out.status("synthesizing hairs"):
            tex = synthesize(params)
        with staged_dir(output) as tmp:
            write_shells(tmp / "shells.exr", tex.shells)
            write_fins(tmp / "fins.exr", tex.fins)
            contact_sheet(tex.shells, tex.fins, tmp / "contact_sheet.png")
            (tmp / "hair_params.json").write_text(json.dumps(params.as_dict(), indent=2) + "\n")
    except Exception as e:  # noqa: BLE001 - the CLI boundary
        fail(e)
    cov = tex.raw_shells[..., 7].mean(axis=(1, 2))
    out.print(_kv_table(f"fur tile '{preset_name}' -> {output}", [
        ("hairs", params.hairs), ("shells", f"{params.shells} x {params.resolution}^2"),
        ("fin texture", f"{params.fin_width} x {params.fin_height}"),
        ("coverage, first / last layer", f"{cov[0]:.1%} / {cov[-1]:.1%}"),
        ("files", "shells.exr, fins.exr, contact_sheet.png, hair_params.json")]))


def _stage_progress():
    """A Rich progress display with one line per stage; returns (progress, callback)."""
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
    prog = Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                    console=err, transient=False, disable=not err.is_terminal)   # no spinner lines in logs
    state = {"task": None}

    def tick(stage: str) -> None:
        if state["task"] is not None:
            prog.update(state["task"], completed=1, total=1)
        state["task"] = prog.add_task(stage, total=None)

    def done() -> None:
        if state["task"] is not None:
            prog.update(state["task"], completed=1, total=1)
    return prog, tick, done


def _comb_line(name: str, c: dict) -> str:
    """One line of a mesh's comb report (mesh.tangent.comb_summary): where a TD should look."""
    from collections import Counter

    from .params import TOL
    kinds = Counter(p["index"] for p in c["singular"])
    of = "" if len(c["singular"]) == c["singular_points"] else f" of the first {len(c['singular'])}"
    split = f" (index{of}: " + ", ".join(f"{k:+d} x{n}" for k, n in sorted(kinds.items())) + ")" if kinds else ""
    bare = ""
    if c["bare_parts"]:
        why = " (no guide reaches them)" if c["source"] == "guides" else ""
        bare = f"; {c['bare_parts']} of its {c['parts']} parts lean nowhere{why}"
    return (f"comb ({c['source']}) on {terminal(name)}: {c['singular_points']} singular point(s){split}; "
            f"{c['sharp_turns']} of {c['edges']} edges beyond their first loops turn more than {TOL.comb_turn_deg:g} degrees; "
            f"lean up to {c['max_lean']:.2f} rad{bare}")


def _convert_summary(rep) -> None:
    t = Table(title=f"asset {terminal(rep.asset)}", title_justify="left")
    for c in ("mesh", "points", "faces", "fins", "albedo st", "fur coordinates", "density p95/p5: st -> fur"):
        t.add_column(c)
    for m in rep.meshes:
        d = m["density"]
        fur = d["fur_st"]
        coords = "the st" if fur["source"] == "st" else f"{fur['charts']} charts, {fur['seam_edges']} seam edges"
        before = f"{d['st']['spread']:.3g}" if d["st"] else "-"
        t.add_row(terminal(m["name"]), str(m["points"]), str(m["faces"]), str(m["fins"]), m["uv"]["source"],
                  coords, f"{before} -> {fur['spread']:.3g}")
    out.print(t)
    fb = rep.textures.get("fallback") or {}
    if fb.get("shells"):
        out.print(f"fallback for viewers without FurAPI: {fb['shells']} shell meshes, {fb['bytes'] / 1e6:.2f} MB of the "
                  f"asset's {fb['asset_bytes'] / 1e6:.2f} MB (variant set furFallback; --fallback-shells 0 writes none)")
    for m in rep.meshes:
        if m["comb"] is not None:
            out.print(_comb_line(m["name"], m["comb"]), highlight=False)
    tt = Table(title="stages", title_justify="left")
    tt.add_column("stage")
    tt.add_column("seconds", justify="right")
    for k, v in rep.timings.items():
        tt.add_row(k, f"{v:.3f}")
    out.print(tt)
    if "levels of detail" in rep.timings:
        out.print("(the levels of detail were built beside the other stages, and so were the st report, normals and "
                  "fins where the fur has its own coordinates, and on large meshes the first charts beside clean: "
                  "those times overlap)", highlight=False)
    out.print(f"root layer: {terminal(rep.root_layer)}" + (f"\nusdz: {terminal(rep.usdz)}" if rep.usdz else ""),
              highlight=False, soft_wrap=True)


def _with_convert_options(fn):
    """fn's signature with a typer option per ConvertOptions field (convert.options declares each
    once: its name, help and kind), so the command line cannot drift from the manifests."""
    import inspect
    from dataclasses import MISSING

    from .convert.options import OPTIONS, flag
    from .convert.options import _float as float_option
    from .convert.options import _int as int_option
    kinds = {"path": Optional[Path], "paths": Optional[List[Path]], "list": Optional[List[str]],
             "triple": Optional[str]}
    params = [q for q in inspect.signature(fn).parameters.values() if q.kind is not q.VAR_KEYWORD]
    for name, f in OPTIONS.items():
        kind, default = f.metadata["kind"], (None if f.default is MISSING else f.default)
        decls = [flag(name)]
        if kind == "flag":
            decls = [f"{flag(name)}/--no-{flag(name)[2:]}"]
            ann = bool
        elif kind in kinds:
            ann = kinds[kind]
        else:
            t = {float_option: float, int_option: int}.get(f.metadata["parse"], str)
            ann = t if default is not None else Optional[t]
        params.append(inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, annotation=ann,
                                        default=typer.Option(default, *decls, help=f.metadata["help"])))
    fn.__signature__ = inspect.Signature(params)
    return fn


@app.command()
@_with_convert_options
def convert(input: Path = typer.Argument(..., help="mesh file (OBJ, PLY, STL, OFF, glTF, GLB) or USD layer"),
            output: Path = typer.Option(..., "-o", "--output", help="output folder; the asset goes in OUTPUT/NAME"),
            json_out: Optional[Path] = typer.Option(None, "--json", help="write the report as JSON here"),
            **options):
    """Convert a mesh into a fur-ready USD asset."""
    from .convert.run import convert as run_convert
    from .convert.options import options_from_mapping
    try:
        opts = options_from_mapping(options)
        prog, tick, done = _stage_progress()
        with prog:
            rep = run_convert(input, output, opts, progress=tick)
            done()
        if json_out:
            json_out.write_text(json_text(rep.as_dict(), indent=2, default=float) + "\n")
    except Exception as e:  # noqa: BLE001 - the CLI boundary
        fail(e)
    _convert_summary(rep)


@app.command("plugin-path")
def plugin_path_cmd():
    """Print the folder to put on PXR_PLUGINPATH_NAME: any USD validation checker then runs
    furpipe's rules (usd-core 26.05 and later), and any USD tool knows FurAPI."""
    import furpipe
    print(furpipe.plugin_path())


@app.command()
def demo(output: Path = typer.Option(Path("furpipe-demo"), "-o", "--output", help="output folder")):
    """The whole job on the bundled sample (spot, public domain): convert, validate with the render
    checks, a preview picture and the HTML review page; then say what to open."""
    from .convert.run import bundled_sample
    from .convert.run import convert as run_convert
    from .fixtures.demo import DEMO
    from .fsutil import check_output_dir
    from .preview.render import Renderer, write_png
    from .validate.review import viewer_dir, write_validate_html, write_viewers
    from .validate.run import validate_asset
    try:
        check_output_dir(output)
        prog, tick, done = _stage_progress()
        with prog:
            rep = run_convert(bundled_sample(), output, DEMO.options(), progress=tick)
            tick("validate + render checks")
            report = validate_asset(rep.asset, render_dir=output / "render")
            tick("preview")
            r = Renderer(rep.asset)
            picture = output / "spot_preview.png"
            write_png(picture, DEMO.picture(r))
            r.release()
            tick("browser viewer + review page")
            page = output / "review.html"
            links = write_viewers(page, {"spot": rep.asset})
            write_validate_html([report.as_dict()], page, {report.asset: links["spot"]})
            done()
    except Exception as e:  # noqa: BLE001 - the CLI boundary
        fail(e)
    _convert_summary(rep)
    verdict = "passes" if not report.errors() else f"FAILS ({len(report.errors())} error(s))"
    out.print(f"validation: the asset {verdict}; {len(report.findings)} finding(s), {len(report.rules)} rules "
              "(USD's, furpipe's and the render checks)", soft_wrap=True)
    out.print("open:\n"
              f"  {terminal(str(page))}   the review page: findings, rendered views, fur textures\n"
              f"  {terminal(str(viewer_dir(page, 'spot') / 'index.html'))}   the fur in the browser (WebGL2, offline)\n"
              f"  {terminal(str(picture))}   the preview\n"
              f"  {terminal(str(rep.root_layer))}   the asset (usdview, or: furpipe view {terminal(str(rep.asset))})",
              highlight=False, soft_wrap=True)


@app.command()
def validate(assets: Optional[List[Path]] = typer.Argument(None, help="asset root layers, usdz files or asset folders"),
             strict: bool = typer.Option(False, "--strict", help="warnings fail too"),
             list_rules_: bool = typer.Option(False, "--list-rules", help="list every rule and exit"),
             json_out: Optional[Path] = typer.Option(None, "--json", help="write findings as JSON"),
             junit: Optional[Path] = typer.Option(None, "--junit", help="write JUnit XML (a case per rule)"),
             render: bool = typer.Option(False, "--render", help="also render views and check them"),
             render_dir: Optional[Path] = typer.Option(None, help="where --render writes its views (default: beside "
                                                       "--html or --json, else nowhere: a temporary folder)"),
             html: Optional[Path] = typer.Option(None, "--html", help="write a self-contained review page"),
             web: bool = typer.Option(False, "--web", help="with --html: write each asset's browser viewer beside "
                                      "the page (PAGE_web/NAME/) and link it")):
    """Validate fur assets with USD's validators and furpipe's rules: exit 0 clean, 1 on errors."""
    from .validate.run import junit_xml, list_rules, validate_asset, write_json
    try:
        if list_rules_:
            for r in list_rules(render=render):
                print(f"{r['rule']}\t{r['doc']}")
            return
        if not assets:
            raise InputError(None, "validate needs at least one asset (or --list-rules)")
        _web_beside(web, html)
        with _render_folder(render, render_dir, html or json_out) as views:
            reports = [validate_asset(a, render_dir=views) for a in assets]
        if json_out:
            write_json(reports, json_out, strict)
        if junit:
            junit.write_text(junit_xml(reports, strict))
        if html:
            from .validate.review import viewer_names, write_validate_html, write_viewers
            viewers = None
            if web:
                names = viewer_names([r.asset for r in reports])
                links = write_viewers(html, {names[r.asset]: r.asset for r in reports})
                viewers = {r.asset: links[names[r.asset]] for r in reports}
            write_validate_html([r.as_dict() for r in reports], html, viewers)
    except Exception as e:  # noqa: BLE001 - the CLI boundary
        fail(e)
    failed = False
    for r in reports:
        bad = r.errors(strict)
        failed |= bool(bad)
        verdict = "[red]FAIL[/]" if bad else "[green]ok[/]"
        out.print(f"{verdict} {terminal(r.asset)}  ({len(r.findings)} finding(s), "
                  f"{sum(r.timings.values()):.2f} s)", highlight=False)
        for f in r.findings:
            colour = {"error": "red", "warning": "yellow"}.get(f.severity, "white")
            out.print(f"  [{colour}]{f.severity}[/] {f.rule}  {terminal(f.site)}: {terminal(f.message)}", highlight=False,
                      soft_wrap=True)
    for note in dict.fromkeys(n for r in reports for n in r.extra.get("notes", [])):   # once each, in order
        err.print(f"[bold yellow]furpipe: note:[/] {terminal(note)}", highlight=False, soft_wrap=True)
    raise typer.Exit(1 if failed else 0)


def _web_beside(web: bool, html: Optional[Path]) -> None:
    """--web writes each asset's viewer beside the review page: it needs --html."""
    if web and html is None:
        raise InputError(None, "--web writes the viewers beside the review page: give --html too")


@contextmanager
def _render_folder(render: bool, render_dir: Optional[Path], beside: Optional[Path]):
    """Where --render writes its views: --render-dir, else NAME_render beside the report asked
    for, else a temporary folder removed afterwards (never the current folder)."""
    if not render:
        yield None
    elif render_dir is not None:
        yield render_dir
    elif beside is not None:
        yield beside.with_name(beside.stem + "_render")
    else:
        with tempfile.TemporaryDirectory(prefix="furpipe-render-") as tmp:
            yield Path(tmp)


def _size(s: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in s.lower().split("x"))
    except ValueError:
        raise InputError(None, f"--size expects WxH, got {s!r}") from None
    if not (8 <= w <= 8192 and 8 <= h <= 8192):
        raise InputError(None, f"--size must be between 8x8 and 8192x8192, got {s}")
    return w, h


# the formats a preview picture is written in (what OIIO writes here; a turntable may also be a GIF)
IMAGE_EXTS = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".exr")


def _check_output(output: Path, sequence: bool) -> None:
    """One clear line for an output name furpipe cannot write (the format comes from the suffix)."""
    ok = IMAGE_EXTS + ((".gif",) if sequence else ())
    if output.is_dir():
        raise InputError(output, "is a folder: -o takes a file name (e.g. out.png)")
    if output.suffix.lower() not in ok:
        raise InputError(output, f"-o needs a file name ending in {', '.join(ok)} (the format comes from it)")
    if not output.parent.is_dir():
        raise InputError(output, f"the folder {output.parent} does not exist")


def _view_options(r, azimuth: float, elevation: float, distance: float, target: Optional[str], fov: float):
    """The camera of --azimuth/--elevation/--distance/--target/--fov, checked."""
    from .convert.options import require_positive, three
    require_positive("--distance", distance)
    if not 1.0 <= fov <= 170.0:
        raise InputError(None, f"--fov must be between 1 and 170 degrees, got {fov}")
    tgt = None
    if target is not None:
        tgt = target if target.strip().startswith("/") else np.asarray(three(target, "--target"))
    return r.default_camera(azimuth, elevation, distance=distance, target=tgt, fov=fov)


@app.command()
def preview(asset: Path = typer.Argument(..., help="asset root layer, usdz or folder"),
            output: Path = typer.Option(..., "-o", "--output", help="an image (.png, .jpg, .tif, .exr), or .gif for a sequence"),
            size: str = typer.Option("512x512", help="WxH"),
            shells: Optional[int] = typer.Option(None, help="shells drawn (default: fur:shellCount)"),
            no_fins: bool = typer.Option(False, "--no-fins", help="draw no fins"),
            fur_length: Optional[float] = typer.Option(None, help="override fur:length (stage units, > 0)"),
            turntable: int = typer.Option(0, help="N frames around the asset: a GIF, or NAME_###.png frames"),
            azimuth: float = typer.Option(35.0, help="camera azimuth, degrees"),
            elevation: float = typer.Option(15.0, help="camera elevation, degrees"),
            distance: float = typer.Option(1.0, help="camera distance, a multiple of the framing distance (0.3: a close-up)"),
            target: Optional[str] = typer.Option(None, help="point looked at: 'x y z' (world), or a prim path"),
            fov: float = typer.Option(30.0, help="vertical field of view, degrees"),
            lod: bool = typer.Option(False, "--lod", help="pick the shell count from the fur's size on screen"),
            comb_overlay: bool = typer.Option(False, "--comb-overlay", help="draw the comb field as short lines over the skin"),
            time: Optional[str] = typer.Option(None, "--time", help="the stage's time codes (not seconds): T, or A:B "
                                               "for a sequence stepped at time codes per second / --fps"),
            fps: float = typer.Option(12.0, help="frames per second of a --time A:B sequence")):
    """Render an asset headless with its own shell and fin shaders (scene-linear, OCIO sRGB display)."""
    from .convert.options import require_positive
    from .preview.gl import RenderOptions
    from .preview.render import Renderer, display_transform, write_png
    try:
        wh = _size(size)
        if fur_length is not None:
            require_positive("--fur-length", fur_length)
        if shells is not None and shells < 1:
            raise InputError(None, f"--shells must be >= 1, got {shells}")
        if turntable < 0:
            raise InputError(None, f"--turntable must be >= 0, got {turntable}")
        _check_output(output, sequence=turntable > 0 or (time is not None and ":" in time))
        r = Renderer(asset)
        cam = _view_options(r, azimuth, elevation, distance, target, fov)
        opts = RenderOptions(shells=shells, fins=not no_fins, fur_length=fur_length, lod=lod)
        written = []
        times = _times(time, fps, r.scene.time_range()) if time else None
        if times is not None and len(times) == 1:
            r.set_time(times[0])
            times = None
        if times is not None:
            frames = []
            for tc in times:
                r.set_time(tc)
                frames.append(display_transform(r.render(cam, wh, opts)))
            written += _write_frames(output, frames, fps)
        elif turntable > 0:
            frames = [display_transform(r.render(cam.orbit(360.0 * i / turntable), wh, opts)) for i in range(turntable)]
            written += _write_frames(output, frames, 12.0)
        else:
            img = display_transform(r.render(cam, wh, opts))
            if comb_overlay:
                if not r.has_comb():
                    raise InputError(asset, "--comb-overlay: the asset has no primvars:fur:comb to draw")
                img = r.comb_overlay(cam, wh, img)
            write_png(output, img)
            written.append(output)
        err = r.gl_error()
        r.release()
        if err != "GL_NO_ERROR":
            raise RuntimeError(f"OpenGL reported {err}")
    except Exception as e:  # noqa: BLE001 - the CLI boundary
        fail(e)
    out.print("wrote " + ", ".join(str(p) for p in written[:4]) + (" ..." if len(written) > 4 else ""))


def _write_frames(output: Path, frames, fps: float) -> list[Path]:
    """A sequence as an animated GIF (output .gif, where OIIO writes GIFs) or NAME_###.png frames."""
    from .preview.render import write_gif, write_png
    if output.suffix.lower() == ".gif" and write_gif(output, frames, fps):
        return [output]
    paths = []
    for i, f in enumerate(frames):
        p = output.with_name(f"{output.stem}_{i:03d}.png")
        write_png(p, f)
        paths.append(p)
    return paths


def _times(spec: str, fps: float, stage_range) -> list[float]:
    """Time codes for --time: 'T' or 'A:B' stepped at the stage's rate / fps."""
    start, end, tps = stage_range
    try:
        parts = [float(x) for x in spec.split(":")]
    except ValueError:
        raise InputError(None, f"--time expects T or A:B (the stage's time codes), got {spec!r}") from None
    if len(parts) == 1:
        return parts
    if len(parts) != 2 or not parts[1] >= parts[0] or not fps > 0:
        raise InputError(None, f"--time expects A:B with A <= B and --fps > 0, got {spec!r}, {fps}")
    step = tps / fps
    n = int((parts[1] - parts[0]) / step + 1e-9) + 1
    if n == 1:
        raise InputError(None, f"--time {spec} gives a single frame: time codes step by {step:g} (the stage's "
                               f"{tps:g} time codes per second at --fps {fps:g}); widen the range, raise --fps, "
                               "or give --time T for one picture")
    if n > 2000:
        raise InputError(None, f"--time {spec} at {fps} fps is {n} frames; the limit is 2000")
    return [parts[0] + i * step for i in range(n)]


@app.command()
def view(asset: Path = typer.Argument(..., help="asset root layer, usdz or folder"),
         size: str = typer.Option("960x720", help="window size WxH"),
         azimuth: float = typer.Option(35.0, help="initial camera azimuth, degrees"),
         elevation: float = typer.Option(15.0, help="initial camera elevation, degrees"),
         distance: float = typer.Option(1.0, help="initial distance, a multiple of the framing distance"),
         target: Optional[str] = typer.Option(None, help="point looked at: 'x y z' (world), or a prim path"),
         fov: float = typer.Option(30.0, help="vertical field of view, degrees"),
         web: Optional[Path] = typer.Option(None, "--web", help="write a browser viewer (WebGL2) into this folder "
                                            "instead of opening a window: DIR/index.html, offline")):
    """Open a window: drag to orbit, scroll to zoom; Up/Down fur length, +/- shells, L level of detail, F fins, Esc quits.
    With --web DIR, write the same view as a page that opens in any browser."""
    camera = lambda r: _view_options(r, azimuth, elevation, distance, target, fov)  # noqa: E731
    try:
        if web is not None:
            from .preview.web import write_web_viewer
            page = write_web_viewer(asset, web, camera=camera)
        else:
            from .preview.window import run_window
            run_window(asset, _size(size), camera=camera)
            return
    except Exception as e:  # noqa: BLE001 - the CLI boundary
        fail(e)
    from .preview.web import FILES
    size_mb = sum((page.parent / f).stat().st_size for f in FILES) / 1e6
    out.print(f"wrote {terminal(str(page))} ({size_mb:.1f} MB, offline: open it in a browser)", highlight=False, soft_wrap=True)


@app.command()
def bench(quick: bool = typer.Option(False, "--quick", help="fewer views, sizes and settings (about a minute)"),
          output: Path = typer.Option(Path("docs/benchmarks"), "-o", "--output", help="report folder")):
    """Speed against error: shells and fins against real strands, Pareto front, level of detail."""
    import time as _time
    t0 = _time.perf_counter()
    try:
        from .bench.report import run
        path = run(output, quick)
    except ImportError as e:
        fail(InputError(None, f"furpipe bench needs the bench extra (pip install 'furpipe[bench]'): {e}"))
    except Exception as e:  # noqa: BLE001 - the CLI boundary
        fail(e)
    out.print(f"wrote {terminal(path)} in {_time.perf_counter() - t0:.0f} s", highlight=False)


batch_app = typer.Typer(no_args_is_help=True, help="Convert or validate many assets (locally or on Dask).")
app.add_typer(batch_app, name="batch")


def _run_batch(kind, source, output, jobs, scheduler, json_out, junit, render=False, html=None, timeout=None,
               confine_textures=True, web=False):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from .batch import run_batch, summary, tasks_from, write_reports
    try:
        tasks = tasks_from(source, kind, confine_textures)
        if not tasks:
            raise InputError(source, f"nothing to {kind} here")
        if jobs is not None and jobs < 1:
            raise InputError(None, f"--jobs must be >= 1, got {jobs}")
        _web_beside(web, html)
        with Progress(TextColumn(f"{kind}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      TextColumn("{task.description}"), console=err, disable=not err.is_terminal) as prog:
            bar = prog.add_task("", total=len(tasks))

            def tick(r):
                prog.update(bar, advance=1, description=f"{r.name}: {r.status}")
            results = run_batch(tasks, output, jobs, scheduler, render, progress=tick, timeout=timeout)
        write_reports(results, json_out, junit)
        if html:
            from .validate.review import write_batch_html, write_viewers
            viewers = None
            if web:        # the assets this run has (converted now or before, or validated)
                ok = [r for r in results if r.status != "failed"]
                viewers = write_viewers(html, {r.name: (Path(output) / r.name if kind == "convert" else Path(r.input))
                                               for r in ok})
            write_batch_html(results, html, output, viewers)
    except Exception as e:  # noqa: BLE001 - the CLI boundary
        fail(e)
    t = Table(title=f"batch {kind}: {terminal(source)} -> {terminal(output)}", title_justify="left")
    for c in ("asset", "status", "seconds", "message"):
        t.add_column(c)
    for r in results:
        colour = {"done": "green", "skipped": "cyan", "failed": "red"}[r.status]
        t.add_row(terminal(r.name), f"[{colour}]{r.status}[/]", f"{r.seconds:.2f}", terminal(r.message[:120]))
    out.print(t)
    s = summary(results)
    out.print(f"done {s['done']}, skipped {s['skipped']}, failed {s['failed']}")
    raise typer.Exit(1 if s["failed"] else 0)


@batch_app.command("convert")
def batch_convert(source: Path = typer.Argument(..., help="manifest (.toml/.csv/.jsonl) or a folder of meshes"),
                  output: Path = typer.Option(..., "-o", "--output", help="output folder (one asset per input)"),
                  jobs: Optional[int] = typer.Option(None, help="local worker processes (default: all cores)"),
                  scheduler: Optional[str] = typer.Option(None, help="Dask scheduler address, e.g. tcp://host:8786"),
                  json_out: Optional[Path] = typer.Option(None, "--json", help="batch report as JSON"),
                  junit: Optional[Path] = typer.Option(None, "--junit", help="batch report as JUnit XML"),
                  html: Optional[Path] = typer.Option(None, "--html", help="batch review page"),
                  web: bool = typer.Option(False, "--web", help="with --html: each asset's browser viewer, linked"),
                  task_timeout: Optional[float] = typer.Option(None, help="seconds one asset may take"),
                  any_texture_path: bool = typer.Option(False, "--any-texture-path", help="let inputs name textures "
                                                        "outside the manifest's folder (by default they may not)")):
    """Convert every input; skips assets whose inputs and options have not changed."""
    _run_batch("convert", source, output, jobs, scheduler, json_out, junit, html=html, timeout=task_timeout,
               confine_textures=not any_texture_path, web=web)


@batch_app.command("validate")
def batch_validate(source: Path = typer.Argument(..., help="manifest or a folder of assets"),
                   output: Path = typer.Option(..., "-o", "--output", help="folder for stamps, reports and renders"),
                   jobs: Optional[int] = typer.Option(None, help="local worker processes"),
                   scheduler: Optional[str] = typer.Option(None, help="Dask scheduler address"),
                   render: bool = typer.Option(False, "--render", help="also run the render checks"),
                   json_out: Optional[Path] = typer.Option(None, "--json"),
                   junit: Optional[Path] = typer.Option(None, "--junit"),
                   html: Optional[Path] = typer.Option(None, "--html", help="batch review page"),
                   web: bool = typer.Option(False, "--web", help="with --html: each asset's browser viewer, linked"),
                   task_timeout: Optional[float] = typer.Option(None, help="seconds one asset may take")):
    """Validate every asset; skips assets whose files have not changed since they last passed."""
    _run_batch("validate", source, output, jobs, scheduler, json_out, junit, render=render, html=html,
               timeout=task_timeout, web=web)


def main() -> None:
    try:
        app()
    except KeyboardInterrupt:
        err.print("furpipe: interrupted")
        sys.exit(130)


if __name__ == "__main__":
    main()
