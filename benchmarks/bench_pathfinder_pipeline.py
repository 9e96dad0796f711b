"""Benchmark of a cold run of the Mars Pathfinder pipeline (pipelines/pathfinder.toml) and its hot spots.

Runs the whole pipeline in a fresh temporary cache directory, prints every stage's seconds from the runner's
results (the ``ekf`` stage dominates: ~7800 finite-difference STM propagations), and times the aero model's
``coefficients`` call the flight model makes at every right-hand-side evaluation (one alpha, a stack of 7 Mach
numbers: the reference state and its 6 perturbations) and a scalar call. Not a test. From the repository root::

    python benchmarks/bench_pathfinder_pipeline.py [--repeat-aero 20000] [--keep-cache]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

from edlpipe.runner import Session

REPO = Path(__file__).resolve().parents[1]


def _aero_call_us(n: int) -> tuple[float, float]:
    from edlpipe_pathfinder.aero import pathfinder_table4

    tab = pathfinder_table4()
    mach = np.linspace(5.0, 35.0, 7)
    stack = min(timeit.repeat(lambda: tab.coefficients(0.03, mach), number=n, repeat=3)) / n * 1e6
    scalar = min(timeit.repeat(lambda: tab.coefficients(0.03, 20.0), number=n, repeat=3)) / n * 1e6
    return stack, scalar


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pipeline", nargs="?", default=str(REPO / "pipelines" / "pathfinder.toml"))
    ap.add_argument("--repeat-aero", type=int, default=20000)
    ap.add_argument("--keep-cache", action="store_true", help="keep the temporary cache directory")
    args = ap.parse_args(argv)

    stack_us, scalar_us = _aero_call_us(args.repeat_aero)
    print(f"aero coefficients (pathfinder_table4, PCHIP): {stack_us:.1f} us per call (1 alpha x 7 Mach), "
          f"{scalar_us:.1f} us per scalar call")

    cache = Path(tempfile.mkdtemp(prefix="edlpipe-bench-"))
    try:
        t0 = time.perf_counter()
        results = Session(Path(args.pipeline), cache).run()
        wall = time.perf_counter() - t0
        print(f"cold run of {Path(args.pipeline).name} in {cache}: {wall:.1f} s wall")
        for r in results:
            print(f"  {r.name:<28} {r.status:<7} {r.seconds:8.2f} s")
        ekf = [r.seconds for r in results if r.name == "ekf"]
        print(f"ekf stage: {ekf[0]:.2f} s" if ekf else "ekf stage: not in this pipeline")
        print(f"sum of stages: {sum(r.seconds for r in results):.1f} s")
    finally:
        if args.keep_cache:
            print(f"cache kept: {cache}")
        else:
            shutil.rmtree(cache, ignore_errors=True)


if __name__ == "__main__":
    main()
