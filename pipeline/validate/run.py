"""Run USD's validators and furpipe's together on an asset; findings as data; JSON and JUnit."""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from .. import encode
from .. import furapi as fa
from ..asset import asset_root, fur_prims, open_asset
from .findings import Finding
from . import plugin
from .rules import CACHE, KEYWORD, RULES, RUN, broken_layers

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


@dataclass(frozen=True)
class Validators:
    """What validate runs: USD's validators and furpipe's (each sorted by name), how furpipe's
    run (plugin.register's answer; 'direct': `fur` is empty and validate_asset runs them with
    plugin.direct_findings), and notes on what this usd-core cannot do (reports carry them)."""

    usd: list
    fur: list
    how: str
    notes: tuple


SDR_RULE = "usdShadeValidators:ShaderSdrCompliance"


def all_validators() -> Validators:
    from pxr import Usd
    version = ".".join(map(str, Usd.GetVersion()[1:]))
    how = plugin.register()
    notes = [DIRECT_NOTE.format(version=version)] if how == "direct" else []
    V = plugin.usd_validation()
    if V is None:
        notes.append(f"usd-core {version} has no pxr.UsdValidation (25.2 and later do): USD's own validators "
                     "did not run (usdchecker runs its older checks)")
        return Validators([], [], how, tuple(notes))
    reg = V.ValidationRegistry()
    ours = {r.name for r in RULES}
    names = sorted(m.name for m in reg.GetAllValidatorMetadata() if not m.isSuite)
    names = [n for n in names if n not in ours and not n.startswith(KEYWORD + ":")]
    if SDR_RULE in names and not _sdr_knows_preview_surface():
        names.remove(SDR_RULE)
        notes.append(f"usd-core {version} has no UsdPreviewSurface shader definition (its shaderDefs.usda is "
                     f"missing), so {SDR_RULE} would fail every asset: it did not run")
    usd, missing = _load(reg, names)
    if missing:
        notes.append(f"usd-core {version} could not load {len(missing)} of USD's validators (their plugin "
                     f"libraries are missing from it; first: {missing[0]}): they did not run")
    fur = [] if how == "direct" else reg.GetOrLoadValidatorsByName(sorted(ours))
    key = lambda v: v.GetMetadata().name  # noqa: E731
    return Validators(sorted(usd, key=key), sorted(fur, key=key), how, tuple(notes))


def _load(reg, names: list[str]) -> tuple[list, list[str]]:
    """(the validators that load, the names of those whose plugin fails to load): some
    usd-core wheels (25.2, 25.5) ship validator plugins whose libraries are missing."""
    from pxr import Tf
    try:
        return list(reg.GetOrLoadValidatorsByName(names)), []
    except Tf.ErrorException:
        pass
    got, missing = [], []
    for n in names:
        try:
            got += list(reg.GetOrLoadValidatorsByName([n]))
        except Tf.ErrorException:
            missing.append(n)
    return got, missing


def _sdr_knows_preview_surface() -> bool:
    """Some usd-core wheels ship without usdShaders' shaderDefs.usda (25.11: Sdr then raises)."""
    from pxr import Sdr, Tf
    try:
        reg = Sdr.Registry()
        get = getattr(reg, "GetShaderNodeByIdentifier", None) or getattr(reg, "GetNodeByIdentifier")
        return get("UsdPreviewSurface") is not None
    except Tf.ErrorException:
        return False


DIRECT_NOTE = ("usd-core {version} cannot register validators written in Python (26.05 and later can): "
               "furpipe's rules ran directly, through the same functions")


def list_rules(render: bool = False) -> list[dict]:
    vs = all_validators()
    usd, fur, how = vs.usd, vs.fur, vs.how
    doc = lambda v: (v.GetMetadata().doc or "").strip().splitlines()[0] if v.GetMetadata().doc else ""  # noqa: E731
    rows = [{"rule": v.GetMetadata().name, "doc": doc(v), "from": "usd"} for v in usd]
    rows += ([{"rule": r.name, "doc": r.doc, "from": "furpipe"} for r in sorted(RULES, key=lambda r: r.name)]
             if how == "direct" else [{"rule": v.GetMetadata().name, "doc": doc(v), "from": "furpipe"} for v in fur])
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
    vs = all_validators()
    usd, fur, how = vs.usd, vs.fur, vs.how
    CACHE.clear()
    RUN["root"] = asset_root(stage)
    rep = AssetReport(str(root), rules=[v.GetMetadata().name for v in usd + fur])
    if how == "direct":
        rep.rules += sorted(r.name for r in RULES)
    if vs.notes:
        rep.extra["notes"] = list(vs.notes)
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
        errs = _run_guarded(vals, stage, rep) if vals else []
        if label == "furpipe rules" and how == "direct":
            rep.findings += plugin.direct_findings(stage)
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
