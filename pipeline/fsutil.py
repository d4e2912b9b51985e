"""Write to a temporary folder, then move into place: no half-written output, nothing lost."""
from __future__ import annotations

import os
import re
import shutil
import socket
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .errors import InputError


# what USD (Sdf refuses control characters in asset paths) and OpenImageIO (UTF-8 strings only)
# cannot name: C0 controls, DEL, and lone surrogates (a file name's bytes that are not UTF-8)
_UNNAMEABLE = re.compile("[\x00-\x1f\x7f\ud800-\udfff]")


def require_nameable(path) -> Path:
    """path, where USD and OpenImageIO can open it; else InputError naming it and the cause.
    Any name a file system allows is written or read where only furpipe's own code touches it
    (reports, pages); the libraries that hold assets and images need these."""
    m = _UNNAMEABLE.search(str(Path(path).absolute()))
    if m:
        c = ord(m.group(0))
        what = "bytes that are not UTF-8" if c >= 0xD800 else f"the control character 0x{c:02x}"
        raise InputError(path, f"USD and OpenImageIO cannot open a path that holds {what}: rename the file or folder")
    return Path(path)


def check_output_dir(out: Path) -> Path:
    """Refuse an output that is a file, or a folder we cannot create."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(out, "output exists and is not a folder")
    return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _host() -> str:
    return "".join(c if c.isalnum() else "_" for c in socket.gethostname())[:40] or "host"


def remove_stale(target: Path) -> list[Path]:
    """Remove temporary folders a killed run on this host left beside `target` (their process
    is gone). Another host's temporaries are left alone: its processes cannot be checked here."""
    gone = []
    prefix = f".{target.name}.tmp-{_host()}-"
    for p in target.parent.glob(prefix + "*"):
        try:
            pid = int(p.name[len(prefix):].split("-", 1)[0])
        except ValueError:
            continue
        if pid != os.getpid() and not _alive(pid):
            shutil.rmtree(p, ignore_errors=True)
            gone.append(p)
    return gone


@contextmanager
def staged_dir(target: Path, replace_whole: bool = False):
    """Yield a temporary folder beside `target`; on success move its contents into place.

    replace_whole=False: each file moves into `target` with os.replace (atomic per file); other
    files already in `target` are kept. replace_whole=True: `target` is a folder we own (an
    asset): the old one is renamed aside, the new one renamed in, then the old one removed,
    so a reader sees either the old asset or the new one. On any error the temporary folder
    is removed and `target` is untouched.
    """
    target = check_output_dir(Path(target))
    if target.is_symlink():
        raise InputError(target, "is a symbolic link; furpipe writes only real folders it owns "
                                 "(remove the link or choose another output)")
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale(target)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-{_host()}-{os.getpid()}-", dir=target.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)     # mkdtemp makes 0700; the result is an ordinary folder
    try:
        yield tmp
        if replace_whole or not target.exists():
            old = None
            if target.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
                os.replace(target, old / "prev")
            os.replace(tmp, target)
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        else:
            for src in sorted(tmp.rglob("*")):
                if src.is_file():
                    dst = target / src.relative_to(tmp)
                    dst.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(src, dst)
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
