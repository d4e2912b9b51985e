"""Resource limits and path safety: refused quickly, with the limit named, memory bounded."""
from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest


ROOT = Path(__file__).resolve().parents[1]


PEAK = ("import resource, sys\n"
        "def peak_kb():\n"
        "    try:\n"
        "        return next(int(ln.split()[1]) for ln in open('/proc/self/status') if ln.startswith('VmHWM:'))\n"
        "    except (OSError, StopIteration):\n"
        "        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n")


def run(*args, env=None):
    import os
    e = dict(os.environ, **(env or {}))
    # the child's own peak: VmHWM (Linux keeps ru_maxrss across exec, so a child of a big test
    # process would report its parent's peak); ru_maxrss where there is no /proc
    r = subprocess.run([sys.executable, "-c", PEAK + "import runpy; sys.argv = ['furpipe', *sys.argv[1:]];"
                        "exec('try:\\n runpy.run_module(\"furpipe\", run_name=\"__main__\")\\n"
                        "finally:\\n print(\"PEAK_KB\", peak_kb(), file=sys.stderr)')",
                        *map(str, args)], capture_output=True, text=True, env=e)
    peak = [int(ln.split()[1]) for ln in r.stderr.splitlines() if ln.startswith("PEAK_KB")]
    return r, (peak[0] * 1024 if peak else 0)


def test_fifty_million_face_mesh_is_refused_before_it_is_read(tmp_path):
    p = tmp_path / "huge.ply"
    p.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 25000002\nproperty float x\n"
                  b"property float y\nproperty float z\nelement face 50000000\nproperty list uchar int vertex_indices\n"
                  b"end_header\n" + b"\0" * 1024)
    r, peak = run("convert", p, "-o", tmp_path / "out")
    assert r.returncode == 2 and "50,000,000" in r.stderr and "FURPIPE_MAX_FACES" in r.stderr
    assert peak < 2 << 30 and not (tmp_path / "out").exists()     # refused from the header, not loaded


def test_obj_face_count_is_streamed(tmp_path):
    from furpipe.fixtures.shapes import torus, write_obj
    write_obj(torus(40, 20), tmp_path / "t.obj")                  # 1600 faces
    r, _ = run("inspect", tmp_path / "t.obj", env={"FURPIPE_MAX_FACES": "1000"})
    assert r.returncode == 2 and "1,600" in r.stderr and "limit of 1,000" in r.stderr
    from furpipe.limits import _count_obj_faces
    assert _count_obj_faces(tmp_path / "t.obj") == (1600, 800)


def test_small_obj_is_counted_as_it_is_read_and_a_large_one_streamed(tmp_path, monkeypatch):
    from furpipe import limits
    from furpipe.errors import LimitError
    from furpipe.fixtures.shapes import torus, write_obj
    from furpipe.ingest.obj import read_obj
    p = tmp_path / "t.obj"
    write_obj(torus(40, 20), p)                                   # 1600 faces, 800 points
    monkeypatch.setenv("FURPIPE_MAX_POINTS", "500")
    limits.check_mesh_file(p)                                     # small: not streamed first ...
    with pytest.raises(LimitError, match="points: 800 is over the limit of 500"):
        read_obj(p)                                               # ... the reader refuses it
    monkeypatch.setattr(limits, "OBJ_READ_WHOLE", p.stat().st_size - 1)
    with pytest.raises(LimitError, match="points: 800 is over the limit of 500"):
        limits.check_mesh_file(p)                                 # large: refused from the stream


def test_huge_texture_request_is_refused(tmp_path):
    r, peak = run("furtex", "-o", tmp_path / "tex", "--set", "resolution=65536")
    assert r.returncode == 2 and "8192" in r.stderr and peak < 2 << 30
    assert not (tmp_path / "tex").exists()


def test_zip_bomb_usdz_is_refused(tmp_path):
    bomb = tmp_path / "bomb.usdz"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as z:
        with z.open("bomb.usda", "w", force_zip64=True) as f:
            chunk = b"\0" * (1 << 24)
            for _ in range(32):                     # 512 MiB of zeros, ~0.5 MiB on disk
                f.write(chunk)
    assert bomb.stat().st_size < 4 << 20
    r, peak = run("validate", bomb)
    assert r.returncode == 2 and "compressed" in r.stderr and peak < 2 << 30
    sneaky = tmp_path / "sneaky.usdz"
    with zipfile.ZipFile(sneaky, "w", zipfile.ZIP_STORED) as z:
        z.writestr("../outside.usda", "#usda 1.0\n")
    r, _ = run("validate", sneaky)
    assert r.returncode == 2 and "escape" in r.stderr


def test_memory_estimate_refuses_before_work(tmp_path):
    from furpipe.fixtures.shapes import torus, write_obj
    write_obj(torus(16, 8), tmp_path / "t.obj")
    r, _ = run("convert", tmp_path / "t.obj", "-o", tmp_path / "out", "--set", "resolution=8192",
                  "--set", "shells=256", env={"FURPIPE_MAX_MEMORY_BYTES": str(4 << 30)})
    assert r.returncode == 2 and "GiB" in r.stderr and "FURPIPE_MAX_MEMORY_BYTES" in r.stderr


def test_output_link_is_not_followed(tmp_path):
    from furpipe.fixtures.shapes import torus, write_obj
    write_obj(torus(16, 8), tmp_path / "t.obj")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "keep.txt").write_text("mine")
    out = tmp_path / "out"
    out.mkdir()
    (out / "t").symlink_to(elsewhere, target_is_directory=True)
    r, _ = run("convert", tmp_path / "t.obj", "-o", out, "--set", "resolution=32", "--set", "shells=2")
    assert r.returncode == 2 and "symbolic link" in r.stderr
    assert [p.name for p in elsewhere.iterdir()] == ["keep.txt"]


def test_asset_names_cannot_escape_the_output(tmp_path):
    from furpipe.convert.run import ConvertOptions, convert
    from furpipe.fixtures.shapes import torus, write_obj
    write_obj(torus(16, 8), tmp_path / "t.obj")
    rep = convert(tmp_path / "t.obj", tmp_path / "out", ConvertOptions(name="../../evil", set={"resolution": 32, "shells": 2}))
    assert rep.asset.parent == tmp_path / "out" and ".." not in rep.asset.name


ALLOC_PROBE = """
import ctypes, json, sys
if sys.argv[1] == "tuned":
    from furpipe.alloc import tune_allocator
    assert tune_allocator()
import numpy as np

class Info(ctypes.Structure):       # glibc's struct mallinfo2
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                "fsmblks", "uordblks", "fordblks", "keepcost")]

libc = ctypes.CDLL(None)
libc.mallinfo2.restype = Info
mapped = lambda: libc.mallinfo2().hblkhd
m0 = mapped()
a = np.ones(3_000_000)              # 24 MB: under the tuned threshold
in_heap = mapped() - m0 < 24e6
b = np.ones(6_000_000)              # 48 MB: over it
big_mapped = mapped() - m0 >= 48e6
del a
kept = libc.mallinfo2().fordblks >= 24e6
print(json.dumps([in_heap, big_mapped, kept]))
"""


def _require_glibc():
    """The C library (furpipe.alloc's own test for glibc), or skip: these probes are glibc's."""
    from furpipe.alloc import _glibc
    libc = _glibc()
    if libc is None:
        pytest.skip("not glibc")
    return libc


@pytest.mark.skipif(sys.platform != "linux", reason="glibc's allocator")
def test_the_tuned_allocator_keeps_temporaries_up_to_32_mib_in_the_heap():
    """furpipe.alloc: a 24 MB block comes from the heap and stays there when freed, a 48 MB one
    is still mapped. glibc with its first threshold (128 KiB, fixed here so that nothing before
    the probe can have raised it) maps the 24 MB block too."""
    import os
    libc = _require_glibc()
    if not hasattr(libc, "mallinfo2"):
        pytest.skip("glibc before 2.33 has no mallinfo2")

    def probe(mode, **env):
        return json.loads(subprocess.run([sys.executable, "-c", ALLOC_PROBE, mode], capture_output=True, text=True,
                                         check=True, env={**os.environ, **env}).stdout)
    assert probe("tuned") == [True, True, True]
    assert probe("plain", MALLOC_MMAP_THRESHOLD_="131072")[:2] == [False, True]


RELEASE_PROBE = """
import json, threading
from furpipe.alloc import release_free, tune_allocator
assert tune_allocator()
import numpy as np

def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096

def work():                          # 10 blocks of 20 MB, under the tuned threshold: they stay
    blocks = [np.ones(2_500_000) for _ in range(10)]
    del blocks
t = threading.Thread(target=work)
t.start(); t.join()
held = rss()
ok = release_free()
print(json.dumps([ok, held - rss()]))
"""


@pytest.mark.skipif(sys.platform != "linux", reason="glibc's allocator")
def test_release_free_gives_back_what_another_thread_freed():
    """furpipe.alloc.release_free: under the tuned thresholds the 200 MB a thread freed stay
    resident in its arena until released (the OBJ reader's v records' thread); most of them go
    (120 MB here: glibc keeps the top of each 64 MB heap)."""
    _require_glibc()
    ok, freed = json.loads(subprocess.run([sys.executable, "-c", RELEASE_PROBE], capture_output=True, text=True,
                                          check=True).stdout)
    assert ok and freed > 80e6
