"""edlpipe.figures.render: figures rendered in forked workers are the same PNG bytes as rendered serially."""

import sys

import pytest

from edlpipe.figures.render import png_bytes, render_png

matplotlib = pytest.importorskip("matplotlib")


def _builder(k):
    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    def build():
        fig = Figure(figsize=(4, 3), layout="constrained")
        ax = fig.subplots()
        ax.plot(range(50), [((i * (k + 1)) % 17) ** 0.5 for i in range(50)], label=f"figure {k}")
        ax.set_xlabel("t (s)")
        ax.legend()
        return fig
    return build


def _figures(n=4):
    return [_builder(k)() for k in range(n)]


@pytest.mark.parametrize("workers", [0, 1, 2, 3])
def test_parallel_rendering_gives_the_serial_bytes(workers):
    figs = _figures()
    serial = [png_bytes(f, 80) for f in figs]
    assert render_png(figs, 80, workers) == serial
    assert len(set(serial)) == len(serial)  # four different figures, in order


@pytest.mark.parametrize("workers", [1, 2])
def test_builders_are_built_and_rendered_like_figures(workers):
    """The report hands over builders (built in the worker that renders them): same bytes as built figures."""
    serial = [png_bytes(f, 80) for f in _figures()]
    assert render_png([_builder(k) for k in range(4)], 80, workers) == serial


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forked workers on Linux only")
def test_rendering_uses_forked_workers(monkeypatch):
    import edlpipe.figures.render as R

    calls = []
    real = R._render_forked
    monkeypatch.setattr(R, "_render_forked", lambda *a: calls.append(a[2]) or real(*a))
    render_png(_figures(3), 60, 2)
    assert calls == [2]
    render_png(_figures(3), 60, 1)
    assert calls == [2]  # one worker: serial, in this process


def test_png_compression_level_keeps_the_pixels():
    # png_bytes encodes at a faster zlib level than PIL's default; PNG is lossless, so the image is the same
    import io

    import numpy as np
    from PIL import Image

    fig = _builder(2)()
    default = io.BytesIO()
    fig.savefig(default, format="png", dpi=80)
    ours = png_bytes(fig, 80)
    assert ours[:8] == b"\x89PNG\r\n\x1a\n"
    assert np.array_equal(np.asarray(Image.open(io.BytesIO(ours))), np.asarray(Image.open(default)))
