"""Coverage-guided fuzzing of one target with atheris (pip install atheris).

    python tests/fuzz/run.py TARGET [--seconds N] [--runs N]

Starts from tests/fuzz/corpus/TARGET; a crash is written to tests/fuzz/crashes/TARGET/ (add it
as a regression test: tests/test_fuzz_regressions.py replays every file there).
"""
import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("target")
    ap.add_argument("--seconds", type=int, default=60)
    ap.add_argument("--runs", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0, help="libFuzzer seed (0: from the clock)")
    a = ap.parse_args()
    import os
    # only in the fuzzing process: under libFuzzer's 30 s timeout a slow unwrap is a clear error
    os.environ.setdefault("FURPIPE_XATLAS_TIMEOUT", "15")
    import atheris
    # furpipe's modules and the targets only: instrumenting numpy, scipy and the rest took ~27 s
    # of each run's 35 (tests/test_fuzz_regressions runs one per target)
    with atheris.instrument_imports(include=["furpipe", "targets"]):
        # every module the targets reach, so coverage guides the search through furpipe's code
        import furpipe.convert.clean  # noqa: F401
        import furpipe.convert.fins  # noqa: F401
        import furpipe.furtex.io  # noqa: F401
        import furpipe.convert.stages  # noqa: F401
        import furpipe.ingest.gltf  # noqa: F401
        import furpipe.ingest  # noqa: F401
        import furpipe.limits  # noqa: F401
        import furpipe.mesh.normals  # noqa: F401
        import furpipe.ingest.obj  # noqa: F401
        import furpipe.convert.parameterize  # noqa: F401
        import furpipe.ingest.usd  # noqa: F401
        import furpipe.validate.rules  # noqa: F401
        import furpipe.validate.run  # noqa: F401
        import targets
    fn = targets.TARGETS[a.target]
    out = targets.crashes(a.target)
    out.mkdir(parents=True, exist_ok=True)
    work = Path(targets.TMP) / "corpus"
    work.mkdir(exist_ok=True)
    args = [sys.argv[0], str(work), str(targets.corpus(a.target)), f"-max_total_time={a.seconds}",
            f"-artifact_prefix={out}/", "-rss_limit_mb=2048", "-timeout=30", "-print_final_stats=1"]
    if a.runs:
        args.append(f"-runs={a.runs}")
    if a.seed:
        args.append(f"-seed={a.seed}")
    atheris.Setup(args, fn)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
