"""A strict, vectorized Wavefront OBJ reader.

Why our own and not pymeshlab's: pymeshlab silently drops vertices with NaN coordinates and
faces with out-of-range indices (measured), and it loses the authored `vt` indices that carry
the UV seams. This reader keeps both and refuses bad files with a message naming the cause.
It works on the file's bytes with numpy: no Python loop over lines, vertices or faces.
"""
from __future__ import annotations

import mmap
import os
import re
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..alloc import release_free
from ..errors import InputError
from ..limits import check_counts
from ..mesh.topology import triangulate_polygons
from .numbers import parse_floats, read_text

_SP, _NL, _SLASH = 32, 10, ord("/")


def _select_lines(buf: np.ndarray, starts, ends, sel, skip: int) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate the selected lines, each ending in '\\n', with their keyword blanked.

    Returns the bytes (uint8) and the start offset of each line in them. Only byte-wide masks
    and per-line arrays are built (a byte-level int64 index would cost 8 bytes per file byte).
    """
    lens = ends - starts + 1                       # with the newline
    any_on = bool(sel.any())
    i0, i1 = (int(np.argmax(sel)), len(sel) - int(np.argmax(sel[::-1]))) if any_on else (0, 0)
    # the mask spans the selected lines' block only (a file's v, vt and f records mostly come in
    # blocks): 0.45x the file's size for the v records of a 1M-face file, not 1x
    lo = int(starts[i0]) if any_on else 0
    if any_on and sel[i0:i1].all():                # one block: a copy of it, not a gather by a mask
        sub = buf[lo:int(ends[i1 - 1]) + 1].copy()
    else:
        mask = np.repeat(sel[i0:i1], lens[i0:i1])
        sub = buf[lo:lo + mask.size][mask]
    sel_lens = lens[sel]
    sub_starts = np.zeros(len(sel_lens), np.int64)
    np.cumsum(sel_lens[:-1], out=sub_starts[1:])
    for k in range(skip):                          # blank the keyword ("v", "vt", "f")
        sub[sub_starts + k] = _SP
    return sub, sub_starts


def _token_mask(sep_mask: np.ndarray) -> np.ndarray:
    """(len,) bool: True where a token starts (a non-separator after a separator or at 0)."""
    tok = np.empty(len(sep_mask), bool)
    tok[0] = not sep_mask[0]
    np.greater(sep_mask[:-1], sep_mask[1:], out=tok[1:])     # sep then non-sep
    return tok


def _per_span(positions: np.ndarray, span_starts: np.ndarray) -> np.ndarray:
    """(s,) int64: how many of the ascending byte `positions` fall in each span
    [span_starts[i], span_starts[i + 1]), the last span running to the end.

    A binary search per span over the positions: 5x faster than np.add.reduceat over the byte
    mask, which casts every byte to int64 on its way (0.18 s against 0.91 s over 56 MB)."""
    if span_starts.size == 0:
        return np.zeros(0, np.int64)
    return np.diff(np.searchsorted(positions, span_starts), append=len(positions)).astype(np.int64)


_SCAN = 1 << 22        # bytes of whole lines scanned at a time: the byte masks stay 4 MB, and are reused


def _spans(n: int, line_starts: np.ndarray) -> list[tuple[int, int]]:
    """[lo, hi) spans of whole lines, about _SCAN bytes each, of a text of n bytes whose lines
    start at line_starts (ascending, the first at 0)."""
    at = np.searchsorted(line_starts, np.arange(_SCAN, n, _SCAN))
    cuts = np.unique(np.r_[0, line_starts[at[at < len(line_starts)]], n]).tolist()
    return list(zip(cuts[:-1], cuts[1:]))


def _scan_tokens(text: np.ndarray, line_starts: np.ndarray, ends: bool = False, slashes: bool = False):
    """(token starts (t,) int64, the positions just past each token (t,) or None, the slashes'
    positions or None) of text (uint8, whole lines ending in '\n'; a token runs between blanks
    and newlines), as _token_mask finds them over the whole text. Scanned a few
    MB of whole lines at a time with reused masks: over the whole text each mask was a fresh
    block of its size (the face records of a 1M-face file: 270 MB of pages faulted in).
    slashes : the slashes' positions too, each slash blanked in text (in place) once the tokens
    are found, so that a vertex group's numbers ("v/t/n") read as numbers."""
    spans = _spans(len(text), line_starts)
    width = max((hi - lo for lo, hi in spans), default=0)
    sep, mark = np.empty(width, bool), np.empty(width, bool)
    out = ([], [], [])
    for lo, hi in spans:       # (each span follows a newline: a separator, as the whole text's scan sees it)
        c, n = text[lo:hi], hi - lo
        s, m = sep[:n], mark[:n]
        np.equal(c, _SP, out=s)
        np.logical_or(s, np.equal(c, _NL, out=m), out=s)
        m[0] = not s[0]
        np.greater(s[:-1], s[1:], out=m[1:])          # separator, then not
        out[0].append(np.flatnonzero(m) + lo)
        if ends:
            m[0] = False
            np.greater(s[1:], s[:-1], out=m[1:])      # not, then separator
            out[1].append(np.flatnonzero(m) + lo)
        if slashes:
            np.equal(c, _SLASH, out=s)
            out[2].append(np.flatnonzero(s) + lo)
            np.copyto(c, _SP, where=s)
    cat = [np.concatenate(x) if x else np.zeros(0, np.int64) for x in out]
    return cat[0], cat[1] if ends else None, cat[2] if slashes else None


def _read_ints(text: np.ndarray, line_starts: np.ndarray) -> np.ndarray:
    """read_text(text.tobytes(), np.int64), span by span (_spans) with no copy of the whole
    text: the same numbers, or none where one is not a number, as the whole text's read (a
    blank span gives np.fromstring a 0 of its own, so blank spans are skipped; an all-blank text
    reads as np.fromstring reads it)."""
    parts = []
    for lo, hi in _spans(len(text), line_starts):
        c = text[lo:hi]
        if np.count_nonzero((c != _SP) & (c != _NL)):
            got = read_text(c.tobytes(), np.int64)
            if not got.size:
                return got                             # a token that is not a number: none
            parts.append(got)
    return np.concatenate(parts) if parts else read_text(text.tobytes(), np.int64)


def _not_numbers(path, what: str, near: int, expected: int) -> InputError:
    return InputError(path, f"could not parse the {what} records (a value is not a number, "
                            f"near value {near} of {expected})")


def _parse_floats(text: np.ndarray, starts: np.ndarray, ends: np.ndarray, path, what: str) -> np.ndarray:
    """The numbers of the tokens [starts, ends) of text (uint8): ingest.numbers."""
    try:
        return parse_floats(text, starts, ends)[0]
    except ValueError as e:
        raise _not_numbers(path, what, int(e.args[0]) + 1, len(starts)) from None


def _numbers_per_line(buf, starts, ends, sel, skip, path, what):
    """Values of the selected lines and the number of values on each line."""
    nlines = int(sel.sum())
    if nlines == 0:
        return np.zeros(0), np.zeros(0, np.int64)
    sub, sub_starts = _select_lines(buf, starts, ends, sel, skip)
    tok, tok_ends, _ = _scan_tokens(sub, sub_starts, ends=True)
    per_line = _per_span(tok, sub_starts)
    vals = _parse_floats(sub, tok, tok_ends, path, what)
    return vals, per_line


@dataclass(frozen=True)
class ObjMesh:
    """An OBJ file's mesh: points (n, 3) float64, faces (m, 3) int64, st (k, 2) float64 or None,
    st_indices (m, 3) int64 or None, mtllib (material libraries named), polygons (source polygon
    count), notes (what was skipped or ignored)."""

    points: np.ndarray
    faces: np.ndarray
    st: np.ndarray | None
    st_indices: np.ndarray | None
    mtllib: list
    polygons: int
    notes: list


def read_obj(path: Path) -> ObjMesh:
    """Read an OBJ file (vectorized over its lines: v, vt and f records; the rest is ignored)."""
    data = _file_bytes(path)
    if re.search(rb"\S", data) is None:            # (no stripped copy of the file)
        raise InputError(path, "file is empty")
    if b"\x00" in data[:4096]:
        raise InputError(path, "not a text OBJ file (binary data)")
    mtllib = _mtllibs(data)
    # most files hold neither: a byte search finds that, where masking the bytes cost three
    # fresh masks of the file's size (0.13 s of a 70 MB file)
    blanks = [c for c in (b"\r", b"\t") if data.find(c) != -1]
    if data[-1:] == b"\n" and not blanks:
        buf = np.frombuffer(data, np.uint8)        # the file itself, read only: what follows copies what it changes
    else:
        buf = np.empty(len(data) + 1, np.uint8)    # the file and a closing newline, one copy
        buf[:-1] = np.frombuffer(data, np.uint8)
        buf[-1] = _NL
        for c in blanks:
            buf[buf == ord(c)] = _SP
    del data                                       # the file is buf now: 1x its size, not 2x
    nl = np.concatenate([np.flatnonzero(buf[i:i + _SCAN] == _NL) + i for i in range(0, len(buf), _SCAN)])  # (4 MB masks)
    starts = np.concatenate([[0], nl[:-1] + 1])
    ends = nl
    n = len(buf) - 1
    c0 = buf[np.minimum(starts, n)]
    c1 = buf[np.minimum(starts + 1, n)]
    c2 = buf[np.minimum(starts + 2, n)]
    long1 = ends - starts >= 2
    long2 = ends - starts >= 3
    is_v = long1 & (c0 == ord("v")) & (c1 == _SP)
    is_vt = long2 & (c0 == ord("v")) & (c1 == ord("t")) & (c2 == _SP)
    is_f = long1 & (c0 == ord("f")) & (c1 == _SP)
    notes: list[str] = []
    nflines = int(is_f.sum())
    # limits.check_mesh_file streams only a large OBJ: a smaller one is counted here, before
    # any number is parsed
    check_counts(path, nflines, int(is_v.sum()))
    # The v and vt records are read in a second thread beside the face records: the integers'
    # np.fromstring and the byte masks release the GIL (1M faces: 0.6 s of v and vt beside 0.9 s
    # of faces). The faces, whose temporaries are the larger, stay in this thread, whose freed
    # blocks the stages after reuse (furpipe.alloc). The errors come in the same order of checks.
    with ThreadPoolExecutor(max_workers=1) as pool:
        coords = pool.submit(_vertex_records, buf, starts, ends, is_v, is_vt, path)
        try:
            frec = _face_records(buf, starts, ends, is_f, is_v, is_vt, path) if nflines else None
        except InputError as e:
            frec = e
        points, st = coords.result()               # its InputError first: the v and vt checks come first
    release_free()                                 # what the v records' thread freed (furpipe.alloc)
    if frec is None:
        return ObjMesh(points, np.zeros((0, 3), np.int64), None, None, mtllib, 0, notes)
    if isinstance(frec, InputError):
        raise frec
    groups_per_line, vi, ti, has_t = frec
    # every record a triangle (the commonest file): the corners are the groups in order
    corners = None if bool((groups_per_line == 3).all()) else triangulate_polygons(groups_per_line, vi)[0]
    faces = vi.reshape(-1, 3) if corners is None else vi[corners]
    if faces.size and (faces.min() < 0 or faces.max() >= len(points)):
        bad = faces.max() + 1 if faces.max() >= len(points) else faces.min() + 1
        raise InputError(path, f"face index out of range: vertex {bad} referenced, "
                               f"but the file has {len(points)} vertices")
    st_indices = None
    if st is not None and has_t.all():
        st_indices = ti.reshape(-1, 3) if corners is None else ti[corners]
        if st_indices.size and (st_indices.min() < 0 or st_indices.max() >= len(st)):
            raise InputError(path, f"texture index out of range (the file has {len(st)} vt records)")
    elif st is not None and has_t.any():
        notes.append("some faces have texture coordinates and some do not: st ignored")
        st = None
    elif st is not None:
        st = None  # vt records that no face uses
    if np.any(groups_per_line < 3):
        notes.append(f"{int((groups_per_line < 3).sum())} face record(s) with fewer than 3 vertices skipped")
    return ObjMesh(points, faces, st, st_indices, mtllib, nflines, notes)


def _file_bytes(path: Path):
    """The file's bytes: mapped read-only where the system can (an mmap, with bytes' find and
    slices), else read. The mapping takes the page cache's own pages, prefaulted in one call where
    Linux offers MAP_POPULATE; a copy is a fresh block of the file's size (a 70 MB file: 17k more
    page faults, and the reader 0.68 s against 0.64 s; docs/benchmarks/furcoords.md). A file cut
    short by another program while it is read would stop the process (SIGBUS), as it would
    usd-core's own mapped crate reader."""
    with open(path, "rb") as f:
        try:
            if os.fstat(f.fileno()).st_size:
                if hasattr(mmap, "MAP_POPULATE"):
                    return mmap.mmap(f.fileno(), 0, flags=mmap.MAP_PRIVATE | mmap.MAP_POPULATE, prot=mmap.PROT_READ)
                return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except (OSError, ValueError):       # not a regular file (a pipe), or no mmap here
            pass
        return f.read()


def _vertex_records(buf, starts, ends, is_v, is_vt, path):
    """The v and vt records: points (n, 3) float64, st (k, 2) float64 or None (no vt records, or
    one with fewer than 2 values: 1D texture coordinates exist in the spec; we need two)."""
    vv, vcount = _numbers_per_line(buf, starts, ends, is_v, 2, path, "vertex (v)")
    if np.any(vcount < 3):
        raise InputError(path, f"a vertex record has fewer than 3 coordinates "
                               f"(record {int(np.argmax(vcount < 3)) + 1})")
    voff = np.concatenate([[0], np.cumsum(vcount)[:-1]]).astype(np.int64)
    points = np.stack([vv[voff], vv[voff + 1], vv[voff + 2]], axis=1) if vcount.size else np.zeros((0, 3))
    del vv, voff
    tv, tcount = _numbers_per_line(buf, starts, ends, is_vt, 3, path, "texture (vt)")
    toff = np.concatenate([[0], np.cumsum(tcount)[:-1]]).astype(np.int64)
    st = (np.stack([tv[toff], tv[toff + 1]], axis=1) if tcount.size and not np.any(tcount < 2) else None)
    return points, st


def _face_records(buf, starts, ends, is_f, is_v, is_vt, path):
    """The f records' vertex groups ("v", "v/t", "v//n", "v/t/n" separated by spaces): (groups
    per record (r,) int64, 0-based vertex index per group (g,), 0-based texture index per group
    (g,), has a texture index (g,) bool); 1-based and negative (relative) indices resolved
    against the records seen so far."""
    fsub, f_starts = _select_lines(buf, starts, ends, is_f, 1)
    grp_start, _, sp = _scan_tokens(fsub, f_starts, slashes=True)     # (the slashes blanked in fsub)
    groups_per_line = _per_span(grp_start, f_starts)
    k = _slashes_each(sp, grp_start)
    fv = _read_ints(fsub, f_starts)
    if k and fv.size == (k + 1) * len(grp_start):
        # every group is k + 1 numbers about k slashes ("v/t", "v/t/n"; no group can hold more,
        # so the count says none holds fewer): read by stride, not counted group by group
        # (that took 0.25 s of a 1M-face file's 0.7 s of face records)
        vi, ti = fv[0::k + 1], fv[1::k + 1]
        has_t = np.ones(len(vi), bool)
    else:                                              # the whole text's masks, for the count
        slash = np.zeros(len(fsub), bool)
        slash[sp] = True
        sep = ((fsub == _SP) | (fsub == _NL)) & ~slash
        vi, ti, has_t = _groups_counted(fv, sep, slash, _token_mask(sep), grp_start, path)
    if np.any(vi == 0):
        raise InputError(path, "a face uses vertex index 0 (OBJ indices start at 1)")
    f_line = np.flatnonzero(is_f)
    vi = _resolve(vi, is_v, f_line, groups_per_line)
    ti = _resolve(ti, is_vt, f_line, groups_per_line)
    return groups_per_line, vi, ti, has_t


def _slashes_each(sp: np.ndarray, grp_start: np.ndarray) -> int:
    """k (1 or 2) where every vertex group of the face text (its slashes at sp (s,) ascending,
    the groups' first bytes grp_start (g,)) holds exactly k slashes, none its first byte; else 0."""
    g = len(grp_start)
    k = len(sp) // g if g and len(sp) in (g, 2 * g) else 0
    if not k:
        return 0
    sp = sp.reshape(g, k)                  # the slashes in order: row i must lie in group i
    return k if (sp[:, 0] > grp_start).all() and (sp[:-1, -1] < grp_start[1:]).all() else 0


def _groups_counted(fv, sep, slash, grp, grp_start, path):
    """_face_records' vertex and texture indices (1-based) and has-texture flags, per group, for
    any layout of the groups: each group's fields counted. fv : every number of the records."""
    tok = np.flatnonzero(_token_mask(sep | slash))
    if not slash[grp_start].any():
        # each group opens with its first number, so the groups' first tokens, found by one
        # gather, count the rest (no search per group)
        nfld = np.diff(np.flatnonzero(grp[tok]), append=len(tok)).astype(np.int64)
    else:                                          # "/5": a group may hold no number at all
        nfld = _per_span(tok, grp_start)
    if fv.size != int(nfld.sum()):
        raise _not_numbers(path, "face (f)", fv.size + 1, int(nfld.sum()))
    dbl = np.zeros(len(slash), bool)
    np.logical_and(slash[:-1], slash[1:], out=dbl[:-1])
    has_dbl = _per_span(np.flatnonzero(dbl), grp_start) > 0 if dbl.any() else np.zeros(len(grp_start), bool)
    goff = np.concatenate([[0], np.cumsum(nfld)[:-1]]).astype(np.int64)
    if np.any(nfld == 0):
        raise InputError(path, "a face record has an empty vertex reference")
    has_t = (nfld >= 2) & ~has_dbl
    ti = np.where(has_t, fv[np.minimum(goff + 1, fv.size - 1)], 0)
    return fv[goff], ti, has_t


def _resolve(ix, is_rec, f_line, groups_per_line):
    """1-based indices to 0-based; a negative one counts back from the records (is_rec lines)
    before its face's line."""
    if not (ix < 0).any():
        return ix - 1
    before = np.repeat(np.cumsum(is_rec)[f_line], groups_per_line)
    return np.where(ix < 0, before + ix, ix - 1)


def _mtllibs(data: bytes) -> list[str]:
    out = []
    pos = data.find(b"mtllib")
    while pos != -1:
        if pos == 0 or data[pos - 1:pos] in (b"\n", b"\r"):
            end = data.find(b"\n", pos)
            line = data[pos + 6: end if end != -1 else None].strip()
            if line:
                out.append(line.decode("utf-8", "replace"))
        pos = data.find(b"mtllib", pos + 6)
    return out


def read_mtl_albedo(mtl: Path) -> str | None:
    """The first `map_Kd` texture named in a .mtl file, resolved next to it."""
    try:
        text = mtl.read_text(errors="replace")
    except OSError:
        return None
    for line in text.splitlines():
        parts = line.strip().split()
        if len(parts) >= 2 and parts[0] == "map_Kd":
            # Options (-bm 1 ...) may precede the file name: the name is the last token.
            tex = (mtl.parent / parts[-1]).resolve()
            return str(tex)
    return None
