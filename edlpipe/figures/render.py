"""PNG files of report figures, built and rendered in parallel in forked processes where that is safe.

Building a figure (~0.03-0.1 s) and rendering it (layout, ticks, text, Agg rasterisation, PNG encoding:
~0.1-0.7 s) is pure matplotlib work that holds the GIL, so threads do not help; processes do. On Linux the figures
are handed over as *builders* (zero-argument callables returning a Figure, e.g. closures over the stage's input
frames) and a small pool of *forked* workers builds and renders them: a worker inherits the builders and their data
(nothing is pickled but the PNG bytes it returns) and needs no imports, since matplotlib was imported before the
fork. Building and rendering are deterministic, so the files are the same bytes as a serial run (tested). Elsewhere
(no ``fork``: macOS defaults to spawn for a reason), with one worker, or if a pool cannot be used, the figures are
built and rendered one after the other in this process. Already built Figure objects are accepted too.
"""

from __future__ import annotations

import io
import os
import sys
import warnings

__all__ = ["png_bytes", "render_png"]


PNG_COMPRESS_LEVEL = 3
"""zlib level of the PNG files. PNG is lossless: every level gives the same pixels. Level 3 encodes the five
Pathfinder figures in 175 ms of CPU instead of 282 ms at PIL's default 6, for files 5 % larger (min of 3 rounds;
levels 1-3 cost the same: the time left is PIL's per-row filter choice); level 9 would take 0.9 s."""


def png_bytes(fig, dpi: int) -> bytes:
    """The figure (a matplotlib Figure, or a zero-argument callable that builds one) as PNG bytes at ``dpi``."""
    if callable(fig):
        fig = fig()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    return buf.getvalue()


_inherited: tuple = ()  # set in forked workers only (their own copy of this module): (figures, dpi)


def _take(figures, dpi) -> None:
    global _inherited  # runs in the worker, right after the fork
    _inherited = (figures, dpi)


def _render_one(i: int) -> bytes:
    figures, dpi = _inherited
    return png_bytes(figures[i], dpi)


def render_png(figures: list, dpi: int, workers: int = 0) -> list[bytes]:
    """PNG bytes of every figure, in order.

    Parameters
    ----------
    figures : list of matplotlib Figure or of zero-argument callables returning one
        Builders are called in the worker that renders the figure (building runs in parallel too); they must be
        pure (no I/O, no global state), as the report's figure builders are.
    dpi : int
        Resolution.
    workers : int
        Processes to render with: 0 = one per CPU (at most one per figure), 1 = serially in this process.
        Put the costliest figures first: the workers take them in order.
    """
    n = min(len(figures), os.cpu_count() or 1) if workers == 0 else min(len(figures), workers)
    if n > 1 and sys.platform.startswith("linux"):
        try:
            return _render_forked(figures, dpi, n)
        except (OSError, RuntimeError):  # no processes here (limits, a daemonic parent), a worker died: serially
            pass
    return [png_bytes(f, dpi) for f in figures]


def _render_forked(figures, dpi, n):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    ctx = multiprocessing.get_context("fork")
    with warnings.catch_warnings():
        # Python >= 3.12 warns on fork() in a process with threads (e.g. pyarrow's pool); the workers only run
        # matplotlib on the figures they inherit
        warnings.filterwarnings("ignore", message=r".*multi-threaded.*fork", category=DeprecationWarning)
        with ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_take,
                                 initargs=(list(figures), dpi)) as pool:
            return list(pool.map(_render_one, range(len(figures))))
