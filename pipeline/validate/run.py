"""Run USD's validators and furpipe's together on an asset; findings as data; JSON and JUnit."""
from __future__ import annotations

import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from .. import encode
from .. import furapi as fa
from ..asset import asset_root, fur_prims, open_asset
from .findings import Finding
from .rules import CACHE, KEYWORD, RULES, RUN, Rule, broken_layers

LAYERS_RULE = f"{KEYWORD}:LayersParse"     # checked before the registered validators run

SEVERITY = {"Error": "error", "Warn": "warning", "Info": "info", "None": "none"}


@dataclass
class AssetReport:
    asset: str
    findings: list[Finding] = field(default_factory=list)
    rules: list[str] = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    def errors(self, strict: bool = False) -> list[Finding]:
        bad = ("error", "warning") if strict else ("error",)
        return [f for f in self.findings if f.severity in bad]

    def as_dict(self) -> dict:
        return {"asset": self.asset, "ok": not self.errors(), "findings": [asdict(f) for f in self.findings],
                "timings": self.timings, "rules": self.rules, **self.extra}


def _wrap(r: Rule):
    from pxr import Sdf, UsdValidation as V
    etype = V.ValidationErrorType.Error if r.severity == "error" else V.ValidationErrorType.Warn
    short = r.name.split(":", 1)[1]

    def prim_task(prim, time_range=None):
        try:
            found = r.fn(prim)
        except Exception as e:  # noqa: BLE001 - a broken rule is a finding, never a crash
            found = [(f"rule failed on {prim.GetPath()}: {type(e).__name__}: {e} "
                      f"({traceback.extract_tb(e.__traceback__)[-1].lineno})", prim.GetPath())]
        return [V.ValidationError(short, etype, [V.ValidationErrorSite(prim.GetStage(), Sdf.Path(site))], msg)
                for msg, site in found]

    def layer_task(layer):
        try:
            found = r.fn(layer)
        except Exception as e:  # noqa: BLE001
            found = [(f"rule failed on {layer.identifier}: {type(e).__name__}: {e}", Sdf.Path.absoluteRootPath)]
        return [V.ValidationError(short, etype, [V.ValidationErrorSite(layer, Sdf.Path(site))], msg)
                for msg, site in found]
    return prim_task if r.kind == "prim" else layer_task


def register_rules() -> None:
    """Register furpipe's rules with USD's validation registry (once per process)."""
    from pxr import UsdValidation as V

    from ..schema import TYPE_NAME, require_schema
    require_schema()
    reg = V.ValidationRegistry()
    for r in RULES:
        if reg.HasValidator(r.name):
            continue
        md = V.ValidatorMetadata(name=r.name, doc=r.doc, keywords=[KEYWORD],
                                 schemaTypes=[TYPE_NAME] if r.kind == "prim" else [])
        if r.kind == "prim":
            reg.RegisterPrimValidator(md, _wrap(r))
        else:
            reg.RegisterLayerValidator(md, _wrap(r))


def all_validators():
    """(USD's built-in validators, furpipe's), each sorted by name."""
    from pxr import UsdValidation as V
    register_rules()
    vals = V.ValidationRegistry().GetOrLoadAllValidators()
    ours = {r.name for r in RULES}
    usd = sorted((v for v in vals if v.GetMetadata().name not in ours), key=lambda v: v.GetMetadata().name)
    fur = sorted((v for v in vals if v.GetMetadata().name in ours), key=lambda v: v.GetMetadata().name)
    return usd, fur


def list_rules(render: bool = False) -> list[dict]:
    usd, fur = all_validators()
    rows = [{"rule": v.GetMetadata().name, "doc": (v.GetMetadata().doc or "").strip().splitlines()[0]
             if v.GetMetadata().doc else "", "from": "furpipe" if v in fur else "usd"} for v in usd + fur]
    rows.append({"rule": LAYERS_RULE, "doc": "Every layer the asset uses (sublayers, references, payloads) parses.",
                 "from": "furpipe"})
    if render:
        from .render import RENDER_RULES
        rows += [{"rule": k, "doc": v, "from": "furpipe"} for k, v in RENDER_RULES.items()]
    return rows


def _site(err) -> str:
    for s in err.GetSites():
        if s.IsProperty():
            return str(s.GetProperty().GetPath())
        if s.IsPrim():
            return str(s.GetPrim().GetPath())
        if s.GetLayer():
            return s.GetLayer().identifier
    return ""


def validate_asset(path: str | Path, render_dir: Path | None = None) -> AssetReport:
    """Validate one asset with USD's validators and furpipe's rules (and, with render_dir, the
    render checks, whose views and contact sheet go to render_dir/NAME/)."""
    t0 = time.perf_counter()
    root, stage = open_asset(path)
    t_open = time.perf_counter() - t0
    usd, fur = all_validators()
    CACHE.clear()
    RUN["root"] = asset_root(stage)
    rep = AssetReport(str(root), rules=[v.GetMetadata().name for v in usd + fur])
    rep.timings["open"] = t_open
    rep.rules.append(LAYERS_RULE)
    broken = broken_layers(stage.GetRootLayer())
    if broken:
        # USD's validators raise on a layer that does not parse; report it and stop here
        rep.findings += [Finding(LAYERS_RULE, "error", path, f"layer @{path}@ does not parse: {why}")
                         for path, why in broken]
        RUN.clear()
        return rep
    for label, vals in (("usd validators", usd), ("furpipe rules", fur)):
        t0 = time.perf_counter()
        errs = _run_guarded(vals, stage, rep)
        rep.timings[label] = time.perf_counter() - t0
        for e in errs:
            sev = SEVERITY.get(str(e.GetType()).split(".")[-1], "error")
            if sev == "none":
                continue
            v = e.GetValidator()
            rid = v.GetMetadata().name if v else str(e.GetName())
            rep.findings.append(Finding(rid, sev, _site(e), e.GetMessage()))
    rep.extra["figures"] = _figures(stage)
    CACHE.clear()
    RUN.clear()
    if render_dir is not None:
        from .render import RENDER_RULES, render_checks
        t0 = time.perf_counter()
        found, images = render_checks(root, Path(render_dir) / root.stem)
        rep.timings["render checks"] = time.perf_counter() - t0
        rep.findings += found
        rep.rules += list(RENDER_RULES)
        rep.extra["images"] = [str(p) for p in images]
    rep.findings.sort(key=lambda f: (f.rule, f.site, f.message))
    return rep


def _figures(stage) -> dict:
    """Key figures of an asset for reports: faces, fins, shells, texture sizes."""
    from pxr import UsdGeom
    faces = fins = 0
    shells, sizes = None, {}
    for p in fur_prims(stage):
        faces += len(UsdGeom.Mesh(p).GetFaceVertexCountsAttr().Get() or [])
        fins += len(fa.authored(p, fa.FIN_EDGES) or [])
        sc = fa.authored(p, fa.SHELL_COUNT)
        shells = shells if sc is None else sc
        for n in fa.TEXTURES:
            path = fa.texture_path(p, n)
            if path:
                t = CACHE.get(path)
                if t.ok and t.parts:
                    h, w = t.parts[0][2].shape[:2]
                    sizes[n.split(":")[1]] = f"{w}x{h}" + (f" x {len(t.parts)}" if len(t.parts) > 1 else "")
    return {"faces": faces, "fins": fins, "shell count": shells, **sizes}


def _run_guarded(vals, stage, rep: AssetReport) -> list:
    """All validators in one context; if USD raises, each on its own, a raise being a finding."""
    from pxr import Tf, UsdValidation as V
    try:
        return list(V.ValidationContext(vals).Validate(stage))
    except Tf.ErrorException:
        pass
    errs = []
    for v in vals:
        try:
            errs += list(V.ValidationContext([v]).Validate(stage))
        except Tf.ErrorException as e:
            from ..errors import safe_message
            rep.findings.append(Finding(v.GetMetadata().name, "error", "",
                                        f"the validator could not run: {safe_message(e)}"))
    return errs


def write_json(reports: list[AssetReport], path: Path, strict: bool) -> None:
    data = {"strict": strict, "ok": all(not r.errors(strict) for r in reports),
            "assets": [r.as_dict() for r in reports]}
    Path(path).write_text(encode.json_text(data, indent=2, default=str) + "\n")


def junit_xml(reports: list[AssetReport], strict: bool) -> str:
    """JUnit XML: a suite per asset, a case per rule, a failure per failing rule."""
    suites = ET.Element("testsuites", name="furpipe validate")
    for r in reports:
        failing = {}
        for f in r.findings:
            if f.severity == "error" or (strict and f.severity == "warning"):
                failing.setdefault(f.rule, []).append(f)
        x = encode.xml
        s = ET.SubElement(suites, "testsuite", name=x(r.asset), tests=str(len(r.rules)), failures=str(len(failing)),
                          errors="0", time=f"{sum(r.timings.values()):.3f}")
        for rid in r.rules:
            c = ET.SubElement(s, "testcase", classname=x(f"furpipe.validate.{Path(r.asset).stem}"), name=x(rid))
            if rid in failing:
                fs = failing[rid]
                el = ET.SubElement(c, "failure", message=x(fs[0].message[:500]), type=x(fs[0].severity))
                el.text = "\n".join(x(f"{f.site}: {f.message}") for f in fs)
            warns = [f for f in r.findings if f.rule == rid and f.severity == "warning" and rid not in failing]
            if warns:
                ET.SubElement(c, "system-out").text = "\n".join(x(f"warning: {f.site}: {f.message}") for f in warns)
    ET.indent(suites)
    return ET.tostring(suites, encoding="unicode", xml_declaration=True) + "\n"
