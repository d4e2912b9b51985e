"""furpipe validate: USD's validation framework with furpipe's rules."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest
from conftest import furpipe_cli

from furpipe.validate.run import validate_asset

ROOT = Path(__file__).resolve().parents[1]
BAD = ROOT / "samples" / "bad"
GOOD = ROOT / "samples" / "good"
EXPECTED = json.loads((BAD / "EXPECTED.json").read_text())


def cli(*args, cwd=None):
    return furpipe_cli("validate", *args, cwd=cwd)


def failing_rules(rep, strict=True):
    return {f.rule for f in rep.findings if f.severity in (("error", "warning") if strict else ("error",))}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_every_bad_sample_fails_only_its_rule(name):
    rep = validate_asset(BAD / name)
    assert failing_rules(rep) == {EXPECTED[name]}, [(f.rule, f.message) for f in rep.findings]


def test_every_furpipe_rule_has_a_bad_sample():
    from furpipe.validate.run import list_rules
    ours = {r["rule"] for r in list_rules() if r["from"] == "furpipe"}
    assert ours <= set(EXPECTED.values())


@pytest.mark.parametrize("path", [GOOD / "torus", GOOD / "torus_usdz.usdz"])
def test_good_samples_have_no_findings(path):
    rep = validate_asset(path)
    assert rep.findings == []
    assert cli(path).returncode == 0


def test_exit_codes_and_strict():
    assert cli(BAD / "wrong_dudv").returncode == 1
    warn_only = BAD / "degenerate_normals"
    assert cli(warn_only).returncode == 0
    assert cli(warn_only, "--strict").returncode == 1


def test_messages_name_the_attribute_and_expectation():
    rep = validate_asset(BAD / "shell_count_mismatch")
    f = rep.findings[0]
    assert f.site.endswith(".fur:shellCount") and "5" in f.message and "4 part" in f.message


def test_junit_has_one_case_per_rule(tmp_path):
    out = tmp_path / "r.xml"
    r = cli(GOOD / "torus", BAD / "negative_length", "--junit", out, "--json", tmp_path / "r.json")
    assert r.returncode == 1
    tree = ET.parse(out)
    suites = tree.getroot().findall("testsuite")
    assert len(suites) == 2
    baseline = [ln.split("\t")[0] for ln in (ROOT / "tests" / "data" / "rules_baseline.txt").read_text().splitlines()]
    for s in suites:
        names = [c.get("name") for c in s.findall("testcase")]
        assert sorted(names) == sorted(baseline) and len(names) == len(set(names))
    failed = [c.get("name") for c in suites[1].findall("testcase") if c.find("failure") is not None]
    assert failed == ["furpipe:AttributeRanges"]
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["ok"] is False and data["assets"][0]["ok"] is True


def test_list_rules_matches_baseline():
    r = cli("--list-rules")
    assert r.returncode == 0
    assert r.stdout == (ROOT / "tests" / "data" / "rules_baseline.txt").read_text()


def test_rules_registered_with_keyword():
    from pxr import UsdValidation

    from furpipe.validate.plugin import register
    from furpipe.validate.rules import RULES
    assert register() == "plugin"           # declared by schemas/usdplugin/plugInfo.json
    names = {m.name for m in UsdValidation.ValidationRegistry().GetValidatorMetadataForKeyword("furpipe")}
    assert names == {r.name for r in RULES} and len(names) == 22 and "furpipe:LodValid" in names


def test_absolute_texture_path_is_a_finding(tmp_path):
    from pxr import Sdf
    asset = tmp_path / "torus"
    shutil.copytree(GOOD / "torus", asset)
    layer = Sdf.Layer.FindOrOpen(str(asset / "fur.usda"))
    prim = layer.rootPrims[0].nameChildren[0]
    prim.attributes["fur:finTexture"].default = Sdf.AssetPath(str((asset / "textures" / "fins.exr").resolve()))
    layer.Save()
    rep = validate_asset(asset)
    assert failing_rules(rep) == {"furpipe:AssetPathInsidePackage"}
    assert "absolute" in rep.findings[0].message


@pytest.mark.parametrize("content,msg", [(b"not usd at all", "USD"), (b"", "USD"), (None, "no such file")])
def test_bad_input_is_exit_2(tmp_path, content, msg):
    p = tmp_path / "x.usda"
    if content is not None:
        p.write_bytes(content)
    r = cli(p)
    assert r.returncode == 2 and msg in r.stderr and "Traceback" not in r.stderr
    assert len([ln for ln in r.stderr.splitlines() if ln.startswith("furpipe")]) == 1


def test_corrupt_variants_are_findings_not_crashes(tmp_path):
    """Damage in ways no sample covers: the validator reports, never raises."""
    import numpy as np
    from pxr import Sdf, Vt
    asset = tmp_path / "torus"
    shutil.copytree(GOOD / "torus", asset)
    (asset / "textures" / "albedo.exr").write_bytes(b"\x76\x2f\x31\x01garbage")
    layer = Sdf.Layer.FindOrOpen(str(asset / "fins.usdc"))        # the fin arrays' layer
    prim = layer.rootPrims[0].nameChildren[0]
    prim.attributes["fur:finEdges"].default = Vt.Vec2iArray.FromNumpy(np.full((3, 2), -7, np.int32))
    layer.Save()
    rep = validate_asset(asset)
    rules = failing_rules(rep)
    assert {"furpipe:TextureReadable", "furpipe:FinEdgesValid", "furpipe:FinArrayLengths"} <= rules


def test_pre_commit_hook_blocks_a_bad_asset(tmp_path):
    import os
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    repo = tmp_path / "assets"
    repo.mkdir()
    run = lambda *a: subprocess.run(a, cwd=repo, capture_output=True, text=True, env=env)  # noqa: E731
    run("git", "init", "-q")
    shutil.copytree(GOOD / "torus", repo / "torus")
    run("git", "add", "-A")
    hook = ROOT / "ci" / "pre-commit-hook"
    assert run("bash", str(hook)).returncode == 0
    shutil.copytree(BAD / "negative_length", repo / "negative_length")
    run("git", "add", "-A")
    r = run("bash", str(hook))
    assert r.returncode == 1 and "AttributeRanges" in r.stdout


def test_rules_run_directly_give_the_same_findings(monkeypatch):
    """Where usd-core cannot register Python validators (before 26.05), furpipe validate runs
    the same rule functions itself: on every sample it finds exactly what the registry finds,
    and the report says how they ran."""
    from furpipe.validate import plugin
    samples = [p for p in sorted([*BAD.iterdir(), *GOOD.iterdir()]) if p.is_dir() or p.suffix == ".usdz"]
    via_registry = {p.name: validate_asset(p) for p in samples}
    monkeypatch.setattr(plugin, "can_register", lambda: False)
    for p in samples:
        direct = validate_asset(p)
        key = lambda r: sorted((f.rule, f.severity, f.site, f.message) for f in r.findings)  # noqa: E731
        assert key(direct) == key(via_registry[p.name]), p.name
        assert sorted(direct.rules) == sorted(via_registry[p.name].rules)
        assert "ran directly" in direct.extra.get("notes", [""])[0] or p.name == "broken_layer"


def test_plugin_info_is_current_and_a_pxr_only_program_finds_the_rules():
    """schemas/usdplugin/plugInfo.json is what RULES declare; with PXR_PLUGINPATH_NAME set to
    `furpipe plugin-path`, a program importing only pxr lists the rules, finds each bad
    sample's rule and nothing on the good ones."""
    import os

    from furpipe.validate.plugin import plugin_info, plugin_path
    assert json.loads((plugin_path() / "plugInfo.json").read_text()) == plugin_info()
    path = subprocess.run([sys.executable, "-m", "furpipe", "plugin-path"], capture_output=True, text=True).stdout.strip()
    assert Path(path) == plugin_path()
    code = f"""
import json, sys
from pathlib import Path
from pxr import Usd, UsdValidation as V
reg = V.ValidationRegistry()
names = sorted(m.name for m in reg.GetValidatorMetadataForKeyword("furpipe"))
assert "furpipe" not in sys.modules
vals = reg.GetOrLoadAllValidators()          # USD's and, loaded from the plugin, furpipe's
out = {{"names": names}}
for p in sorted(Path({str(BAD)!r}).iterdir()) + sorted(Path({str(GOOD)!r}).iterdir()):
    if not (p.is_dir() or p.suffix == ".usdz") or p.name == "broken_layer":
        continue
    root = p / (p.name + ".usda") if p.is_dir() else p
    errs = V.ValidationContext(vals).Validate(Usd.Stage.Open(str(root)))
    out[p.name] = sorted({{e.GetValidator().GetMetadata().name for e in errs
                          if e.GetType() == V.ValidationErrorType.Error or p.parent.name == "bad"}})
print(json.dumps(out))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/",
                       env={**os.environ, "PXR_PLUGINPATH_NAME": path})
    assert r.returncode == 0, r.stderr[-2000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    from furpipe.validate.rules import RULES
    assert got.pop("names") == sorted(x.name for x in RULES)
    for name, rule in EXPECTED.items():
        if name != "broken_layer":                  # LayersParse: furpipe validate's own, before USD's
            assert rule in got[name], (name, got[name])
    assert got["torus"] == [] and got["torus_usdz.usdz"] == []
    # ci/studio_checker.py, the example a studio copies: exit 1 with furpipe's finding, 0 when clean
    checker = [sys.executable, str(ROOT / "ci" / "studio_checker.py")]
    env = {**os.environ, "PXR_PLUGINPATH_NAME": path}
    bad = subprocess.run([*checker, str(BAD / "negative_length" / "negative_length.usda")], capture_output=True,
                         text=True, env=env, cwd="/")
    assert bad.returncode == 1 and "furpipe:AttributeRanges" in bad.stdout, bad.stdout + bad.stderr
    good = subprocess.run([*checker, str(GOOD / "torus" / "torus.usda")], capture_output=True, text=True, env=env, cwd="/")
    assert good.returncode == 0 and good.stdout == "", good.stdout + good.stderr
