"""Resource limits: refuse, quickly and clearly, inputs that would exhaust the machine.

Every limit names itself and how to raise it (an environment variable). Checks read headers or
stream the file in chunks, so refusing a 50-million-face mesh costs seconds and little memory.
"""
from __future__ import annotations

import json
import os
import re
import struct
import zipfile
from dataclasses import dataclass, fields
from pathlib import Path

from .errors import LimitError

CHUNK = 64 << 20          # bytes read at a time when counting records in a text file
# An OBJ up to this size is not streamed first: its reader counts the records as it splits the
# lines, before it parses a number (ingest.obj), and refuses there. The stream was a second read
# of the whole file (0.23 s of a 1M-face convert); at this size, reading it whole holds at most
# about 0.8 GB (the bytes and the per-line arrays) before a refusal.
OBJ_READ_WHOLE = 128 << 20


def _ram_bytes() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 8 << 30


@dataclass(frozen=True)
class Limits:
    max_faces: int = 20_000_000          # triangles after triangulation
    max_points: int = 20_000_000
    max_image_pixels: int = 16384 * 16384
    max_usdz_bytes: int = 8 << 30        # total size of a usdz's members
    max_memory_bytes: int = 0            # 0: three quarters of this machine's memory

    @classmethod
    def from_env(cls) -> "Limits":
        kw = {}
        for f in fields(cls):
            v = os.environ.get(f"FURPIPE_{f.name.upper()}")
            if v:
                try:
                    kw[f.name] = int(float(v))
                except ValueError:
                    raise LimitError(None, f"FURPIPE_{f.name.upper()}={v!r} is not a number") from None
        return cls(**kw)

    @property
    def memory(self) -> int:
        return self.max_memory_bytes or int(_ram_bytes() * 0.75)


def _refuse(path, what: str, n: int, limit: int, name: str):
    raise LimitError(path, f"{what}: {n:,} is over the limit of {limit:,} (raise it with "
                           f"FURPIPE_{name.upper()}=N)")


def _count_obj_faces(path: Path) -> tuple[int, int]:
    """Approximate (faces, points) of an OBJ by counting 'f'/'v ' record starts, streaming
    (bytes.count: one C pass per chunk; a 'v ' whose space opens the next chunk is missed)."""
    faces = points = 0
    prev = b"\n"
    with open(path, "rb") as f:
        while True:
            buf = f.read(CHUNK)
            if not buf:
                break
            a = prev + buf
            faces += a.count(b"\nf")
            points += a.count(b"\nv ")
            prev = buf[-1:]
    return faces, points


def check_mesh_file(path: Path, limits: Limits | None = None) -> None:
    """Refuse a mesh file whose face or point count is over the limits, before loading it."""
    lim = limits or Limits.from_env()
    p = Path(path)
    ext = p.suffix.lower()
    faces = points = None
    if ext == ".obj" and p.stat().st_size > OBJ_READ_WHOLE:
        faces, points = _count_obj_faces(p)
    elif ext == ".ply":
        head = p.open("rb").read(1 << 16)
        v = re.search(rb"element\s+vertex\s+(\d+)", head)
        f = re.search(rb"element\s+face\s+(\d+)", head)
        points, faces = (int(v.group(1)) if v else None), (int(f.group(1)) if f else None)
    elif ext == ".stl":
        head = p.open("rb").read(84)
        if len(head) == 84 and not head.startswith(b"solid"):
            faces = struct.unpack("<I", head[80:84])[0]
        else:
            faces = p.stat().st_size // 100      # ASCII: at least ~100 bytes per facet
    elif ext == ".off":
        toks = re.sub(rb"#[^\n]*", b"", p.open("rb").read(4096)).split()
        toks = toks[1:] if toks and toks[0].endswith(b"OFF") else toks
        if len(toks) >= 2 and toks[0].isdigit() and toks[1].isdigit():
            points, faces = int(toks[0]), int(toks[1])
    elif ext in (".glb", ".gltf"):
        faces, points = _gltf_counts(p)
    check_counts(p, faces, points, lim)


def check_counts(path, faces: int | None, points: int | None, limits: Limits | None = None) -> None:
    """Refuse a mesh file whose face or point count (None: not known) is over the limits."""
    lim = limits or Limits.from_env()
    if faces is not None and faces > lim.max_faces:
        _refuse(path, "faces", faces, lim.max_faces, "max_faces")
    if points is not None and points > lim.max_points:
        _refuse(path, "points", points, lim.max_points, "max_points")


def _gltf_counts(p: Path):
    raw = p.open("rb").read(1 << 24)
    try:
        if raw[:4] == b"glTF":
            n = struct.unpack_from("<I", raw, 12)[0]
            doc = json.loads(raw[20:20 + n])
        else:
            doc = json.loads(raw)
    except (ValueError, struct.error):
        return None, None            # the reader reports a malformed file itself
    faces = points = 0
    acc = doc.get("accessors", []) if isinstance(doc, dict) else []
    acc = acc if isinstance(acc, list) else []
    meshes = doc.get("meshes", []) if isinstance(doc, dict) else []
    for mesh in meshes if isinstance(meshes, list) else []:
        prims = mesh.get("primitives", []) if isinstance(mesh, dict) else []
        for prim in prims if isinstance(prims, list) else []:
            try:
                pos = acc[prim["attributes"]["POSITION"]]["count"]
                idx = acc[prim["indices"]]["count"] if "indices" in prim else pos
                points += int(pos)
                faces += int(idx) // 3
            except (KeyError, IndexError, TypeError, ValueError, AttributeError):
                continue          # malformed: the reader says what is wrong
    return faces, points


def check_usdz(path: Path, limits: Limits | None = None) -> None:
    """Refuse a usdz that would not be read as a package: compressed members (the usdz format
    stores them uncompressed, and a compressed one may be a zip bomb), members whose names leave
    the package, or members adding up to more than the limit."""
    lim = limits or Limits.from_env()
    try:
        with zipfile.ZipFile(path) as z:
            infos = z.infolist()
    except (zipfile.BadZipFile, OSError) as e:
        raise LimitError(path, f"not a usdz (zip) package ({e})") from None
    total = 0
    for i in infos:
        name = i.filename
        if name.startswith(("/", "\\")) or ".." in Path(name).parts or re.match(r"^[A-Za-z]:", name):
            raise LimitError(path, f"member '{name}' would escape the package")
        if i.compress_type != zipfile.ZIP_STORED:
            ratio = i.file_size / max(i.compress_size, 1)
            raise LimitError(path, f"member '{name}' is compressed ({ratio:.0f}x); usdz members are stored "
                                   "uncompressed, so it is refused unread")
        total += i.file_size
    if total > lim.max_usdz_bytes:
        _refuse(path, "total size of the package's members", total, lim.max_usdz_bytes, "max_usdz_bytes")


def check_memory(faces: int, texture_params, what: str = "convert", limits: Limits | None = None) -> int:
    """Estimate peak memory of a conversion; refuse one over the limit. Returns the estimate.

    The geometry stages peaked at 1264-1473 MiB (1.33-1.54 GB, by how the threads' work falls
    together) for the 1M-face torus, whose first charts grow beside clean and whose levels of
    detail are built beside the flattening; at 1582-1664 MiB for the 1.31M blob without st
    (1658-1681 MiB before: over the 1.1 KB a face allowed then), and at 1104-1110 MiB with
    even st: 1.3 KB per face and 300 MiB (1.61 GB at 1M) cover them. Textures need about four
    float32 copies of every channel of every layer.
    """
    lim = limits or Limits.from_env()
    p = texture_params
    tex = p.shells * p.resolution ** 2 * 8 * 4 * 4 + p.fin_width * p.fin_height * 7 * 4 * 4
    est = int(faces * 1300 + tex + (300 << 20))
    if est > lim.memory:
        raise LimitError(None, f"{what} would need about {est / 2**30:.1f} GiB, over the limit of "
                               f"{lim.memory / 2**30:.1f} GiB (raise it with FURPIPE_MAX_MEMORY_BYTES=N, "
                               "or lower the texture resolution or shell count)")
    return est
