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


def main() -> None:
    try:
        app()
    except KeyboardInterrupt:
        err.print("furpipe: interrupted")
        sys.exit(130)


if __name__ == "__main__":
    main()
