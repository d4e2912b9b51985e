"""furpipe's rules as a UsdValidation plugin, for any checker built on USD's validation framework.

`schemas/usdplugin/plugInfo.json` declares a python plugin named `furpipe`. Its `Validators`
metadata gives each rule's doc, the keyword `furpipe`, and for prim rules the schema type
FurAPI. It includes the FurAPI schema's own plugInfo.json, so one folder registers both. With
`PXR_PLUGINPATH_NAME` holding that folder (`furpipe plugin-path` prints it), a program that
imports only pxr lists the rules. When one is first used, USD imports `furpipe`, whose
`__init__` registers their functions here by name. `furpipe validate` goes through the same
registration: one path, not two. `python -m furpipe.validate.plugin` rewrites the plugInfo.json
from RULES, and a test checks that it is current.

usd-core before 26.05 cannot register validators written in Python, and usd-core before 24.11
has no pxr.UsdValidation. There `furpipe validate` runs the same rule functions directly
(`direct_findings`), each call guarded the same way (`_guarded`), and says so.
"""
from __future__ import annotations

import json
import traceback
from importlib import resources
from pathlib import Path

from ..schema import TYPE_NAME
from .findings import Finding
from .rules import KEYWORD, RULES, Rule

PLUGIN = KEYWORD                     # a plugin validator is named "plugin:validator"


def plugin_path() -> Path:
    """The folder to put on PXR_PLUGINPATH_NAME: furpipe's validators and the FurAPI schema."""
    return Path(str(resources.files("furpipe.schemas"))) / "usdplugin"


def usd_validation():
    """pxr.UsdValidation, or None where this usd-core has none (before 24.11)."""
    try:
        from pxr import UsdValidation
    except ImportError:
        return None
    return UsdValidation


def can_register() -> bool:
    """True where this usd-core registers validators written in Python (26.05 and later)."""
    V = usd_validation()
    return V is not None and hasattr(V.ValidationRegistry, "RegisterPluginPrimValidator")


def plugin_info() -> dict:
    """The plugInfo.json of the plugin, from RULES (the one declaration of each rule)."""
    validators = {"keywords": [KEYWORD]}
    for r in RULES:
        validators[r.name.split(":", 1)[1]] = {"doc": r.doc, **({"schemaTypes": [TYPE_NAME]} if r.kind == "prim" else {})}
    return {"Includes": ["../"],
            "Plugins": [{"Type": "python", "Name": PLUGIN, "Info": {"Validators": validators}}]}


def write_plugin_info(folder: Path | None = None) -> Path:
    folder = Path(folder) if folder else Path(__file__).resolve().parents[2] / "schemas" / "usdplugin"
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / "plugInfo.json"
    out.write_text(json.dumps(plugin_info(), indent=4, sort_keys=True) + "\n")
    return out


def _guarded(r: Rule, obj) -> list[tuple]:
    """r's findings on a prim or a layer as (message, site); a rule that raises is a finding,
    never a crash."""
    try:
        return list(r.fn(obj))
    except Exception as e:  # noqa: BLE001 - a broken rule is a finding
        where = obj.GetPath() if r.kind == "prim" else obj.identifier
        line = traceback.extract_tb(e.__traceback__)[-1].lineno
        return [(f"rule failed on {where}: {type(e).__name__}: {e} ({line})",
                 obj.GetPath() if r.kind == "prim" else "/")]


def task(r: Rule):
    """The UsdValidation task function of a rule: its findings as ValidationErrors."""
    from pxr import Sdf
    V = usd_validation()
    etype = V.ValidationErrorType.Error if r.severity == "error" else V.ValidationErrorType.Warn
    short = r.name.split(":", 1)[1]

    def prim_task(prim, time_range=None):
        return [V.ValidationError(short, etype, [V.ValidationErrorSite(prim.GetStage(), Sdf.Path(str(site)))], msg)
                for msg, site in _guarded(r, prim)]

    def layer_task(layer):
        return [V.ValidationError(short, etype, [V.ValidationErrorSite(layer, Sdf.Path(str(site)))], msg)
                for msg, site in _guarded(r, layer)]
    return prim_task if r.kind == "prim" else layer_task


def register() -> str:
    """Register furpipe's rules with USD's validation registry, once per process. Returns how:
    'plugin' (declared by plugInfo.json, functions registered by name), 'explicit' (the
    registry was built before the plugin could be declared, so full metadata is given), or
    'direct' (this usd-core cannot register Python validators: run them with direct_findings)."""
    if not can_register():
        return "direct"
    from pxr import Plug
    V = usd_validation()
    Plug.Registry().RegisterPlugins(str(plugin_path()))     # a no-op once on PXR_PLUGINPATH_NAME
    reg = V.ValidationRegistry()
    how = "plugin"
    declared = {m.name for m in reg.GetValidatorMetadataForPlugin(PLUGIN)}
    for r in RULES:
        if reg.HasValidator(r.name):
            continue
        if r.name in declared:
            (reg.RegisterPluginPrimValidator if r.kind == "prim" else reg.RegisterPluginLayerValidator)(r.name, task(r))
        else:
            how = "explicit"
            md = V.ValidatorMetadata(name=r.name, doc=r.doc, keywords=[KEYWORD],
                                     schemaTypes=[TYPE_NAME] if r.kind == "prim" else [])
            (reg.RegisterPrimValidator if r.kind == "prim" else reg.RegisterLayerValidator)(md, task(r))
    return how


def _site(stage, layer, path: str) -> str:
    """The site string furpipe's reports give (validate.run._site of the same error)."""
    from pxr import Sdf
    p = Sdf.Path(str(path))
    if layer is not None:
        return layer.identifier
    if p.IsPropertyPath() and stage.GetPropertyAtPath(p):
        return str(p)
    if p.IsPrimPath() and stage.GetPrimAtPath(p):
        return str(p)
    return ""


def direct_findings(stage) -> list[Finding]:
    """Every rule run directly: prim rules on each prim with FurAPI applied, layer rules on each
    layer the stage uses, as the registry runs them."""
    out = []
    prims = [p for p in stage.Traverse() if _has_fur_api(p)]
    layers = stage.GetUsedLayers()
    for r in RULES:
        for obj in (prims if r.kind == "prim" else layers):
            for msg, site in _guarded(r, obj):
                out.append(Finding(r.name, r.severity, _site(stage, None if r.kind == "prim" else obj, site), msg))
    return out


def _has_fur_api(prim) -> bool:
    """FurAPI is in the prim's apiSchemas, whatever its type (FurApiOnMesh judges that)."""
    op = prim.GetMetadata("apiSchemas")
    return op is not None and "FurAPI" in op.GetAppliedItems()


if __name__ == "__main__":      # python -m furpipe.validate.plugin: rewrite schemas/usdplugin/plugInfo.json
    print("wrote", write_plugin_info())
