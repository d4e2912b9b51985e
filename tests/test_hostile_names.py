"""Hostile names: every string furpipe writes into a page, a script or a report is inert there.

Each name of the corpus is a folder (and a file) a studio could make. Through convert, validate
--html --web --junit --json, batch and view --web: no script of the corpus runs in headless
Chromium and every page still draws; every JUnit report parses as XML 1.0 and every JSON report
as JSON; no raw control character reaches the terminal. What USD and OpenImageIO cannot open
(a control character, bytes that are not UTF-8) is refused with exit 2 and one line naming it.
"""
from __future__ import annotations

import json
import os
import re
from pathlib import Path
from urllib.parse import unquote, urlparse
from xml.etree import ElementTree as ET

import pytest
from conftest import furpipe_cli

pytest.importorskip("playwright.sync_api")
from furpipe.bench import browser  # noqa: E402

pytestmark = [pytest.mark.slow,     # a convert, a validate, a batch and two browser pages per name
              pytest.mark.skipif(browser.chromium() is None, reason="no chromium here (.ci/run installs it)")]

# key: (folders, file stem, refused?). File names cannot hold "/": a closing tag spans folders.
CORPUS = {
    "quotes": (["q\"'`"], "it's \"x\"", False),
    "markup": (["<img src=x onerror=alert(1)>"], "<svg onload=alert(2)>", False),
    "script_end": (["x<", "script><script>alert(3)<", "script>"], "s", False),
    "js_line_terminators": (["a\u2028alert(4)//\u2029b"], "\u2028alert(5)", False),
    "bidi": (["\u202egpj.exe"], "\u2066b\u2069\u200f", False),
    "very_long": (["\u00e9" * 120], "x" * 200, False),
    "javascript_url": (["javascript:alert(6)"], "javascript:alert(7)", False),
    "comment_and_cdata": (["]]><!--"], "--><!--", False),
    "template": (["${alert(8)}"], "`${alert(9)}`", False),
    "entities": (["&lt;&#x3c;"], "&amp;", False),
    "newlines": (["n"], "line\r\nbreak", True),
    "escape_sequence": (["\x1b]0;pwned\x07\x1b[31m"], "c", True),
    "not_utf8": ([os.fsdecode(b"\xff\xfe-bytes")], os.fsdecode(b"m\xe9"), True),
}
XML_BAD = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
TINY = ("--set", "hairs=400", "--set", "resolution=32", "--set", "shells=4")


@pytest.fixture(scope="module")
def chrome():
    with browser.launch() as b:
        yield b


def _terminal_safe(r):
    text = r.stdout + r.stderr
    assert "Traceback" not in text and "internal error" not in text, text[-2000:]
    assert not re.search("[\x00-\x08\x0b-\x1f\x7f\u2028\u2029\u202a-\u202e\u2066-\u2069]", text), repr(text[-500:])


def _reports_parse(folder: Path):
    for x in folder.rglob("*.xml"):
        text = x.read_text(encoding="utf-8")
        assert not XML_BAD.search(text), x
        ET.fromstring(text.encode("utf-8"))             # expat: well-formed XML 1.0
    for j in folder.rglob("*.json"):
        data = json.loads(j.read_text(encoding="utf-8"))
        json.dumps(data, ensure_ascii=False).encode("utf-8")   # every string valid Unicode


def _open(chrome, page: Path, viewer: bool):
    p = browser.Page(chrome, page, (320, 240), viewer=viewer)
    return p


@pytest.mark.parametrize("key", sorted(CORPUS))
def test_hostile_names_stay_inert(chrome, tmp_path, key):
    from furpipe.fixtures.shapes import torus, write_obj
    folders, stem, refused = CORPUS[key]
    src = tmp_path.joinpath("in", *folders)
    src.mkdir(parents=True)
    obj = src / f"{stem}.obj"
    write_obj(torus(10, 5, name="t"), obj)
    out = tmp_path.joinpath("out", *folders)
    r = furpipe_cli("convert", obj, "-o", out, *TINY)
    _terminal_safe(r)
    if refused:
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2 and len(lines) == 1 and "cannot open a path that holds" in lines[0], r.stderr
        assert not out.exists() or not any(out.iterdir())
        # in a batch it is one failed task, named in reports that still parse and a page that draws
        rep = tmp_path / "rep"
        rep.mkdir()
        r = furpipe_cli("batch", "convert", src, "-o", tmp_path / "b", "--jobs", "1",
                        "--json", rep / "b.json", "--junit", rep / "b.xml", "--html", rep / "b.html")
        _terminal_safe(r)
        assert r.returncode == 1 and json.loads((rep / "b.json").read_text())["summary"]["failed"] == 1
        assert "cannot open a path that holds" in (rep / "b.xml").read_text()
        _reports_parse(rep)
        p = _open(chrome, rep / "b.html", False)
        try:
            assert p.dialogs == [] and p.errors == [] and "cannot open a path" in p.evaluate("document.body.innerText")
        finally:
            p.close()
        return
    assert r.returncode == 0, r.stderr
    asset = next(p for p in out.iterdir() if p.is_dir())
    rep = tmp_path.joinpath("rep", *folders)
    rep.mkdir(parents=True)
    r = furpipe_cli("validate", asset, "--html", rep / "r.html", "--web", "--junit", rep / "r.xml", "--json", rep / "r.json")
    _terminal_safe(r)
    assert r.returncode == 0, r.stdout + r.stderr
    r = furpipe_cli("view", asset, "--web", rep / "web")
    _terminal_safe(r)
    assert r.returncode == 0, r.stderr
    r = furpipe_cli("batch", "convert", src, "-o", tmp_path.joinpath("b", *folders), "--jobs", "1",
                    "--json", rep / "b.json", "--junit", rep / "b.xml", "--html", rep / "b.html")
    _terminal_safe(r)
    assert r.returncode == 0, r.stdout + r.stderr
    _reports_parse(rep)
    # the pages: no script of the corpus runs, each draws, the review page's link reaches its viewer
    viewer = _open(chrome, rep / "web" / "index.html", True)
    try:
        assert viewer.dialogs == [] and viewer.errors == []
        assert viewer.evaluate("furpipeViewer.framesDrawn") >= 1
    finally:
        viewer.close()
    for page in (rep / "r.html", rep / "b.html"):
        p = _open(chrome, page, False)
        try:
            assert p.dialogs == [] and p.errors == []
            assert p.evaluate("document.querySelectorAll('section.asset').length") == 1
            assert p.evaluate("JSON.parse(document.getElementById('report-data').textContent).assets.length") == 1
            href = p.evaluate("(document.querySelector('a.viewer') || {}).href || null")
            if page.name == "r.html":
                target = Path(unquote(urlparse(href).path, errors="surrogateescape"))
                assert urlparse(href).scheme == "file" and target.is_file(), href
        finally:
            p.close()


INSIDE = "./<img src=x onerror=alert(10)>\u2028</script><script>alert(11)</script>\u202e]]>/shells.exr"


def test_hostile_names_inside_an_asset(chrome, tmp_path):
    """USD restricts prim names, not asset paths or metadata strings: a texture path and a
    provenance string of the corpus reach the findings, and stay inert in every report."""
    import shutil

    from pxr import Sdf
    root = Path(__file__).resolve().parents[1]
    asset = tmp_path / "torus"
    shutil.copytree(root / "samples" / "good" / "torus", asset)
    layer = Sdf.Layer.FindOrOpen(str(asset / "fur.usda"))
    prim = layer.rootPrims[0].nameChildren[0]
    prim.attributes["fur:shellTexture"].default = Sdf.AssetPath(INSIDE)
    layer.Save()
    top = Sdf.Layer.FindOrOpen(str(asset / "torus.usda"))
    top.customLayerData = {"furpipe": json.dumps({"source": "<script>alert(12)</script>\u2028", "tile_size": 0.1})}
    top.documentation = "</script><script>alert(13)</script>"
    top.Save()
    rep = tmp_path / "rep"
    rep.mkdir()
    r = furpipe_cli("validate", asset, "--html", rep / "r.html", "--web", "--junit", rep / "r.xml", "--json", rep / "r.json")
    _terminal_safe(r)
    assert r.returncode == 1 and "onerror=alert(10)>\\u2028</script>" in r.stdout, r.stdout   # named, visibly
    _reports_parse(rep)
    findings = json.loads((rep / "r.json").read_text())["assets"][0]["findings"]
    assert any(INSIDE[2:] in f["message"] for f in findings)          # the JSON keeps the path exactly
    p = _open(chrome, rep / "r.html", False)
    try:
        assert p.dialogs == [] and p.errors == []
        assert "alert(10)" in p.evaluate("document.body.innerText")       # shown as text, not run
    finally:
        p.close()
