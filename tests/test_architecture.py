"""The package's shape: layers without cycles, the contract spelled in one module, small passes."""
from __future__ import annotations

import ast
import re
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "pipeline"


def _modules() -> dict[str, Path]:
    mods = {}
    for p in PKG.rglob("*.py"):
        parts = ["furpipe", *p.relative_to(PKG).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = p
    return mods


def import_graph() -> dict[str, set[str]]:
    """module -> modules of the package it imports, function-level imports included."""
    mods = _modules()
    graph = {m: set() for m in mods}
    for m, p in mods.items():
        is_pkg = p.name == "__init__.py"
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = m.split(".")
                if node.level:
                    base = base[: len(base) - node.level + (1 if is_pkg else 0)]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                names = [mod] + [f"{mod}.{a.name}" for a in node.names]
            else:
                continue
            for t in names:
                if t in mods and t != m and t != "furpipe" and not m.startswith(t + "."):
                    graph[m].add(t)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        x = stack.pop()
                        on.discard(x)
                        comp.append(x)
                        if x == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
            elif w not in index:
                index[w] = low[w] = counter[0]
                counter[0] += 1
                stack.append(w)
                on.add(w)
                work.append((w, iter(sorted(graph[w]))))
            elif w in on:
                low[v] = min(low[v], index[w])
    return out


def test_cycle_finder_finds_a_planted_cycle():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(g) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_in_the_package():
    g = import_graph()
    assert "furpipe.asset" in g["furpipe.preview.sceneview"]          # the graph sees real imports
    assert cycles(g) == []


# Folders are the stages. The base is the package's top-level modules (the contract and the
# shared primitives) and mesh/; each folder may import the base and the folders named here.
STAGES = {
    "base": set(),
    "ingest": set(),
    "furtex": set(),
    "convert": {"ingest", "furtex"},
    "preview": set(),
    "validate": {"preview", "furtex"},
    "fixtures": {"ingest", "furtex", "convert", "preview", "validate"},
    "bench": {"ingest", "furtex", "convert", "preview", "validate", "fixtures", "top"},
    "top": None,                    # the CLI and batch, over everything
}
TOP = {"furpipe.cli", "furpipe.batch", "furpipe.__main__"}


def stage_of(module: str) -> str:
    parts = module.split(".")
    if module in TOP or module == "furpipe":      # the package's __init__ is an entry point too
        return "top"
    if len(parts) == 1 or (parts[1] == "mesh") or (len(parts) == 2 and not (PKG / parts[1]).is_dir()):
        return "base"
    return parts[1]


def layer_violations(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    out = []
    for m, targets in graph.items():
        s = stage_of(m)
        allowed = STAGES[s]
        out += [(m, t) for t in sorted(targets)
                if allowed is not None and stage_of(t) not in ({s, "base"} | allowed)]
    return sorted(out)


def test_every_folder_is_a_stage():
    folders = {p.name for p in PKG.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    assert folders == set(STAGES) - {"base", "top"} | {"mesh"}


def test_layers_point_one_way():
    g = import_graph()
    assert layer_violations(g) == []
    planted = dict(g, **{"furpipe.preview.scene": g["furpipe.preview.scene"] | {"furpipe.validate.run"},
                         "furpipe.mesh.topology": {"furpipe.convert.clean"}})
    assert layer_violations(planted) == [("furpipe.mesh.topology", "furpipe.convert.clean"),
                                         ("furpipe.preview.scene", "furpipe.validate.run")]


def test_at_most_16_modules_at_the_top():
    top = sorted(p.name for p in PKG.glob("*.py"))
    assert len(top) <= 16, top


def test_no_function_over_80_lines_outside_bench():
    long = []
    for p in PKG.rglob("*.py"):
        if p.relative_to(PKG).parts[0] == "bench":
            continue
        for n in ast.walk(ast.parse(p.read_text())):
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno - n.lineno + 1 > 80:
                long.append((p.relative_to(PKG).as_posix(), n.name, n.end_lineno - n.lineno + 1))
    assert long == []


def test_one_module_reads_mesh_topology_from_usd():
    readers = sorted(p.relative_to(PKG).as_posix() for p in PKG.rglob("*.py")
                     if "GetFaceVertexIndicesAttr" in p.read_text() and p.relative_to(PKG).parts[0] != "bench")
    assert readers == ["mesh/usd.py"]


def test_the_contract_is_spelled_in_one_module():
    pat = re.compile(r"""["']fur:""")
    found = {p.relative_to(PKG).as_posix(): len(pat.findall(p.read_text()))
             for p in PKG.rglob("*.py") if p.name != "furapi.py"}
    total = sum(found.values())
    assert total <= 15, {k: v for k, v in found.items() if v}
    assert len(pat.findall((PKG / "furapi.py").read_text())) >= 20      # it is where the names went


def test_images_are_read_in_two_modules():
    readers = sorted(p.relative_to(PKG).as_posix() for p in PKG.rglob("*.py")
                     if "ImageInput.open" in p.read_text())
    assert readers == ["asset.py", "colour.py"]


def test_render_delegate_functions_are_short():
    tree = ast.parse((PKG / "preview" / "gl.py").read_text())
    long = [(n.name, n.end_lineno - n.lineno + 1) for n in ast.walk(tree)
            if isinstance(n, ast.FunctionDef) and n.end_lineno - n.lineno + 1 > 60]
    assert long == []
