"""The fuzz targets on their seed corpora and on every crash the fuzzer ever found (regressions),
in-process; and, where atheris is installed, a brief coverage-guided run of each target."""
from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

FUZZ = Path(__file__).resolve().parent / "fuzz"
sys.path.insert(0, str(FUZZ))
import targets  # noqa: E402


def cases():
    for name in sorted(targets.TARGETS):
        for d in (targets.corpus(name), targets.crashes(name)):
            for f in sorted(d.glob("*")) if d.is_dir() else []:
                yield pytest.param(name, f, id=f"{name}-{d.name}-{f.name[:24]}")


@pytest.mark.parametrize("name,path", list(cases()))
def test_target_survives_its_corpus_and_past_crashes(name, path):
    targets.TARGETS[name](path.read_bytes())      # raises only on a bug


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("atheris") is None, reason="atheris not installed")
@pytest.mark.parametrize("name", sorted(targets.TARGETS))
def test_brief_fuzz_run(name, tmp_path):
    # a fixed seed: the brief run is the same every time, so CI cannot fail by chance
    # its scratch files under tmp_path (libFuzzer exits without Python's cleanup)
    r = subprocess.run([sys.executable, str(FUZZ / "run.py"), name, "--seconds", "4", "--seed", "1"], capture_output=True,
                       text=True, timeout=180, cwd=tmp_path, env={**os.environ, "TMPDIR": str(tmp_path)})
    assert r.returncode == 0, r.stderr[-3000:]
