"""Sample quality flags: the bitmask held in every accelerometer dataset's ``flag`` column (int64).

The bits are the contract of ``docs/CONTRACTS.md`` ("Flags"). A sample may carry several bits, e.g. a despiked
sample is ``SPIKE | INTERPOLATED``. Bits are set with ``|`` and tested with :func:`has`.

References
----------
Withers, P., Towner, M. C., Hathi, B., Zarnecki, J. C. (2003), Analysis of entry accelerometer data: a case study
of Mars Pathfinder, Planet. Space Sci. 51, 541-561, section 3.1 (artefacts: exact-zero outliers, corrupted data
after gain-state changes, post-impact spikes, 1 Hz early segment).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "GAIN_SWITCH_FILL",
    "DROPOUT_ZERO",
    "SWITCH_WINDOW",
    "SPIKE",
    "POST_IMPACT",
    "INTERPOLATED",
    "LOW_RATE",
    "PRE_ENTRY",
    "FLAG_NAMES",
    "has",
    "names",
]

GAIN_SWITCH_FILL = 1
"""Reader: the sample is a fill after an accelerometer range switch, not a measurement (value NaN)."""
DROPOUT_ZERO = 2
"""Despike: exact-zero dropout removed and filled (Withers et al. 2003, section 3.1)."""
SWITCH_WINDOW = 4
"""Despike: inside the window after a gain/range switch, removed and filled."""
SPIKE = 8
"""Despike: isolated spike found by the Hampel (rolling median / MAD) filter, removed and filled."""
POST_IMPACT = 16
"""Despike: after impact, removed (not filled)."""
INTERPOLATED = 32
"""The value is an interpolation (a fill, or resampling onto a uniform grid)."""
LOW_RATE = 64
"""The sample comes from (or, after resampling, lies within) a low-rate (1 Hz) segment of the record."""
PRE_ENTRY = 128
"""The sample precedes the entry epoch (kept only on request)."""

FLAG_NAMES = {
    GAIN_SWITCH_FILL: "GAIN_SWITCH_FILL",
    DROPOUT_ZERO: "DROPOUT_ZERO",
    SWITCH_WINDOW: "SWITCH_WINDOW",
    SPIKE: "SPIKE",
    POST_IMPACT: "POST_IMPACT",
    INTERPOLATED: "INTERPOLATED",
    LOW_RATE: "LOW_RATE",
    PRE_ENTRY: "PRE_ENTRY",
}
"""Bit value -> name, in bit order."""


def has(flag, bit: int) -> np.ndarray:
    """Boolean array: which entries of ``flag`` (int array) carry ``bit`` (one bit or an OR of bits: any)."""
    return (np.asarray(flag, dtype=np.int64) & np.int64(bit)) != 0


def names(value: int) -> list[str]:
    """Names of the bits set in one flag value, in bit order (``names(40) == ['SPIKE', 'INTERPOLATED']``)."""
    return [name for bit, name in FLAG_NAMES.items() if int(value) & bit]
