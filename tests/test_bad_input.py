"""Bad input: one clear line naming the file and the cause, exit 2, no traceback, nothing written."""
from __future__ import annotations

from pathlib import Path

import pytest
from conftest import furpipe_cli, shared


def run(*args, cwd=None):
    return furpipe_cli(*args, cwd=cwd)


def bad_files(tmp: Path) -> dict:
    files = {
        "missing.obj": None,
        "mesh.xyz": b"1 2 3\n",
        "empty.obj": b"",
        "empty.ply": b"",
        "nan.obj": b"v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        "inf.obj": b"v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n",
        "nanuv.obj": b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt nan 0\nvt 0 1\nf 1/1 2/2 3/3\n",
        "range.obj": b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n",
        "uvrange.obj": b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/9\n",
        "words.obj": b"v 0 0 zero\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        # a bad vertex and a bad face: the faces are read in a thread beside the vertices, and
        # the vertices' error is still the one named
        "twobad.obj": b"v 0 0 zero\nv 1 0 0\nv 0 1 0\nf 1 2 x\n",
        "trunc.off": b"OFF\n4 2 0\n0 0 0\n1 0 0\n",
        "range.off": b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n",
        "junk.glb": b"glTF\x02\x00\x00\x00\xff\xff\x00\x00",
        "junk.gltf": b"{not json",
        "junk.usda": b"#usda 1.0\n(\n  what is this\n",
    }
    out = {}
    for name, data in files.items():
        p = tmp / name
        if data is not None:
            p.write_bytes(data)
        out[name] = p
    return out


CAUSES = {
    "missing.obj": "no such file", "mesh.xyz": "unknown file type", "empty.obj": "empty",
    "empty.ply": "empty", "nan.obj": "NaN", "inf.obj": "NaN or Inf", "nanuv.obj": "texture coordinate",
    "range.obj": "out of range", "uvrange.obj": "out of range", "words.obj": "value is not a number, near value 3 of 9",
    "twobad.obj": "vertex (v) records",
    "trunc.off": "could not be read", "range.off": "out of range", "junk.glb": "truncated", "junk.gltf": "glTF",
    "junk.usda": "USD",
}


@pytest.mark.parametrize("name", sorted(CAUSES))
def test_bad_mesh_gives_one_clear_line(tmp_path, name):
    files = bad_files(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    r = run("inspect", files[name], cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr + r.stdout
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert name in lines[0] and CAUSES[name].lower() in lines[0].lower()
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_truncated_real_files(tmp_path):
    for name in ("Fox.glb", "bun_zipper_res2.ply"):
        data = shared(name).read_bytes()
        p = tmp_path / ("t_" + name)
        p.write_bytes(data[: len(data) // 3])
        r = run("inspect", p)
        assert r.returncode == 2 and "Traceback" not in r.stderr and p.name in r.stderr


def test_inspect_json_reports_defects():
    import json
    r = run("inspect", shared("bun_zipper_res2.ply"), "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)[0]
    assert info["boundary_edges"] == 123 and info["boundary_loops"] == 5
    assert info["nonmanifold_edges"] == 150
    assert any(c["what"] == "faces removed" and c["count"] == 87 for c in info["cleaning"])


def test_help_on_every_command():
    r = run("--help")
    assert r.returncode == 0
    for cmd in ("inspect",):
        assert cmd in r.stdout
        assert run(cmd, "--help").returncode == 0
