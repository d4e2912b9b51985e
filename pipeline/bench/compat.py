"""Which usd-core versions furpipe works with: the README's compatibility table.

For each version, a fresh venv gets this project and exactly that usd-core. Then the bundled
spot goes through convert, validate (exit 0 on the asset, exit 1 on a bad sample with its
finding), preview and view --web. A step passes when it exits as it should, writes what it
should, and prints no internal error. Each version's notes are what `furpipe validate` said it
could not do there.

    python -m furpipe.bench.compat [--versions 24.8 26.11 ...] [--venvs DIR] [-o table.md]

Reaching the package index is needed; --venvs keeps the environments for a rerun.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

VERSIONS = ("24.8", "24.11", "25.2", "25.5", "25.8", "25.11", "26.5", "26.11")
ROOT = Path(__file__).resolve().parents[2]
STEPS = ("convert", "validate", "preview", "view --web")


def _venv(folder: Path, version: str) -> Path:
    py = folder / "bin" / "python"
    if not py.exists():
        subprocess.run([sys.executable, "-m", "venv", str(folder)], check=True)
    subprocess.run([str(py), "-m", "pip", "install", "-q", f"usd-core=={version}", str(ROOT)], check=True,
                   capture_output=True, text=True)
    # a kept venv gets this tree's furpipe again (same version number, newer code)
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--force-reinstall", str(ROOT)], check=True,
                   capture_output=True, text=True)
    return py


def _run(py: Path, *args, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(py), "-m", "furpipe", *map(str, args)], capture_output=True, text=True, cwd=cwd,
                          timeout=900)


def check(version: str, venvs: Path) -> dict:
    """{step: 'ok' or why not, 'notes': [what validate said]} for one usd-core version."""
    py = _venv(venvs / f"usd-{version}", version)
    out: dict = {"notes": []}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sample = ROOT / "samples" / "spot" / "spot_triangulated.obj"
        bad = ROOT / "samples" / "bad" / "negative_length"

        def verdict(r, want_rc: int, made: Path | None = None, text: str = "") -> str:
            output = r.stdout + r.stderr
            if "internal error" in output or "Traceback" in output:
                return "internal error: " + output.strip().splitlines()[-1][:120]
            if r.returncode != want_rc:
                return f"exit {r.returncode} (wanted {want_rc})"
            if made is not None and not made.exists():
                return f"wrote no {made.name}"
            if text and text not in output:
                return f"no {text} in its report"
            return "ok"

        r = _run(py, "convert", sample, "-o", tmp, "--name", "spot", "--set", "hairs=4000", cwd=tmp)
        out["convert"] = verdict(r, 0, tmp / "spot" / "spot.usda")
        asset = tmp / "spot"
        good = _run(py, "validate", asset, cwd=tmp)
        failing = _run(py, "validate", bad, cwd=tmp)
        a, b = verdict(good, 0), verdict(failing, 1, text="furpipe:AttributeRanges")
        out["validate"] = "ok" if a == b == "ok" else f"clean asset: {a}; bad sample: {b}"
        out["notes"] = sorted({ln.split("note:", 1)[1].strip() for ln in (good.stderr + failing.stderr).splitlines()
                               if "furpipe: note:" in ln})
        r = _run(py, "preview", asset, "-o", tmp / "p.png", "--size", "128x128", cwd=tmp)
        out["preview"] = verdict(r, 0, tmp / "p.png")
        r = _run(py, "view", asset, "--web", tmp / "web", cwd=tmp)
        out["view --web"] = verdict(r, 0, tmp / "web" / "index.html")
    return out


def table(rows: dict) -> list[str]:
    out = ["| usd-core | " + " | ".join(STEPS) + " | what validate says there |",
           "|---|" + "---|" * len(STEPS) + "---|"]
    for v, r in rows.items():
        notes = "; ".join(r.get("notes", [])) or "-"
        out.append(f"| {v} | " + " | ".join(r.get(s, "-") for s in STEPS) + f" | {notes} |")
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--versions", nargs="*", default=list(VERSIONS))
    ap.add_argument("--venvs", type=Path, default=None, help="keep the venvs here (default: a temporary folder)")
    ap.add_argument("-o", "--output", type=Path, default=None, help="also write the table here")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        venvs = a.venvs or Path(tmp)
        venvs.mkdir(parents=True, exist_ok=True)
        rows = {}
        for v in a.versions:
            try:
                rows[v] = check(v, venvs)
            except subprocess.CalledProcessError as e:
                rows[v] = {s: "not installable here" for s in STEPS} | {"notes": [(e.stderr or "").strip()[-120:]]}
            print(f"{v}: " + ", ".join(f"{s} {rows[v].get(s)}" for s in STEPS), flush=True)
    text = "\n".join(table(rows))
    print(text)
    if a.output:
        a.output.write_text(text + "\n")


if __name__ == "__main__":
    main()
