"""The CLI runs its start-up with the cyclic garbage collector off (issue 15: ~100,000 long-lived objects, no
garbage); the stages must compute with it on again, or a long cold run could hold every reference cycle it makes.
Checked in a real `edlpipe run` process (the console-script `main`), with a plugin stage that reports it."""

import json

import pandas as pd

PROBE = '''
import gc

import pandas as pd

from edlpipe import Stage, hookimpl


def _probe(inputs, params, ctx):
    """Report whether the garbage collector is on while a stage computes."""
    return {"table": pd.DataFrame({"gc_enabled": [gc.isenabled()], "frozen": [gc.get_freeze_count() > 0]})}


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


def test_stages_compute_with_the_garbage_collector_on(demo, edl, helpers, tmp_path):
    helpers.add_plugin(demo, "gc_probe.py", PROBE)
    demo.write_text(demo.read_text() + PROBE_STAGE)
    summary = tmp_path / "summary.json"
    proc = edl.subprocess("run", demo, "--summary-json", summary, cwd=tmp_path)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    stages = {s["name"]: s for s in json.loads(summary.read_text())["stages"]}
    state = pd.read_parquet(stages["gc_probe"]["outputs"]["gc_state"])
    assert bool(state["gc_enabled"].iloc[0]) and bool(state["frozen"].iloc[0])


def test_resume_gc_leaves_a_library_process_alone():
    import gc

    from edlpipe.cli import resume_gc

    assert gc.isenabled()
    before = gc.get_freeze_count()
    resume_gc()  # main() did not run in this process: nothing to resume, nothing frozen
    assert gc.isenabled() and gc.get_freeze_count() == before
