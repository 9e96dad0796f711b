"""Benchmark: the Pathfinder ``ekf`` stage on the compiled kernels against the pure-numpy path, paired.

In one process, with the upstream datasets cached once, the ``ekf`` stage of pipelines/pathfinder.toml is
recomputed (``--force ekf``) alternately on three paths: ``compiled`` (the whole filter in one compiled loop,
edlpipe/science/flight_filter.py), ``python-driver`` (the compiled transition and filter-core kernels called from
the Python driver kalman.run_filter, as before the compiled loop; forced by making the stage find no compiled
measurement forms) and ``reference`` (``EDLPIPE_JIT=0``, the numpy reference: FlightModel.rhs over the embedded
DOP853 of science/rk.py, the numpy filter core; ``--no-reference`` skips it: ~30 s a round). Reported: the
stage's seconds (median of the rounds, wall and CPU), seconds per filter epoch, the ratios, and the agreement of
each output with the reference (or the Python driver): the largest deviation of the smoothed estimate in units
of its sigma, of the sigmas (relative), and the innovation statistics. The first compiled round loads (or
compiles) the kernels and is reported apart. From the repository root::

    python benchmarks/bench_ekf.py [--rounds 3] [--no-reference] [--integrators] [--transitions] [--sensitivity]

``--transitions`` times the compiled forward-difference transition kernel alone, replaying the stage's 7,799
(t_a, t_b, X_a) calls (CPU, best and median of the rounds; accepted DOP853 steps per call). ``--sensitivity`` runs
the stage's filter (the Python driver and the compiled loop) from the entry radius moved by 1e-9 m and 1e-6 m and
prints how far the smoothed estimate moves in units of its sigma: the round-off sensitivity the paths' agreement is
to be judged against.

``--integrators`` instead times the numpy path's batched FD propagation over the filter's 1/32 s intervals with
science/rk.py's integrate_embedded against scipy's solve_ivp (the same algorithm, with and without solve_ivp's
per-call set-up).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from edlpipe.runner import Session

REPO = Path(__file__).resolve().parents[1]
COLS = {"alt_m": "alt_sigma_m", "v_rel_m_s": "v_rel_sigma_m_s", "fpa_rel_deg": "fpa_sigma_deg",
        "lat_deg": "lat_sigma_deg", "lon_deg": "lon_sigma_deg", "heading_rel_deg": "heading_sigma_deg",
        "ln_rho_bias": "ln_rho_bias_sigma"}


def _run(session, path):
    import edlpipe.stages.kalman as stage

    os.environ["EDLPIPE_JIT"] = "0" if path == "reference" else "1"
    forms = stage.compiled_filter_forms
    if path == "python-driver":
        stage.compiled_filter_forms = lambda *a: None  # the stage then runs kalman.run_filter
    try:
        c0, w0 = time.process_time(), time.perf_counter()
        session.run(until="ekf", force=["ekf"])
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        return wall, cpu, session.load_dataset("trajectory"), session.load_dataset("innovations")
    finally:
        os.environ.pop("EDLPIPE_JIT")
        stage.compiled_filter_forms = forms


def _compare(a, b, label):
    """Print the agreement of outputs ``a`` with ``b`` ((trajectory, innovations) pairs)."""
    (tj, ij), (tr, ir) = a, b
    worst, worst_sig = {}, {}
    for col, sig in COLS.items():
        if col not in tr:
            continue
        d = tj[col].to_numpy() - tr[col].to_numpy()
        if col in ("lon_deg", "heading_rel_deg"):
            d = (d + 180.0) % 360.0 - 180.0
        dev = np.abs(d) / tr[sig].to_numpy()
        worst[col] = (float(dev.max()), float(tr["t_s"].to_numpy()[np.argmax(dev)]), float(np.percentile(dev, 99)))
        worst_sig[sig] = float(np.max(np.abs(tj[sig].to_numpy() / tr[sig].to_numpy() - 1.0)))
    print(f"{label}: smoothed estimate, max |a - b| / sigma (at t; 99th percentile): "
          + ", ".join(f"{k} {v:.4f} ({t:.1f} s; {p:.4f})" for k, (v, t, p) in worst.items()))
    print(f"{label}: sigmas, max relative difference: " + ", ".join(f"{k} {v:.2e}" for k, v in worst_sig.items()))
    for name, g in ir.groupby("measurement"):
        h = ij[ij["measurement"] == name]
        inside = lambda f: float(np.mean(np.abs(f["innovation"]) <= 3 * f["innovation_sigma"]))  # noqa: E731
        print(f"{label}: innovations {name}: inside 3 sigma {inside(h):.4f} vs {inside(g):.4f}; mean NIS "
              f"{h['nis'].mean():.4f} vs {g['nis'].mean():.4f}")


def _captured_reconstruct(pipeline: str):
    """``(reconstruct, args, kwargs)`` of the ekf stage's own call of ``stages.kalman.reconstruct`` (one run)."""
    import edlpipe.stages.kalman as stage

    captured = {}
    original = stage.reconstruct

    def spy(*a, **k):
        captured["call"] = (a, k)
        return original(*a, **k)

    cache = Path(tempfile.mkdtemp(prefix="edlpipe-bench-ekf-"))
    stage.reconstruct = spy
    try:
        Session(Path(pipeline), cache).run(until="ekf")
    finally:
        stage.reconstruct = original
        shutil.rmtree(cache, ignore_errors=True)
    a, k = captured["call"]
    return original, a, {**k, "progress": None, "warn": None}


def _transitions(pipeline: str, rounds: int) -> None:
    from edlpipe.science import flight_kernels as fk

    reconstruct, a, k = _captured_reconstruct(pipeline)
    fm = a[0]
    cfm = fm.compiled()
    calls = []
    original = fm.transition_function

    def recording(*ta, **tk):
        inner = original(*ta, **tk)

        def transition(t0, t1, X):
            calls.append((float(t0), float(t1), np.array(X, float)))
            return inner(t0, t1, X)
        return transition

    fm.transition_function = recording
    reconstruct(*a, **{**k, "driver": "python"})
    del fm.transition_function
    n = calls[0][2].size
    from edlpipe.science.kalman import FD_MAX_STEP, FD_REL_STEP
    from edlpipe.science.flight_model import DEFAULT_ATOL
    from edlpipe.stages.kalman import BIAS_ATOL

    atol = np.array(tuple(DEFAULT_ATOL) + (BIAS_ATOL,) * (n - 6))
    min_step = np.array([0.0] * 6 + [FD_MAX_STEP] * (n - 6))
    args = (FD_REL_STEP, FD_MAX_STEP, min_step, cfm.breakpoints, float(k.get("rtol", 1e-10)), atol, *cfm.tableau,
            *cfm.flat)
    kernel = fk.transition_entry_kernel.dispatcher
    X1, Phi = np.empty(n), np.empty((n, n))
    steps = [kernel(t0, t1, X, *args, X1, Phi) for t0, t1, X in calls]
    times = []
    for _ in range(rounds):
        c0 = time.process_time()
        for t0, t1, X in calls:
            kernel(t0, t1, X, *args, X1, Phi)
        times.append(time.process_time() - c0)
    print(f"compiled FD-STM transitions of the ekf stage: {len(calls)} calls, {n} states, "
          f"{np.mean(steps):.2f} DOP853 steps per call; {min(times):.3f} s CPU best, {statistics.median(times):.3f} s "
          f"median of {rounds} ({min(times) / len(calls) * 1e6:.1f} us per call)")
    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")


def _sensitivity(pipeline: str) -> None:
    reconstruct, a, k = _captured_reconstruct(pipeline)
    for driver in ("python", "auto"):
        base = reconstruct(*a, **{**k, "driver": driver})
        sig = np.sqrt(np.einsum("kii->ki", base.P_smooth))
        for eps in (1e-9, 1e-6):
            X0 = np.array(k["X0"], float)
            X0[0] += eps
            res = reconstruct(*a, **{**k, "X0": X0, "driver": driver})
            dev = np.max(np.abs(res.X_smooth - base.X_smooth) / sig, axis=1)
            print(f"driver {driver:<6}: entry radius + {eps:g} m moves the smoothed estimate by up to {dev.max():.4f} "
                  f"sigma (at {base.t[np.argmax(dev)]:.1f} s; 99th percentile {np.percentile(dev, 99):.4f})")


def _integrators(pipeline: str, rounds: int) -> None:
    from edlpipe.adapters.flight_model import flight_model_from_params
    from edlpipe.adapters.trajectory import states_from_trajectory
    from edlpipe.cache import read_parquet
    from edlpipe.science.stm import propagate_batched
    from edlpipe.stage import Params

    cache = Path(tempfile.mkdtemp(prefix="edlpipe-bench-rk-"))
    try:
        s = Session(Path(pipeline), cache)
        res = {r.name: r for r in s.run(until="nominal_trajectory")}
        node = next(n for n in s.pipeline.nodes if n.id == "ekf")
        params = Params(s._build_params(node))
        atm = read_parquet(res["nominal_atmosphere"].outputs["atmosphere_nominal"])
        fm = flight_model_from_params({"atmosphere": atm}, params, None, True)
        t, X = states_from_trajectory(read_parquet(res["nominal_trajectory"].outputs["trajectory_nominal"]))
        picks = range(100, min(len(t) - 1, 1300), 40)
        seg = lambda tm: int(fm.segment_index(tm))  # noqa: E731
        atol = (1e-4, 1e-12, 1e-12, 1e-7, 1e-11, 1e-11, 1e-12)
        times = {"embedded": [], "solve_ivp": []}
        for _ in range(rounds):
            for integ in times:
                c0 = time.process_time()
                for i in picks:
                    x = np.concatenate([X[i], [0.01]])
                    propagate_batched(fm.rhs, t[i], t[i] + 1 / 32, np.vstack([x, x + np.diag(np.full(7, 1e-4))]),
                                      breakpoints=fm.breakpoints(), segment_of=seg, rtol=1e-10, atol=atol,
                                      integrator=integ)
                times[integ].append((time.process_time() - c0) / len(picks))
        for integ, ts in times.items():
            print(f"numpy path, batched 7-state FD propagation over 1/32 s, {integ:<9}: "
                  f"{statistics.median(ts) * 1e3:.2f} ms CPU (median of {rounds} rounds of {len(picks)})")
        d = statistics.median(times["solve_ivp"]) - statistics.median(times["embedded"])
        print(f"solve_ivp's set-up saved by integrate_embedded: {d * 1e3:.2f} ms per call "
              f"({d / statistics.median(times['solve_ivp']):.1%})")
    finally:
        shutil.rmtree(cache, ignore_errors=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--pipeline", default=str(REPO / "pipelines" / "pathfinder.toml"))
    ap.add_argument("--integrators", action="store_true")
    ap.add_argument("--no-reference", action="store_true", help="skip the numpy reference path (~30 s a round)")
    ap.add_argument("--transitions", action="store_true")
    ap.add_argument("--sensitivity", action="store_true")
    args = ap.parse_args(argv)
    if args.integrators:
        os.environ["EDLPIPE_JIT"] = "0"
        return _integrators(args.pipeline, args.rounds)
    if args.transitions:
        return _transitions(args.pipeline, args.rounds)
    if args.sensitivity:
        return _sensitivity(args.pipeline)
    paths = ("compiled", "python-driver") + (() if args.no_reference else ("reference",))
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    cache = Path(tempfile.mkdtemp(prefix="edlpipe-bench-ekf-"))
    try:
        sessions = {}
        for path in ("compiled", "reference"):  # keys differ by path: each path has its own upstream entries
            if path == "reference" and args.no_reference:
                continue
            os.environ["EDLPIPE_JIT"] = "1" if path == "compiled" else "0"
            sessions[path] = Session(Path(args.pipeline), cache)
            sessions[path].run(until="ekf")
            os.environ.pop("EDLPIPE_JIT")
        sessions["python-driver"] = sessions["compiled"]
        first = _run(sessions["compiled"], "compiled")
        print(f"first compiled ekf run in this process (kernels loaded from numba's cache or compiled): "
              f"{first[0]:.2f} s wall, {first[1]:.2f} s CPU")
        times = {p: [] for p in paths}
        out = {}
        for _ in range(args.rounds):
            for path in times:
                wall, cpu, traj, innov = _run(sessions[path], path)
                times[path].append((wall, cpu))
                out[path] = (traj, innov)
        n_epochs = len(out["compiled"][0])
        med = {p: (statistics.median(w for w, _ in t), statistics.median(c for _, c in t)) for p, t in times.items()}
        for p, (w, c) in med.items():
            print(f"ekf stage, {p:<13} {w:7.2f} s wall {c:7.2f} s CPU  ({c / n_epochs * 1e6:7.1f} us CPU per epoch, "
                  f"{n_epochs} epochs, median of {args.rounds})")
        for p in paths[1:]:
            print(f"{p} / compiled: {med[p][0] / med['compiled'][0]:.1f}x wall, {med[p][1] / med['compiled'][1]:.1f}x "
                  f"CPU")
        _compare(out["compiled"], out["python-driver"], "compiled vs python-driver")
        if "reference" in out:
            _compare(out["compiled"], out["reference"], "compiled vs reference")
            _compare(out["python-driver"], out["reference"], "python-driver vs reference")
        print(f"load average after: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    finally:
        shutil.rmtree(cache, ignore_errors=True)


if __name__ == "__main__":
    main()
