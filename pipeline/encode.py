"""One encoder per output context: HTML, JSON inside HTML, JavaScript files, XML 1.0, JSON
reports and the terminal.

furpipe chooses few of the names that reach its outputs. Folder and file names, asset paths
inside layers and the messages that quote them come from many hands, and others open the pages,
viewers and CI reports furpipe writes. Every writer encodes each string for the context it lands
in with a function from here. Nothing is concatenated into code, and nothing goes into a comment.

`printable` is the shared first step wherever a person reads the text. It makes visible what
they could not see, and what could reorder or restyle what follows: bytes of a file name that
are not UTF-8 (which Python keeps as lone surrogates), control characters, line and paragraph
separators, and bidi controls. All become backslash escapes.
"""
from __future__ import annotations

import html as _html
import json
import math
import numbers
import os
import re
from urllib.parse import quote

# C0 and C1 controls, DEL, the JS line and paragraph separators, bidi embeddings, overrides and
# isolates, the marks that steer them, lone surrogates (undecodable file-name bytes), and the two
# non-characters XML 1.0 forbids
_HIDDEN = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\u200e\u200f\u061c\u202a-\u202e\u2066-\u2069"
                     "\ud800-\udfff\ufffe\uffff]")


def _visible(m: re.Match) -> str:
    c = ord(m.group(0))
    if 0xDC80 <= c <= 0xDCFF:            # os.fsdecode's stand-in for the byte c - 0xDC00
        return f"\\x{c - 0xDC00:02x}"
    return f"\\x{c:02x}" if c < 0x100 else f"\\u{c:04x}"


def printable(s) -> str:
    """str(s) as one line a person can read safely: hidden characters become \\xNN or \\uNNNN
    (a file name's undecodable byte shows as that byte). Plain text is unchanged."""
    s = str(s)
    return _HIDDEN.sub(_visible, s) if _HIDDEN.search(s) else s


def html(s) -> str:
    """Text for HTML element content or a quoted attribute value."""
    return _html.escape(printable(s), quote=True)


def url(relative: str) -> str:
    """A relative link (href or src) to a path, percent-encoded segment by segment from its
    bytes: a colon is %3A, so no segment reads as a scheme (javascript:), and no ? or # starts
    a query or a fragment."""
    return "/".join(quote(os.fsencode(p), safe="") for p in str(relative).replace(os.sep, "/").split("/"))


def _clean(obj):
    """obj with every string (keys too) made valid Unicode: lone surrogates become \\xNN text;
    a number that is not finite becomes None (JSON has no NaN or Infinity: a strict parser, a
    browser's among them, refuses Python's spelling of them)."""
    if isinstance(obj, numbers.Real) and not isinstance(obj, numbers.Integral) and not math.isfinite(obj):
        return None
    if isinstance(obj, str):
        return re.sub("[\ud800-\udfff]", _visible, obj)
    if isinstance(obj, dict):
        return {_clean(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def json_text(obj, **kw) -> str:
    """A JSON document (a report): ASCII, valid Unicode in every string, any JSON parser reads it."""
    return json.dumps(_clean(obj), ensure_ascii=True, allow_nan=False, **kw)


def json_script(obj, **kw) -> str:
    """JSON for a <script> element, or a JavaScript value in a .js file. It is ASCII, and
    U+2028/U+2029 are escaped, so no line terminator splits it. `<`, `>` and `&` are \\u
    escapes, so no `</script>` or `<!--` is ever in it."""
    s = json_text(obj, **kw)
    return s.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def xml(s) -> str:
    """Text for an XML 1.0 element or attribute, before ElementTree escapes & < > and quotes:
    characters XML 1.0 cannot hold (controls, lone surrogates, U+FFFE/U+FFFF) become visible."""
    return printable(s)


def terminal(s) -> str:
    """Text for rich's console: printable (no escape sequence reaches the terminal), and its
    markup escaped."""
    from rich.markup import escape
    return escape(printable(s))
