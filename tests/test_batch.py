"""furpipe batch: local pool and a local Dask cluster; isolation, idempotency, atomicity, retries."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import SHARED, SHARED_MESHES

from furpipe.batch import run_batch, summary, tasks_from

TINY = 'set = { hairs = 800, resolution = 32, shells = 4, fin_width = 32, fin_height = 8 }'
BAD = {"nan.obj": "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "range.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n",
       "empty.ply": "", "junk.glb": "glTF\x02\x00\x00\x00"}


def manifest(tmp: Path, names) -> Path:
    inputs = tmp / "in"
    inputs.mkdir(exist_ok=True)
    rows = []
    for n in names:
        rows.append(f'[[asset]]\ninput = "{SHARED / n}"\n{TINY}\n')
    for n, text in BAD.items():
        (inputs / n).write_text(text)
        rows.append(f'[[asset]]\ninput = "in/{n}"\n{TINY}\n')
    m = tmp / "batch.toml"
    m.write_text("\n".join(rows))
    return m


def no_partials(out: Path):
    assert not [p for p in out.iterdir() if ".tmp-" in p.name]


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    c = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                 silence_logs=40)
    yield c
    c.close()


@pytest.mark.slow
@pytest.mark.skipif(not SHARED_MESHES, reason="no ../shared meshes here")
def test_batch_on_a_local_dask_cluster(tmp_path, cluster):
    from furpipe.validate.run import validate_asset
    good = [n for n in SHARED_MESHES if n != "skull.obj"]      # skull gets its own test below
    m = manifest(tmp_path, good)
    out = tmp_path / "out"
    # the shared meshes lie outside the manifest's folder, textures too: let them be read
    res = run_batch(tasks_from(m, "convert", confine_textures=False), out, scheduler=cluster.scheduler_address)
    by = {r.name: r for r in res}
    assert summary(res) == {"done": len(good), "skipped": 0, "failed": len(BAD)}, \
        [(r.name, r.message) for r in res if r.status == "failed"]
    for n in BAD:
        r = by[Path(n).stem]
        assert r.status == "failed" and n in r.message and not (out / r.name).exists()
    for r in res:
        if r.status == "done":
            assert validate_asset(out / r.name).errors() == []
    no_partials(out)
    assert len({r.worker for r in res if r.status == "done"}) == 2            # both workers took tasks
    again = run_batch(tasks_from(m, "convert", confine_textures=False), out, scheduler=cluster.scheduler_address)
    assert summary(again) == {"done": 0, "skipped": len(good), "failed": len(BAD)}


@pytest.mark.slow
@pytest.mark.skipif(not (SHARED / "skull.obj").is_file(), reason="no ../shared meshes here")
def test_killed_worker_is_retried(tmp_path, cluster):
    from distributed import Client
    m = tmp_path / "b.toml"
    m.write_text(f'[[asset]]\ninput = "{SHARED / "skull.obj"}"\n{TINY}\n'
                 f'[[asset]]\ninput = "{SHARED / "hand_lowres.obj"}"\n{TINY}\n')
    out = tmp_path / "out"
    box = {}
    th = threading.Thread(target=lambda: box.setdefault("res", run_batch(tasks_from(m, "convert", confine_textures=False), out,
                                                                        scheduler=cluster.scheduler_address)))
    th.start()
    with Client(cluster.scheduler_address) as c:
        victim = None
        for _ in range(200):                     # wait until a worker is busy with skull (xatlas: ~25 s)
            busy = {w: ts for w, ts in c.processing().items() if any("skull" in str(t) for t in ts)}
            if busy:
                victim = next(iter(busy))
                break
            time.sleep(0.1)
        assert victim is not None
        time.sleep(1.0)
        pid = c.run(os.getpid, workers=[victim])[victim]
        os.kill(pid, 9)                          # the nanny restarts it; the scheduler reschedules the task
    th.join(timeout=300)
    res = box["res"]
    assert summary(res) == {"done": 2, "skipped": 0, "failed": 0}, [(r.name, r.message) for r in res]
    assert (out / "skull" / "skull.usda").is_file()
    no_partials(out)


@pytest.mark.slow
def test_local_pool_cli_reports_and_idempotency(tmp_path):
    src = tmp_path / "meshes"
    src.mkdir()
    from furpipe.fixtures.shapes import torus, write_obj
    write_obj(torus(16, 8), src / "ring.obj")
    (src / "broken.obj").write_text("v 0 0 0\nf 1 2 3\n")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "furpipe", "batch", "convert", str(src), "-o", str(out), "--jobs", "2",
           "--json", str(tmp_path / "b.json"), "--junit", str(tmp_path / "b.xml")]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 1, r.stderr                   # one failed
    data = json.loads((tmp_path / "b.json").read_text())
    assert data["summary"] == {"done": 1, "skipped": 0, "failed": 1}
    from xml.etree import ElementTree as ET
    cases = ET.parse(tmp_path / "b.xml").getroot().findall("testcase")
    assert sorted(c.get("name") for c in cases) == ["broken", "ring"]
    (src / "broken.obj").unlink()
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0 and "skipped 1" in r.stdout
    # a changed input is redone
    write_obj(torus(18, 8), src / "ring.obj")
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0 and "done 1" in r.stdout
    # validate the output folder as a batch too
    v = subprocess.run([sys.executable, "-m", "furpipe", "batch", "validate", str(out), "-o", str(tmp_path / "v"),
                        "--jobs", "1"], capture_output=True, text=True)
    assert v.returncode == 0, v.stdout + v.stderr
    no_partials(out)


def test_manifest_formats_and_errors(tmp_path):
    (tmp_path / "a.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "m.csv").write_text("input,name,preset\na.obj,first,short\n")
    (tmp_path / "m.jsonl").write_text('{"input": "a.obj", "name": "x", "set": {"hairs": 10}}\n')
    t = tasks_from(tmp_path / "m.csv", "convert")[0]
    assert t.name == "first" and t.options == {"preset": "short", "texture_root": str(tmp_path.resolve())}
    assert tasks_from(tmp_path / "m.jsonl", "convert")[0].options["set"] == {"hairs": 10}
    (tmp_path / "bad.csv").write_text("input,colour\na.obj,red\n")
    from furpipe.errors import InputError
    with pytest.raises(InputError, match="unknown option"):
        tasks_from(tmp_path / "bad.csv", "convert")
    (tmp_path / "dup.csv").write_text("input\na.obj\na.obj\n")
    with pytest.raises(InputError, match="two rows"):
        tasks_from(tmp_path / "dup.csv", "convert")
    shutil.rmtree(tmp_path / "nothing", ignore_errors=True)


def test_task_time_limit(tmp_path):
    from furpipe.batch import run_batch
    from furpipe.fixtures.shapes import torus, write_obj
    src = tmp_path / "m"
    src.mkdir()
    write_obj(torus(64, 32), src / "ring.obj")
    res = run_batch(tasks_from(src, "convert"), tmp_path / "out", jobs=1, timeout=0.5)
    assert res[0].status == "failed" and "time limit" in res[0].message
    assert not (tmp_path / "out" / "ring").exists()


def test_batch_confines_textures_to_the_manifest_folder(tmp_path):
    """Inputs may come from other people: an .mtl naming ../secret.png must not read it."""
    import OpenImageIO as oiio
    from furpipe.batch import run_batch
    from furpipe.fixtures.shapes import torus, write_obj
    src = tmp_path / "drop"
    src.mkdir()
    write_obj(torus(16, 8), src / "ring.obj")
    buf = oiio.ImageBuf(oiio.ImageSpec(8, 8, 3, oiio.UINT8))
    buf.write(str(tmp_path / "secret.png"))
    text = (src / "ring.obj").read_text()
    (src / "ring.obj").write_text("mtllib ring.mtl\nusemtl m\n" + text)
    (src / "ring.mtl").write_text("newmtl m\nmap_Kd ../secret.png\n")
    (src / "m.toml").write_text('[[asset]]\ninput = "ring.obj"\nset = { hairs = 300, resolution = 16, shells = 4 }\n')
    res = run_batch(tasks_from(src / "m.toml", "convert"), tmp_path / "out", jobs=1)
    assert res[0].status == "failed" and "secret.png" in res[0].message and "texture-root" in res[0].message
    assert not (tmp_path / "out" / "ring").exists()
    res = run_batch(tasks_from(src / "m.toml", "convert", confine_textures=False), tmp_path / "out2", jobs=1)
    assert res[0].status == "done", res[0].message
    r = subprocess.run([sys.executable, "-m", "furpipe", "batch", "convert", str(src / "m.toml"), "-o",
                        str(tmp_path / "out3"), "--any-texture-path", "--jobs", "1"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
