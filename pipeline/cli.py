"""The `furpipe` command line."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.table import Table

from .errors import InputError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="furpipe: studio meshes into fur-ready USD assets for shell-and-fin fur.")
out = Console()
err = Console(stderr=True)


@app.callback()
def _root() -> None:
    """furpipe: studio meshes into fur-ready USD assets for shell-and-fin fur."""


def fail(e: BaseException) -> None:
    """One clear line, the right exit code, no traceback (FURPIPE_DEBUG=1 shows it)."""
    if os.environ.get("FURPIPE_DEBUG"):
        raise e
    if isinstance(e, InputError):
        err.print(f"[bold red]furpipe: error:[/] {e}", highlight=False, soft_wrap=True)
        raise typer.Exit(2)
    err.print(f"[bold red]furpipe: internal error:[/] {type(e).__name__}: {e}", highlight=False,
              soft_wrap=True)
    raise typer.Exit(1)


def _kv_table(title: str, rows) -> Table:
    t = Table(title=title, show_header=False, title_justify="left")
    t.add_column("key", style="bold")
    t.add_column("value")
    for k, v in rows:
        t.add_row(str(k), str(v))
    return t


@app.command()
def inspect(mesh: Path = typer.Argument(..., help="mesh file or USD layer"),
            json_out: bool = typer.Option(False, "--json", help="print JSON instead of tables"),
            prims: Optional[str] = typer.Option(None, help="USD: regex on prim paths")):
    """Counts, components, boundaries, non-manifold edges, UV status, fins, what cleaning would change."""
    try:
        from .ingest import load
        from .inspect_mesh import inspect_mesh
        infos = [inspect_mesh(m) for m in load(mesh, prims)]
    except Exception as e:  # noqa: BLE001 - the CLI boundary
        fail(e)
    if json_out:
        print(json.dumps(infos, indent=2, default=float))
        return
    for info in infos:
        rows = [(k, v) for k, v in info.items() if k not in ("uv", "cleaning")]
        out.print(_kv_table(f"{info['name']}  ({info['source']})", rows))
        out.print(_kv_table("texture coordinates", info["uv"].items()))
        t = Table(title="cleaning would change", title_justify="left")
        for c in ("step", "what", "count"):
            t.add_column(c)
        for row in info["cleaning"]:
            t.add_row(row["step"], row["what"], str(row["count"]))
        if not info["cleaning"]:
            t.add_row("-", "nothing", "0")
        out.print(t)


def _parse_sets(sets: List[str]) -> dict:
    out = {}
    for s in sets or []:
        if "=" not in s:
            raise InputError(None, f"--set expects key=value, got {s!r}")
        k, v = s.split("=", 1)
        out[k.strip()] = v.strip()
    return out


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
                t.add_row(name, ", ".join(f"{k}={v}" for k, v in table.items()) or "(defaults)")
            out.print(t)
            return
        if output is None:
            raise InputError(None, "furtex needs an output folder: -o DIR")
        params = preset(preset_name, _parse_sets(sets), presets_file)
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


def main() -> None:
    try:
        app()
    except KeyboardInterrupt:
        err.print("furpipe: interrupted")
        sys.exit(130)


if __name__ == "__main__":
    main()
