"""`furpipe batch`: convert or validate many assets, on this machine or a Dask cluster.

Each asset is one task: isolated (a bad mesh fails its own task), idempotent (a task whose
inputs and options hash to the stamp of its last success is skipped), and atomic (assets are
staged and renamed into place, so a killed worker never leaves half an asset). Every task runs
in a process of its own, so memory is bounded by the largest asset, not by the batch. Locally
a thread per job waits on those processes; with --scheduler the tasks go to a Dask distributed
cluster, which retries a task whose worker died.
"""
from __future__ import annotations

import csv
import hashlib
import json
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from . import __version__, encode
from .errors import InputError
from .ingest import MESH_EXTS, TEXTURE_EXTS, USD_EXTS
from .convert.options import OPTIONS, PATH_OPTIONS, options_from_mapping, path_list

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

STAMPS = ".furpipe-batch"          # OUTDIR/.furpipe-batch/NAME.json: the key of the last success


@dataclass
class Task:
    kind: str                 # "convert" or "validate"
    input: str
    name: str
    options: dict = field(default_factory=dict)
    key: str = ""


@dataclass
class Result:
    name: str
    input: str
    status: str               # "done", "skipped" or "failed"
    message: str = ""
    seconds: float = 0.0
    findings: list = field(default_factory=list)
    worker: str = ""


# -- manifests ----------------------------------------------------------------------------

def _rows_from_manifest(path: Path) -> list[dict]:
    ext = path.suffix.lower()
    text = path.read_text()
    try:
        if ext == ".toml":
            data = tomllib.loads(text)
            rows = data.get("asset") or data.get("assets") or []
        elif ext == ".csv":
            rows = [dict(r) for r in csv.DictReader(text.splitlines())]
        elif ext in (".jsonl", ".ndjson", ".json"):
            rows = [json.loads(ln) for ln in text.splitlines() if ln.strip()]
        else:
            raise InputError(path, "manifest must be .toml ([[asset]] tables), .csv or .jsonl")
    except (tomllib.TOMLDecodeError, json.JSONDecodeError, csv.Error) as e:
        raise InputError(path, f"manifest does not parse ({e})") from None
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise InputError(path, "manifest rows must be tables/objects with an 'input'")
    return rows


def tasks_from(source: str | Path, kind: str, confine_textures: bool = True) -> list[Task]:
    """Tasks from a manifest (TOML, CSV, JSON lines) or a folder of inputs.

    confine_textures : the textures each input names must lie inside the manifest's folder (the
    folder given), unless a row names its own texture_root: inputs may come from other people.
    """
    src = Path(source)
    if not src.exists():
        raise InputError(src, "no such manifest or folder")
    if src.is_dir():
        if kind == "convert":
            files = sorted(p for p in src.iterdir() if p.is_file() and p.suffix.lower() in MESH_EXTS | USD_EXTS)
            rows = [{"input": p.name} for p in files]          # relative to the folder, like a manifest's
        else:
            rows = [{"input": p.name} for p in sorted(src.iterdir())
                    if (p.is_dir() and any(p.glob("*.usd*"))) or p.suffix.lower() == ".usdz"]
        base = src
    else:
        rows = _rows_from_manifest(src)
        base = src.parent
    tasks, names = [], set()
    for i, row in enumerate(rows):
        if "input" not in row:
            raise InputError(src, f"row {i + 1} has no 'input'")
        unknown = set(row) - set(OPTIONS) - {"input"}
        if unknown:
            raise InputError(src, f"row {i + 1}: unknown option(s) {', '.join(sorted(unknown))} "
                                  f"(known: {', '.join(sorted(OPTIONS))})")
        inp = Path(row["input"])
        inp = inp if inp.is_absolute() else (base / inp)
        opts = {k: v for k, v in row.items() if k not in ("input",) and v not in ("", None)}
        for k in PATH_OPTIONS:       # files a row names are relative to its manifest
            if k in opts:
                ps = [Path(p) for p in path_list(opts[k], k)]
                ps = [str(p if p.is_absolute() else base / p) for p in ps]
                opts[k] = ps if k == "presets" else ps[0]
        if kind == "convert" and confine_textures and "texture_root" not in opts:
            opts["texture_root"] = str(base.resolve())
        name = str(opts.pop("name", "") or (inp.stem if kind == "convert" or inp.is_file() else inp.name))
        from .ingest import safe_name
        name = safe_name(name)
        if name in names:
            raise InputError(src, f"two rows make an asset named '{name}': give one a 'name'")
        names.add(name)
        tasks.append(Task(kind, str(inp.resolve()), name, opts))
    return tasks


# -- idempotency --------------------------------------------------------------------------

def _hash_files(paths) -> str:
    h = hashlib.sha256()
    for p in sorted(set(paths)):
        h.update(os.fsencode(Path(p).name))        # a name's own bytes, UTF-8 or not
        try:
            with open(p, "rb") as f:
                for chunk in iter(lambda: f.read(1 << 20), b""):
                    h.update(chunk)
        except OSError:
            h.update(b"<missing>")
    return h.hexdigest()


def _inputs_of(task: Task) -> list[str]:
    """The files a task reads: the input, and for meshes their .mtl and textures beside them."""
    p = Path(task.input)
    if p.is_dir():
        return [str(f) for f in sorted(p.rglob("*")) if f.is_file()]
    files = [str(p)]
    if p.suffix.lower() == ".obj":
        files += [str(f) for f in p.parent.iterdir() if f.suffix.lower() in (".mtl", *TEXTURE_EXTS)
                  and f.stem.split("_")[0].lower() == p.stem.split("_")[0].lower()]
    for k in PATH_OPTIONS:
        if task.options.get(k):
            files += path_list(task.options[k], k)
    return files


def task_key(task: Task) -> str:
    opts = json.dumps(task.options, sort_keys=True, default=str)
    return hashlib.sha256(f"{__version__}|{task.kind}|{opts}|{_hash_files(_inputs_of(task))}".encode("ascii")).hexdigest()


def _stamp(out: Path, task: Task) -> Path:
    return out / STAMPS / f"{task.kind}-{task.name}.json"


def is_current(out: Path, task: Task) -> bool:
    st = _stamp(out, task)
    try:
        data = json.loads(st.read_text())
    except (OSError, json.JSONDecodeError):
        return False
    if data.get("key") != task.key:
        return False
    return task.kind != "convert" or (out / task.name / f"{task.name}.usda").is_file()


def write_stamp(out: Path, task: Task, result: Result) -> None:
    st = _stamp(out, task)
    st.parent.mkdir(parents=True, exist_ok=True)
    tmp = st.with_suffix(f".tmp-{os.getpid()}")
    tmp.write_text(json.dumps({"key": task.key, "result": asdict(result)}, indent=2) + "\n")
    os.replace(tmp, st)


def cached_result(out: Path, task: Task) -> Result:
    data = json.loads(_stamp(out, task).read_text())["result"]
    r = Result(**data)
    r.status = "skipped"
    return r


# -- the task itself (module level, so process pools and Dask can pickle it) ----------------

def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    """Linux: the task's process gets SIGKILL if the worker that started it dies."""
    try:
        import ctypes
        import signal
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def run_task(task: Task, out_dir: str, render: bool = False, timeout: float | None = None) -> Result:
    """Run one task in its own Python process and return its Result.

    A process per task bounds memory by that asset, turns a crash (or a library that corrupts
    its heap at exit, as one did on Dask workers here) into a failed task, and lets a time limit
    kill it. The cost is about a second of start-up per task.
    """
    import subprocess
    payload = json.dumps({"task": asdict(task), "out": str(out_dir), "render": render})
    t0 = time.perf_counter()
    try:
        p = subprocess.run([sys.executable, "-m", "furpipe.batch"], input=payload, capture_output=True, text=True,
                           timeout=timeout, preexec_fn=_die_with_parent if sys.platform == "linux" else None)
    except subprocess.TimeoutExpired:
        return Result(task.name, task.input, "failed", f"time limit: the task ran over {timeout:g} s "
                      "(raise it with --task-timeout)", time.perf_counter() - t0)
    import socket
    for line in reversed(p.stdout.strip().splitlines()):
        if line.startswith("{"):
            try:
                r = Result(**json.loads(line))
            except (json.JSONDecodeError, TypeError):
                break
            r.worker = f"{socket.gethostname()}:{os.getpid()}"     # the worker that ran the task
            return r
    tail = " ".join((p.stderr or "").strip().splitlines()[-2:])[-300:]
    return Result(task.name, task.input, "failed", f"the task's process died (exit {p.returncode}): {tail}",
                  time.perf_counter() - t0)


def run_task_here(task: Task, out_dir: str, render: bool = False) -> Result:
    """Convert or validate one asset in this process; every failure becomes a failed Result."""
    t0 = time.perf_counter()
    worker = ""
    try:
        if task.kind == "convert":
            from .convert.run import convert
            from .validate.run import validate_asset
            rep = convert(task.input, out_dir, _named(task))
            found = validate_asset(rep.asset).findings
            bad = [f for f in found if f.severity == "error"]
            res = Result(task.name, task.input, "failed" if bad else "done",
                         "; ".join(f"{f.rule}: {f.message}" for f in bad[:3]),
                         time.perf_counter() - t0, [asdict(f) for f in found], worker)
        else:
            from .validate.run import validate_asset
            rd = Path(out_dir) / "render" if render else None
            rep = validate_asset(task.input, render_dir=rd)
            bad = rep.errors()
            res = Result(task.name, task.input, "failed" if bad else "done",
                         "; ".join(f"{f.rule}: {f.message}" for f in bad[:3]),
                         time.perf_counter() - t0, [asdict(f) for f in rep.findings], worker)
    except InputError as e:
        res = Result(task.name, task.input, "failed", str(e), time.perf_counter() - t0, [], worker)
    except Exception as e:  # noqa: BLE001 - one task's failure never stops the batch
        res = Result(task.name, task.input, "failed", f"internal error: {type(e).__name__}: {e}",
                     time.perf_counter() - t0, [], worker)
    if res.status == "done":
        write_stamp(Path(out_dir), task, res)
    return res


def _named(task: Task):
    from dataclasses import replace
    return replace(options_from_mapping(task.options, task.input), name=task.name)


# -- running a batch ------------------------------------------------------------------------

def run_batch(tasks: list[Task], out_dir: str | Path, jobs: int | None = None, scheduler: str | None = None,
              render: bool = False, progress=None, timeout: float | None = None) -> list[Result]:
    """Run tasks; returns one Result per task, in task order.

    progress : optional callable(result) called as each task finishes (or is skipped).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tick = progress or (lambda r: None)
    results: dict[str, Result] = {}
    todo = []
    for t in tasks:
        t.key = task_key(t)
        if is_current(out, t):
            results[t.name] = cached_result(out, t)
            tick(results[t.name])
        else:
            todo.append(t)
    if todo and scheduler:
        from distributed import Client, as_completed
        with Client(scheduler) as client:
            futs = {client.submit(run_task, t, str(out), render, timeout, key=f"furpipe-{t.kind}-{t.name}-{t.key[:12]}",
                                  pure=False, retries=2): t for t in todo}
            for fut in as_completed(futs):
                t = futs[fut]
                try:
                    r = fut.result()
                except Exception as e:  # noqa: BLE001 - e.g. the task's workers kept dying
                    r = Result(t.name, t.input, "failed", f"task lost: {type(e).__name__}: {e}")
                results[t.name] = r
                tick(r)
    elif todo:
        # threads only wait: each task runs in its own process (see run_task)
        from concurrent.futures import ThreadPoolExecutor, as_completed
        n = max(1, min(jobs or os.cpu_count() or 1, len(todo)))
        with ThreadPoolExecutor(n) as ex:
            futs = {ex.submit(run_task, t, str(out), render, timeout): t for t in todo}
            for fut in as_completed(futs):
                t = futs[fut]
                results[t.name] = r = fut.result()
                tick(r)
    return [results[t.name] for t in tasks]


def summary(results: list[Result]) -> dict:
    out = {"done": 0, "skipped": 0, "failed": 0}
    for r in results:
        out[r.status] = out.get(r.status, 0) + 1
    return out


def write_reports(results: list[Result], json_path: Path | None, junit_path: Path | None) -> None:
    if json_path:
        Path(json_path).write_text(encode.json_text({"summary": summary(results), "assets": [asdict(r) for r in results]},
                                              indent=2, default=str) + "\n")
    if junit_path:
        from xml.etree import ElementTree as ET
        s = ET.Element("testsuite", name="furpipe batch", tests=str(len(results)),
                       failures=str(sum(r.status == "failed" for r in results)),
                       skipped=str(sum(r.status == "skipped" for r in results)))
        for r in results:
            c = ET.SubElement(s, "testcase", classname="furpipe.batch", name=encode.xml(r.name), time=f"{r.seconds:.3f}")
            if r.status == "failed":
                ET.SubElement(c, "failure", message=encode.xml(r.message[:500])).text = encode.xml(r.message)
            elif r.status == "skipped":
                ET.SubElement(c, "skipped", message="inputs and options unchanged since the last success")
        ET.indent(s)
        Path(junit_path).write_text(ET.tostring(s, encoding="unicode", xml_declaration=True) + "\n")


if __name__ == "__main__":   # one task, from run_task: JSON in on stdin, the Result as JSON out
    import furpipe  # noqa: F401 - registers the schema first
    from furpipe.alloc import tune_allocator
    tune_allocator()           # a process for one convert, as the command line's (furpipe.alloc)
    _spec = json.loads(sys.stdin.read())
    _res = run_task_here(Task(**_spec["task"]), _spec["out"], _spec["render"])
    sys.stdout.write("\n" + json.dumps(asdict(_res), default=str) + "\n")
    sys.stdout.flush()
    os._exit(0)      # skip library teardown: its only job is done, and one corrupts its heap at exit
