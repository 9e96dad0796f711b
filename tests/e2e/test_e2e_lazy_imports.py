"""CLI start and an all-cached run load none of the heavy libraries (issue 15): scipy, pandas, pyarrow, numba and
matplotlib are imported only where a stage computes (or a dataset is read). The shipped Pathfinder pipeline up to
the dead reckoning (ingest, despike, attitude, trajectory: readers, science modules, the Pathfinder plugin) is run
once, then again from the cache in a fresh process that reports what it imported."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
HEAVY = ("scipy", "pandas", "pyarrow", "numba", "matplotlib")


def _env():
    return {k: v for k, v in os.environ.items() if not k.startswith("EDLPIPE_")}


def _imported_by(argv: list[str]) -> list[str]:
    probe = textwrap.dedent(f"""
        import runpy, sys
        sys.argv = {["edlpipe", *argv]!r}
        try:
            runpy.run_module("edlpipe", run_name="__main__")
        except SystemExit as exc:
            assert not exc.code, exc.code
        print("HEAVY:" + ",".join(m for m in {HEAVY!r} if m in sys.modules))
    """)
    out = subprocess.run([sys.executable, "-c", probe], env=_env(), capture_output=True, text=True, check=True)
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("HEAVY:")][-1]
    return [m for m in line[6:].split(",") if m]


def test_cli_start_imports_no_heavy_module():
    assert _imported_by(["--version"]) == []
    out = subprocess.run([sys.executable, "-c", "import sys, edlpipe.cli; print(sorted(m for m in "
                          f"{HEAVY + ('numpy',)!r} if m in sys.modules))"], env=_env(), capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_all_cached_run_imports_no_heavy_module(tmp_path):
    argv = ["run", str(REPO / "pipelines" / "pathfinder.toml"), "--cache-dir", str(tmp_path / "cache"),
            "--until", "trajectory"]
    assert set(_imported_by(argv)) >= {"scipy", "pandas", "pyarrow"}  # the first run computes
    assert _imported_by(argv) == []  # the rerun only checks its cache entries


def test_validating_the_shipped_pipelines_imports_no_heavy_module():
    """`edlpipe validate` (which every run does first, also an all-cached one) builds the models that validation
    hooks check -- Phoenix's entry state computes its attitude quaternion from the published DCMs -- without scipy,
    pandas, pyarrow, numba or matplotlib."""
    for name in ("pathfinder.toml", "phoenix.toml"):
        assert _imported_by(["validate", str(REPO / "pipelines" / name)]) == [], name
