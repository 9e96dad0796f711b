"""The ``edlpipe`` command line (click). One module per command, imported only when that command is invoked (or
listed by ``--help``): ``edlpipe run`` does not pay for ``export`` or ``new-plugin``."""

from __future__ import annotations

import gc
import importlib
import os
import sys
import traceback
from collections.abc import MutableMapping

import click

from .. import __version__
from ..errors import MAX_LINE_CHARS, EdlpipeError, shorten

__all__ = ["cli", "main"]


def _error(line: str) -> None:
    """One ``error:`` line on stderr, cut to MAX_LINE_CHARS whatever produced it."""
    click.echo(f"error: {shorten(line, MAX_LINE_CHARS)}", err=True)


class _Group(click.Group):
    """Turns user-facing errors into one line per problem on stderr and their exit code (traceback with --debug);
    command-line usage errors too (one line, exit 2)."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode, **extra)
        try:
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.UsageError as exc:
            cmd = exc.ctx.command_path if exc.ctx is not None else (prog_name or "edlpipe")
            message = " ".join(exc.format_message().split())
            _error(f"{cmd}: {message} (see {cmd} --help)")
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            _error(" ".join(exc.format_message().split()))
            sys.exit(exc.exit_code)
        except click.Abort:
            _error("aborted")
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except EdlpipeError as exc:
            debug = bool(ctx.obj and ctx.obj.get("debug"))
            if debug:
                tb = getattr(exc, "traceback", None) or traceback.format_exc()
                click.echo(tb, err=True)
            for line in str(exc).splitlines() or [type(exc).__name__]:
                _error(line)
            ctx.exit(exc.exit_code)
        except (click.exceptions.Exit, click.ClickException, click.Abort):
            raise
        except KeyboardInterrupt:
            _error("interrupted (nothing half-written is trusted by a later run)")
            ctx.exit(130)
        except RecursionError:  # input nested deeper than some check foresaw: still one line
            if ctx.obj and ctx.obj.get("debug"):
                click.echo(traceback.format_exc(), err=True)
            _error("input nested too deeply (RecursionError); reduce the nesting of lists or tables")
            ctx.exit(2)
        except Exception as exc:  # a defect in edlpipe or a plugin outside any stage: still one line, exit 1
            if ctx.obj and ctx.obj.get("debug"):
                click.echo(traceback.format_exc(), err=True)
            first = (str(exc).splitlines() or [""])[0]
            _error(f"internal error: {type(exc).__name__}: {first} (edlpipe --debug ... shows the traceback)")
            ctx.exit(1)


@click.group(cls=_Group, name="edlpipe")
@click.option("--debug", is_flag=True, envvar="EDLPIPE_DEBUG", help="Show Python tracebacks for errors.")
@click.version_option(__version__, package_name="edlpipe")  # the version given: importlib.metadata not imported
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """Reconstruct entry, descent and landing trajectories and atmospheres from flight telemetry."""
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug


COMMANDS = {
    "run": "run", "validate": "validate", "status": "status", "show": "show", "export": "export",
    "plugins": "plugins", "clean": "clean", "verify": "verify", "dag": "dag", "new-plugin": "new_plugin",
}
"""Command name -> its module in this package (which defines ``command``)."""


class _LazyCommands(MutableMapping):
    """``cli.commands``: command name -> click command, each module imported on first access (click reads a
    group's commands only through this mapping: ``get``, ``[]``, iteration for listings and suggestions)."""

    def __init__(self, modules: dict[str, str]):
        self._modules = dict(modules)
        self._loaded: dict[str, click.Command] = {}

    def __getitem__(self, name: str) -> click.Command:
        if name not in self._loaded:
            if name not in self._modules:
                raise KeyError(name)
            command = importlib.import_module(f".{self._modules[name]}", __name__).command
            if command.name != name:  # a renamed command must be renamed in COMMANDS too
                raise RuntimeError(f"edlpipe.cli.{self._modules[name]} defines command {command.name!r}, "
                                   f"registered as {name!r}")
            self._loaded[name] = command
        return self._loaded[name]

    def __setitem__(self, name: str, command: click.Command) -> None:  # click.Group.add_command
        self._loaded[name] = command
        self._modules.setdefault(name, "")

    def __delitem__(self, name: str) -> None:
        self._modules.pop(name)
        self._loaded.pop(name, None)

    def __iter__(self):
        return iter(self._modules)

    def __len__(self) -> int:
        return len(self._modules)


cli.commands = _LazyCommands(COMMANDS)


_gc_deferred = False


def main() -> None:  # console-script entry point
    """``edlpipe ...``.

    Garbage collection around start-up and shutdown, which allocate ~100,000 long-lived objects (modules, classes,
    declarations) and next to no garbage: the cyclic collector is off until the command has opened its session
    (:func:`resume_gc`, called by ``open_session``: imports, plugin registration, validation and keys done), then
    on again for what the stages compute, with the start-up's objects frozen out of its way (:func:`gc.freeze`).
    At exit everything alive is frozen too, so the collections of interpreter shutdown skip it (memory is still
    freed by reference counting). About 25-30 ms of an all-cached run; a library user's process is not touched."""
    global _gc_deferred
    # OpenBLAS worker threads sleep at once when idle unless the user chose otherwise (set before numpy is imported:
    # its BLAS reads the variable when it loads). numpy's and scipy's OpenBLAS each start a worker per core at import
    # that spins for 2^28 cycles (~0.1 s) by default: 35-50 ms of CPU in every run (a quarter of an all-cached one)
    # and contention for the core the run needs. The number of threads is NOT changed (that changes the last bits
    # of large matrix products, e.g. the Phoenix simulator's output); a cold Pathfinder run takes the same CPU.
    os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")
    _gc_deferred = gc.isenabled()
    gc.disable()
    try:
        cli.main(prog_name="edlpipe")
    finally:
        gc.freeze()


def resume_gc() -> None:
    """End of the CLI's start-up: the cyclic garbage collector back on (if :func:`main` turned it off), with every
    object allocated so far moved to its permanent generation. No-op otherwise (tests, library use)."""
    global _gc_deferred
    if _gc_deferred:
        _gc_deferred = False
        gc.freeze()
        gc.enable()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
