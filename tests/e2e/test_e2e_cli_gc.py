"""Process settings of the `edlpipe` command (issue 15), checked in real `edlpipe run` processes (the console-script
`main`) with a plugin stage that reports them: the start-up runs with the cyclic garbage collector off (~100,000
long-lived objects, no garbage) and the stages must compute with it on again, or a long cold run could hold every
reference cycle it makes; idle OpenBLAS workers sleep at once (OPENBLAS_THREAD_TIMEOUT=4) unless the user set it,
with the number of BLAS threads (which changes results in the last bits) left alone."""

import json
import os

import pandas as pd

PROBE = '''
import gc
import os

import pandas as pd

from edlpipe import Stage, hookimpl


def _probe(inputs, params, ctx):
    """Report whether the garbage collector is on while a stage computes."""
    return {"table": pd.DataFrame({"gc_enabled": [gc.isenabled()], "frozen": [gc.get_freeze_count() > 0],
                                   "blas_timeout": [os.environ.get("OPENBLAS_THREAD_TIMEOUT", "")],
                                   "blas_threads": [os.environ.get("OPENBLAS_NUM_THREADS", "unset")]})}


@hookimpl
def edlpipe_register_stages():
    return [Stage("gc_probe", _probe, inputs=("table",), outputs=("table",), doc="Report gc.isenabled().")]
'''

PROBE_STAGE = '''
[stages.gc_probe]
uses = "gc_probe"
inputs = { table = "smoothed" }
outputs = { table = "gc_state" }
'''


def _probe_run(demo, edl, tmp_path, env=None) -> pd.DataFrame:
    summary = tmp_path / "summary.json"
    proc = edl.subprocess("run", demo, "--summary-json", summary, "--force", "gc_probe", cwd=tmp_path, env=env)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    stages = {s["name"]: s for s in json.loads(summary.read_text())["stages"]}
    return pd.read_parquet(stages["gc_probe"]["outputs"]["gc_state"])


def test_stages_compute_with_the_garbage_collector_on(demo, edl, helpers, tmp_path):
    helpers.add_plugin(demo, "gc_probe.py", PROBE)
    demo.write_text(demo.read_text() + PROBE_STAGE)
    state = _probe_run(demo, edl, tmp_path)
    assert bool(state["gc_enabled"].iloc[0]) and bool(state["frozen"].iloc[0])


def test_idle_openblas_workers_sleep_unless_the_user_chose(demo, edl, helpers, tmp_path, monkeypatch):
    helpers.add_plugin(demo, "gc_probe.py", PROBE)
    demo.write_text(demo.read_text() + PROBE_STAGE)
    monkeypatch.delenv("OPENBLAS_THREAD_TIMEOUT", raising=False)
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    default = _probe_run(demo, edl, tmp_path)
    assert default["blas_timeout"].iloc[0] == "4" and default["blas_threads"].iloc[0] == "unset"
    assert _probe_run(demo, edl, tmp_path, env={"OPENBLAS_THREAD_TIMEOUT": "28"})["blas_timeout"].iloc[0] == "28"


def test_resume_gc_leaves_a_library_process_alone():
    import gc

    from edlpipe.cli import resume_gc

    assert gc.isenabled()
    before = gc.get_freeze_count()
    resume_gc()  # main() did not run in this process: nothing to resume, nothing frozen
    assert gc.isenabled() and gc.get_freeze_count() == before
