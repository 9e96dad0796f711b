"""Demo plugin for edlpipe, loaded through ``plugin_paths`` (no packaging needed).

It is the smallest complete example of a third-party plugin: four stages registered through the same hook as the
built-in ones. The framework's end-to-end tests run it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from edlpipe import Param, Stage, hookimpl


def _load(inputs, params, ctx):
    """Read a CSV table (comment lines start with #)."""
    df = pd.read_csv(params.source, comment="#")
    return {"table": df}


def _scale(inputs, params, ctx):
    """Multiply one column by a factor."""
    df = inputs["table"].copy()
    df[params.column] = df[params.column] * params.factor
    return {"table": df}


def _smooth(inputs, params, ctx):
    """Centred moving average over ``window`` samples."""
    df = inputs["table"].copy()
    kernel = np.ones(params.window) / params.window
    cols = [c for c in df.columns if c != "t_s"]
    for i, col in enumerate(cols):
        df[col] = np.convolve(df[col].to_numpy(), kernel, mode="same")
        ctx.progress(i + 1, len(cols), col)
    return {"table": df}


def _stats(inputs, params, ctx):
    """Peak value and its time."""
    df = inputs["table"]
    i = int(np.argmax(df[params.column].to_numpy()))
    out = pd.DataFrame({"peak_t_s": [float(df["t_s"].iloc[i])], "peak_m_s2": [float(df[params.column].iloc[i])]})
    return {"stats": out}


@hookimpl
def edlpipe_register_stages():
    return [
        Stage("demo_load_csv", _load, outputs=("table",),
              params=(Param("source", "path", doc="CSV file"),)),
        Stage("demo_scale", _scale, inputs=("table",), outputs=("table",),
              params=(Param("column", "str", "a_m_s2"), Param("factor", "float", 1.0, unit="1", min=0, min_exclusive=True))),
        Stage("demo_smooth", _smooth, inputs=("table",), outputs=("table",),
              params=(Param("window", "int", 5, unit="samples", min=1, max=1001),)),
        Stage("demo_stats", _stats, inputs=("table",), outputs=("stats",),
              params=(Param("column", "str", "a_m_s2"),)),
    ]
