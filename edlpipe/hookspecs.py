"""Every hook edlpipe calls, in one place (pluggy project name ``edlpipe``).

Registration hooks return **lists** of declarations; the plugin manager collects the lists of every plugin.
Built-in stages and models are registered through exactly these hooks, like mission and third-party plugins.
Lifecycle hooks are called by the runner around each stage, always with keyword arguments.
"""

from __future__ import annotations

import pluggy

hookspec = pluggy.HookspecMarker("edlpipe")


@hookspec
def edlpipe_register_stages():
    """Register stages.

    Called once per plugin manager, when the runner (or ``edlpipe plugins``) builds its stage table.

    Returns
    -------
    list of edlpipe.Stage
        The stages this plugin provides. Stage names must be unique across all plugins.
    """


@hookspec
def edlpipe_register_readers():
    """Register telemetry readers (model kind ``reader``).

    A reader turns a raw telemetry file into a table with SI units and time in seconds.

    Returns
    -------
    list of edlpipe.ModelSpec
        Each with ``kind="reader"``; the built object has ``read(path) -> pandas.DataFrame``.
    """


@hookspec
def edlpipe_register_aero_models():
    """Register aerodynamic models (model kind ``aero``).

    Returns
    -------
    list of edlpipe.ModelSpec
        Each with ``kind="aero"``; the built object has ``coefficients(alpha_rad, mach, knudsen=None)``
        returning ``(C_A, C_N)``.
    """


@hookspec
def edlpipe_register_atmosphere_models():
    """Register atmosphere models (model kind ``atmosphere``).

    Returns
    -------
    list of edlpipe.ModelSpec
        Each with ``kind="atmosphere"``; the built object has ``density(alt_m)``.
    """


@hookspec
def edlpipe_register_gravity_models():
    """Register gravity models (model kind ``gravity``).

    Returns
    -------
    list of edlpipe.ModelSpec
        Each with ``kind="gravity"``; the built object has ``acceleration(r_m)`` (m/s^2, same frame as r).
    """


@hookspec
def edlpipe_register_measurement_models():
    """Register Kalman-filter measurement models (model kind ``measurement``), one per instrument.

    Returns
    -------
    list of edlpipe.ModelSpec
        Each with ``kind="measurement"``; the built object gives ``h(t, X)``, ``H(t, X)`` and ``R(t)`` and names
        the input dataset and columns it reads.
    """


@hookspec
def edlpipe_register_entry_states():
    """Register entry-state models (model kind ``entry_state``): published initial states and their
    conversion to an inertial state.

    Returns
    -------
    list of edlpipe.ModelSpec
        Each with ``kind="entry_state"``.
    """


@hookspec
def edlpipe_before_stage(pipeline, stage_id, stage, key):
    """Called by the runner just before a stage is computed or loaded from the cache.

    Parameters
    ----------
    pipeline : str
        Pipeline name.
    stage_id : str
        The stage's id in the pipeline file.
    stage : edlpipe.Stage
        The registered stage.
    key : str
        The stage's cache key.

    Return value is ignored.
    """


@hookspec
def edlpipe_after_stage(pipeline, stage_id, stage, key, cache_hit, seconds, outputs):
    """Called by the runner after a stage finished (computed, or loaded from the cache).

    Parameters
    ----------
    pipeline, stage_id, stage, key
        As for :func:`edlpipe_before_stage`.
    cache_hit : bool
        True if the outputs came from a valid cache entry.
    seconds : float
        Wall time of the stage (compute and save, or load).
    outputs : dict of str to pathlib.Path
        Dataset name -> Parquet path of each output.

    Return value is ignored.
    """


@hookspec
def edlpipe_stage_error(pipeline, stage_id, stage, key, error):
    """Called by the runner when a stage raised; the run then stops with a non-zero exit and nothing of the
    failed stage is left in the cache.

    Parameters
    ----------
    pipeline, stage_id, stage, key
        As for :func:`edlpipe_before_stage`.
    error : BaseException
        The exception the stage raised.

    Return value is ignored.
    """
