"""Options shared by several commands."""

from __future__ import annotations

from pathlib import Path

import click

pipeline_argument = click.argument(
    "pipeline", type=click.Path(dir_okay=False, path_type=Path), metavar="PIPELINE"
)
cache_dir_option = click.option(
    "--cache-dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Cache folder (default: $EDLPIPE_CACHE_DIR, else .edlpipe-cache/ beside the pipeline file).",
)


def _parse_sets(ctx, param, values):
    from ..overrides import parse_override

    try:
        return tuple(parse_override(v) for v in values)
    except ValueError as exc:
        raise click.BadParameter(str(exc).split(": ", 1)[-1], ctx=ctx, param=param) from None


set_option = click.option(
    "--set", "overrides", multiple=True, metavar="KEY=VALUE", callback=_parse_sets,
    help="Override a value of the pipeline file (repeatable): KEY a dotted TOML key (stages.lowpass.cutoff_hz, "
         "constants.landing_radius_m), VALUE a TOML value or a bare string; paths are relative to the current "
         "directory. Validated like the file; changes the cache key like an edit would.",
)


def open_session(pipeline: Path, cache_dir=None, overrides=()):
    """A :class:`edlpipe.runner.Session` for PIPELINE (with ``--set`` overrides); its validation warnings (one line
    each) go to stderr."""
    from ..runner import Session

    from ..errors import MAX_LINE_CHARS, shorten

    from . import resume_gc

    session = Session(pipeline, cache_dir, overrides=overrides)
    for line in session.pipeline.warnings:
        click.echo(f"warning: {shorten(line, MAX_LINE_CHARS)}", err=True)
    resume_gc()  # start-up done: what the command computes from here on gets the garbage collector again
    return session
