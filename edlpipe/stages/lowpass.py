"""The ``lowpass`` stage: zero-phase Butterworth low-pass of accelerometer axes.

Adapter over :mod:`edlpipe.science.signal` (Karlgaard & Tynis 2019: 2nd order, 5 Hz, forward and backward; the
trajectory integration itself uses the unfiltered data). A non-uniform or gappy record is linearly resampled onto
a uniform grid at ``resample_hz`` first (grid anchored on the last sample so a uniform tail keeps its own sample
times); without ``resample_hz`` it is refused with :class:`~edlpipe.science.signal.NonUniformSamplingError`.

Flags of the output rows: a grid point that coincides with an input sample keeps that sample's flag; any other
grid point gets INTERPOLATED, the OR of its two bracketing samples' flags, and LOW_RATE exactly when the sample
that closes its interval is LOW_RATE (i.e. the point was interpolated across a 1 Hz interval, not measured).
NaN input (e.g. post-impact rows kept by despike) is refused: despike first. Every data problem is a one-line
:class:`~edlpipe.DataError` (exit 2) naming the input's file (``attrs["meta"]["source"]``): times not finite or not
strictly increasing, too few samples for the forward-backward filter, a non-uniform record without ``resample_hz``,
a cutoff at or above the Nyquist frequency of the input's own sampling. ``attrs["meta"]["lowpass_n_interpolated"]``
counts the grid points made by resampling.
"""

from __future__ import annotations

import numpy as np

from edlpipe import Input, Param, Stage, hookimpl
from edlpipe.errors import DataError
from edlpipe.science import flags as F
from edlpipe.science.signal import (NonUniformSamplingError, butter_sos, check_uniform, is_uniform,
                                    lowpass_filtfilt, resample_uniform, sosfiltfilt_padlen)
from edlpipe.adapters.records import check_record_times, input_label

__all__ = ["LOWPASS"]

_AXES = ("a_x_m_s2", "a_y_m_s2", "a_z_m_s2")


def _run_lowpass(inputs, params, ctx):
    """Zero-phase Butterworth low-pass (second-order sections, forward-backward) of the acceleration axes."""
    df = inputs["accel"]
    axes = [c for c in _AXES if c in df.columns]
    where = input_label(df)
    if not axes:
        raise DataError(f"{where}: no a_x_m_s2 / a_y_m_s2 / a_z_m_s2 column; has {list(df.columns)}")
    t = check_record_times(df)
    Y = df[axes].to_numpy(dtype=float)
    flag = df["flag"].to_numpy(dtype=np.int64) if "flag" in df.columns else np.zeros(t.size, np.int64)
    if not np.all(np.isfinite(Y)):
        n = int((~np.isfinite(Y)).any(axis=1).sum())
        raise DataError(f"{where}: {n} row(s) have NaN/inf accelerations; run despike (fill) first")
    meta = dict(df.attrs.get("meta", {}))
    resampled = False
    if params.resample_hz is None or is_uniform(t):
        try:
            fs = 1.0 / check_uniform(t)
        except NonUniformSamplingError as exc:
            raise DataError(f"{where}: {exc}") from None
        t_new, Y_new, flag_new = t, Y, flag
    else:
        t_new, Y_new, on = resample_uniform(t, Y, params.resample_hz, anchor_s=t[-1])
        fs = params.resample_hz
        k = np.clip(np.searchsorted(t, t_new, side="left"), 1, t.size - 1)  # interval (t[k-1], t[k]]
        nearest = np.where(np.abs(t[k] - t_new) < np.abs(t[k - 1] - t_new), k, k - 1)
        interp_flag = (flag[k - 1] | flag[k]) & ~np.int64(F.LOW_RATE)
        interp_flag |= F.INTERPOLATED | (flag[k] & F.LOW_RATE)
        flag_new = np.where(on, flag[nearest], interp_flag).astype(np.int64)
        resampled = True
        ctx.warn(f"lowpass: non-uniform input resampled to {fs:g} Hz ({int((~on).sum())} interpolated points)")
        meta["lowpass_n_interpolated"] = int((~on).sum())
    if not params.cutoff_hz < fs / 2:
        raise DataError(f"{where}: cutoff_hz = {params.cutoff_hz:g} Hz is not below the Nyquist frequency of the "
                        f"input ({fs / 2:g} Hz, from its {fs:g} Hz sampling); lower cutoff_hz or set resample_hz")
    need = _min_samples(params.order, params.cutoff_hz, fs)
    if t_new.size < need:
        raise DataError(f"{where}: {t_new.size} samples on the filter's grid; the forward-backward Butterworth of "
                        f"order {params.order} needs at least {need}")
    out_Y = lowpass_filtfilt(Y_new, fs, params.order, params.cutoff_hz)
    out = df.iloc[:0].copy() if resampled else df.copy()
    if resampled:
        out = out.reindex(range(t_new.size))
        out["t_s"] = t_new
    out[axes] = out_Y
    out["flag"] = flag_new
    out = out.reset_index(drop=True)
    meta.update(lowpass_order=int(params.order), lowpass_cutoff_hz=float(params.cutoff_hz),
                lowpass_fs_hz=float(fs), lowpass_method="Butterworth, sosfiltfilt (zero phase)",
                resampled=resampled)
    out.attrs["meta"] = meta
    return {"accel": out}


def _min_samples(order: int, cutoff_hz: float, fs_hz: float) -> int:
    """Fewest samples the forward-backward filter accepts: one more than its pad length (as scipy's sosfiltfilt)."""
    return sosfiltfilt_padlen(butter_sos(order, cutoff_hz, fs_hz)) + 1


def _validate(params, ctx) -> list[str]:
    if params.resample_hz is not None and not params.cutoff_hz < params.resample_hz / 2:
        return [f"cutoff_hz must be below the Nyquist frequency of resample_hz = {params.resample_hz:g} Hz "
                f"({params.resample_hz / 2:g} Hz); got {params.cutoff_hz:g}"]
    return []


LOWPASS = Stage(
    name="lowpass",
    validate=_validate,
    func=_run_lowpass,
    inputs=(Input("accel", doc="despiked accelerometer record (no NaN; t_s, a_?_m_s2, flag)"),),
    outputs=("accel",),
    params=(
        Param("order", "int", 2, min=1, max=10, doc="Butterworth order of one pass (Karlgaard & Tynis: 2)"),
        Param("cutoff_hz", "float", 5.0, unit="Hz", min=0, min_exclusive=True,
              doc="-3 dB frequency of one pass (Karlgaard & Tynis: 5 Hz)"),
        Param("resample_hz", "float", None, unit="Hz", min=0, min_exclusive=True,
              doc="resample non-uniform input to this rate first; unset = refuse non-uniform input"),
    ),
)


@hookimpl
def edlpipe_register_stages():
    return [LOWPASS]
