"""The encoders of furpipe.encode, one per output context, on the corpus' hard characters."""
from __future__ import annotations

import json
import os
from xml.etree import ElementTree as ET

from furpipe import encode

HARD = "a\x00b\x01\x1b[31m\x7f\x85\u2028\u2029\u202e\u2066" + os.fsdecode(b"\xff") + "\ufffe<\"'&>"


def test_printable_makes_every_hidden_character_visible():
    s = encode.printable(HARD)
    assert s == "a\\x00b\\x01\\x1b[31m\\x7f\\x85\\u2028\\u2029\\u202e\\u2066\\xff\\ufffe<\"'&>"
    assert encode.printable("plain name é.obj") == "plain name é.obj"


def test_html_and_url_hold_no_markup_or_scheme():
    h = encode.html(HARD + "</script>")
    assert "<" not in h and ">" not in h and '"' not in h and "'" not in h and "\u2028" not in h
    assert encode.url("javascript:alert(1)/index.html") == "javascript%3Aalert%281%29/index.html"
    assert encode.url(os.fsdecode(b"a\xff") + "/b c?#") == "a%FF/b%20c%3F%23"
    assert encode.url("../x/index.html") == "../x/index.html"


def test_json_script_cannot_close_a_script_or_split_a_line():
    s = encode.json_script({"k": HARD + "</script><!--"})
    assert s.isascii() and "<" not in s and ">" not in s and "&" not in s and "\\u2028" in s
    assert json.loads(s) == {"k": HARD.replace(os.fsdecode(b"\xff"), "\\xff") + "</script><!--"}


def _strict(s: str):
    """json.loads that refuses NaN and Infinity, as a browser's JSON.parse does."""
    def refuse(c):
        raise ValueError(f"not JSON: {c}")
    return json.loads(s, parse_constant=refuse)


def test_json_reports_hold_no_nan_or_infinity():
    import numpy as np
    s = encode.json_text({"a": float("inf"), "b": [float("nan"), np.float32("-inf"), np.float64(2.5)], "c": 3},
                         default=float)
    assert _strict(s) == {"a": None, "b": [None, None, 2.5], "c": 3}


def test_inspect_json_of_a_mesh_with_no_st_area_is_strict_json(tmp_path):
    """Every st triangle of zero area: the coordinate quality has nothing to measure."""
    import subprocess
    import sys
    obj = tmp_path / "flat_st.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nvt 0.5 0.5\n"
                   "f 1/1 3/1 2/1\nf 1/1 4/1 3/1\nf 1/1 2/1 5/1\nf 2/1 3/1 5/1\nf 3/1 4/1 5/1\nf 4/1 1/1 5/1\n")
    r = subprocess.run([sys.executable, "-m", "furpipe", "inspect", str(obj), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    info = _strict(r.stdout)[0]
    assert info["uv"]["degenerate_share"] == 1.0


def test_xml_text_is_xml_1_0():
    el = ET.Element("testcase", name=encode.xml(HARD))
    el.text = encode.xml(HARD)
    back = ET.fromstring(ET.tostring(el, encoding="unicode").encode("utf-8"))
    assert back.get("name") == encode.printable(HARD)


def test_terminal_text_holds_no_escape_or_markup():
    t = encode.terminal(HARD + "[bold]x[/]")
    assert "\x1b" not in t and "\u202e" not in t and "\\[bold]" in t
