"""Plugin manager factory and the hookimpl marker.

The plugin manager is never built at import time: call :func:`make_plugin_manager`. Built-in stage and model
modules are registered the same way as mission plugins and third-party plugins, which are found through the
``edlpipe`` entry-point group (``[project.entry-points.edlpipe]`` in their ``pyproject.toml``) and through
``plugin_paths`` in a pipeline file.
"""

from __future__ import annotations

import difflib
import hashlib
import importlib
import importlib.util
import os
import re
import sys
from pathlib import Path
from types import FunctionType, MethodType, ModuleType
from typing import Iterable

import pluggy

from . import hookspecs
from .errors import EdlpipeError, shorten

__all__ = ["hookimpl", "BUILTIN_PLUGINS", "ENTRY_POINT_GROUP", "make_plugin_manager", "load_plugin_path"]

hookimpl = pluggy.HookimplMarker("edlpipe")

ENTRY_POINT_GROUP = "edlpipe"

BUILTIN_PLUGINS = (
    "edlpipe.stages.ingest",
    "edlpipe.stages.despike",
    "edlpipe.stages.lowpass",
    "edlpipe.stages.attitude",
    "edlpipe.stages.gravity",
    "edlpipe.stages.trajectory",
    "edlpipe.stages.nominal",
    "edlpipe.stages.kalman",
    "edlpipe.stages.kalman_imu",
    "edlpipe.stages.events",
    "edlpipe.stages.atmosphere",
    "edlpipe.stages.parachute",
    "edlpipe.stages.report",
    "edlpipe.stages.simulate",
    "edlpipe.stages.strapdown",
    "edlpipe.stages.tabulate",
)
"""Modules of built-in stages and models, registered like any other plugin."""


class PluginLoadError(EdlpipeError):
    """A plugin path or entry point could not be loaded (message names the path or entry point).

    A user-facing error (one line, exit code 2), also where no Session wraps it (``edlpipe plugins``)."""

    exit_code = 2


def make_plugin_manager(
    plugin_paths: Iterable[Path] = (),
    *,
    entry_points: bool = True,
    extra: Iterable[object] = (),
    builtins: bool = True,
) -> pluggy.PluginManager:
    """Build a fresh plugin manager.

    Parameters
    ----------
    plugin_paths : iterable of Path
        Local ``.py`` files or folders (every ``*.py`` directly inside, or a package folder with
        ``__init__.py``) to load as plugins.
    entry_points : bool
        Load plugins from the ``edlpipe`` entry-point group.
    extra : iterable
        Plugin objects or modules to register directly (tests).
    builtins : bool
        Register the built-in stage modules.
    """
    pm = _PluginManager("edlpipe")
    pm.add_hookspecs(hookspecs)
    if builtins:
        for modname in BUILTIN_PLUGINS:
            pm.register(importlib.import_module(modname), name=modname)
    if entry_points:
        _load_entry_points(pm)
    local: dict[str, Path] = {}  # module name -> file, across every plugin path
    for path in plugin_paths:
        for module in load_plugin_path(Path(path), local):
            if pm.is_registered(module):
                continue
            _register(pm, module, module.__name__, _shown(Path(module.__file__)))
    for obj in extra:
        _register(pm, obj, None, getattr(obj, "__name__", type(obj).__name__))
    _check_unknown_hooks(pm)
    return pm


class _PluginManager(pluggy.PluginManager):
    """pluggy's manager with a cheaper hookimpl search for module plugins (every plugin module has hundreds of
    names; pluggy inspects each with :func:`inspect.getattr_static`): a name bound in the module's ``__dict__`` to
    anything but a function, static/class method or bound method cannot be a hookimpl and is skipped at once, and a
    plain function's marker is read directly. Everything else goes through pluggy's own search, so the hookimpls
    found are exactly pluggy's (tests/unit/test_plugins.py compares them for every built-in and installed plugin)."""

    def parse_hookimpl_opts(self, plugin, name: str):
        if isinstance(plugin, ModuleType) and name not in _MODULE_ATTRS:
            value = plugin.__dict__.get(name, _MISSING)
            if type(value) is FunctionType:
                opts = getattr(value, self.project_name + "_impl", None)
                return opts if isinstance(opts, dict) else None
            if value is not _MISSING and not isinstance(value, (FunctionType, staticmethod, classmethod, MethodType)):
                return None
        return super().parse_hookimpl_opts(plugin, name)


_MODULE_ATTRS = frozenset(dir(ModuleType))  # descriptors of the module type itself (pluggy's static lookup sees them)
_MISSING = object()


def _register(pm: pluggy.PluginManager, plugin, name: str | None, shown: str) -> None:
    """``pm.register`` with pluggy's signature check turned into one line naming the plugin, the hook, the
    arguments it declared and the ones the hookspec offers."""
    try:
        pm.register(plugin, name=name)
    except pluggy.PluginValidationError as exc:
        raise PluginLoadError(f"{shown}: {_validation_message(pm, exc)}") from None


def _validation_message(pm: pluggy.PluginManager, exc: Exception) -> str:
    text = " ".join(str(exc).split())
    m = re.search(r"for hook '(\w+)' hookimpl definition: (\S+\(.*?\)) Argument\(s\) (\{.*?\})", text)
    if m:
        spec = getattr(pm.hook, m.group(1)).spec
        offered = ", ".join(spec.argnames) if spec is not None and spec.argnames else "no arguments"
        return (f"hook {m.group(1)}: {m.group(2)} takes argument(s) {m.group(3)} the hookspec does not have; it "
                f"offers: {offered} (edlpipe/hookspecs.py)")
    return shorten(text, 300)


def _check_unknown_hooks(pm: pluggy.PluginManager) -> None:
    """A hookimpl whose name no hookspec has (a typo, ``edlpipe_befor_stage``) would never be called: refuse it."""
    known = [n for n in dir(hookspecs) if n.startswith("edlpipe_")]
    for name in list(pm.hook.__dict__):
        if name.startswith("_"):
            continue
        hook = getattr(pm.hook, name)
        if hook.has_spec():
            continue
        for impl in hook.get_hookimpls():
            if impl.optionalhook:
                continue
            close = difflib.get_close_matches(name, known, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else f"; edlpipe hooks: {', '.join(known)}"
            where = getattr(impl.plugin, "__file__", None)
            who = _shown(Path(where)) if where else impl.plugin_name
            raise PluginLoadError(f"{who}: {name} is marked @hookimpl but no edlpipe hook has that name{hint}")


def _load_entry_points(pm: pluggy.PluginManager) -> None:
    """Register every plugin of the ``edlpipe`` entry-point group; one that fails to import is a PluginLoadError
    naming the entry point, its module and its distribution."""
    for ep in entry_points(ENTRY_POINT_GROUP):
        if pm.get_plugin(ep.name) is not None or pm.is_blocked(ep.name):
            continue
        try:
            plugin = ep.load()
        except (Exception, SystemExit) as exc:  # a broken third-party plugin must not hide behind a traceback
            dist = getattr(ep, "dist", None)
            origin = f" of distribution {dist.name} {dist.version}" if dist is not None else ""
            first = (str(exc).splitlines() or [""])[0]
            raise PluginLoadError(f"entry point {ep.name!r} = {ep.value!r}{origin} (group {ENTRY_POINT_GROUP!r}) "
                                  f"failed to import: {type(exc).__name__}: {first}") from exc
        _register(pm, plugin, ep.name, f"entry point {ep.name!r} = {ep.value!r}")


def entry_points(group: str) -> list:
    """The entry points of ``group`` of every installed distribution, in the order and with the de-duplication of
    :func:`importlib.metadata.entry_points` (the first distribution of a name on ``sys.path`` wins).

    Found by reading the ``*.dist-info`` / ``*.egg-info`` folders of each ``sys.path`` folder directly, at every
    call (a plugin installed a moment ago is found): importing :mod:`importlib.metadata` alone costs about as much
    as the rest of the CLI's start. Where that scan could differ from :mod:`importlib.metadata` (a zip file or an
    ``.egg`` folder on ``sys.path``, a finder on ``sys.meta_path`` that provides distributions of its own, a metadata
    folder whose suffix is not lower case), :func:`importlib.metadata.entry_points` is used instead."""
    found = _scan_entry_points(group)
    if found is None:
        from importlib.metadata import entry_points as metadata_entry_points

        return list(metadata_entry_points(group=group))
    return found


class _EntryPoint:
    """One entry point read by :func:`_scan_entry_points` (``name``, ``value``, ``group``, ``load()``, ``dist``
    like :class:`importlib.metadata.EntryPoint`)."""

    _PATTERN = re.compile(r"(?P<module>[\w.]+)\s*(:\s*(?P<attr>[\w.]+)\s*)?((?P<extras>\[.*\])\s*)?$")

    def __init__(self, name: str, value: str, group: str, info: str):
        self.name, self.value, self.group, self._info = name, value, group, info

    def load(self):
        """The object the entry point names (``module`` or ``module:attr.attr``), imported."""
        match = self._PATTERN.match(self.value)
        if match is None:
            raise ValueError(f"not an entry-point reference (module or module:attribute): {self.value!r}")
        obj = importlib.import_module(match.group("module"))
        for attr in filter(None, (match.group("attr") or "").split(".")):
            obj = getattr(obj, attr)
        return obj

    @property
    def dist(self):
        """The distribution (:class:`importlib.metadata.PathDistribution`: ``name``, ``version``), read on demand."""
        from importlib.metadata import PathDistribution

        return PathDistribution(Path(self._info))

    def __repr__(self) -> str:
        return f"EntryPoint(name={self.name!r}, value={self.value!r}, group={self.group!r})"


_INFO_SUFFIXES = (".dist-info", ".egg-info")


def _scan_entry_points(group: str) -> list[_EntryPoint] | None:
    """What ``importlib.metadata.entry_points(group=group)`` returns, read from the file system; None where this
    scan cannot be sure to see the same distributions (see :func:`entry_points`)."""
    from importlib.machinery import PathFinder

    if any(getattr(f, "find_distributions", None) is not None and f is not PathFinder for f in sys.meta_path):
        return None
    seen: set[str] = set()  # normalised distribution names, first on sys.path wins
    out: list[_EntryPoint] = []
    for entry in sys.path:
        root = entry or "."
        try:
            children = os.listdir(root)
        except OSError:
            if os.path.exists(root):  # a zip file (or an unreadable folder): importlib.metadata looks inside
                return None
            continue
        if os.path.basename(root).lower().endswith(".egg"):
            return None
        by_name: dict[str, list[str]] = {}  # importlib.metadata's Lookup: grouped by name, in listing order
        for child in children:
            low = child.lower()
            if not low.endswith(_INFO_SUFFIXES):
                continue
            if not child.endswith(_INFO_SUFFIXES):
                return None  # its name then comes from the metadata, not the folder name
            by_name.setdefault(_normalize(low.rpartition(".")[0].partition("-")[0]), []).append(child)
        for name, infos in by_name.items():
            for child in infos:
                if name in seen:
                    continue
                seen.add(name)
                info = os.path.join(root, child)
                try:
                    with open(os.path.join(info, "entry_points.txt"), encoding="utf-8") as fh:
                        text = fh.read()
                except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError):
                    continue
                out += [_EntryPoint(n, v, group, info) for g, n, v in _entry_point_lines(text, info) if g == group]
    return out


def _normalize(name: str) -> str:
    """PEP 503 normalisation with underscores (importlib.metadata's ``Prepared.normalize``)."""
    return re.sub(r"[-_.]+", "-", name).lower().replace("-", "_")


def _entry_point_lines(text: str, info: str):
    """``(group, name, value)`` of the ``entry_points.txt`` of the metadata folder ``info`` (importlib.metadata's
    ``Sectioned`` rules: stripped lines, ``#`` comments, ``[group]`` headers, ``name = value``)."""
    group = None
    for line in map(str.strip, text.splitlines()):
        if not line or line.startswith("#"):
            continue
        if line.startswith("[") and line.endswith("]"):
            group = line.strip("[]")
            continue
        if group is None:
            continue
        name, sep, value = line.partition("=")
        if not sep:
            raise PluginLoadError(f"{_shown(Path(info) / 'entry_points.txt')}: malformed line {shorten(repr(line), 80)} "
                                  "(expected name = value)")
        yield group, name.strip(), value.strip()


def load_plugin_path(path: Path, taken: dict | None = None) -> list:
    """Import a plugin file or folder and return the module objects.

    ``taken`` (module name -> file) collects the modules of every plugin path of one plugin manager: two files
    that would get the same module name (``a/sensor.py``, ``b/sensor.py``) are a PluginLoadError naming both,
    never a silently dropped plugin. (Module names carry no path, so a copied project keeps its cache keys.)"""
    taken = {} if taken is None else taken
    if not path.exists():
        raise PluginLoadError(f"{_shown(path)}: plugin path does not exist")
    if path.is_dir() and (path / "__init__.py").exists():
        files = [path / "__init__.py"]
        names = [f"edlpipe_local_{path.name}"]
    elif path.is_dir():
        files = sorted(p for p in path.glob("*.py") if not p.name.startswith("_"))
        names = [f"edlpipe_local_{p.stem}" for p in files]
    else:
        files, names = [path], [f"edlpipe_local_{path.stem}"]
    modules = []
    for file, name in zip(files, names):
        other = taken.get(name)
        if other is not None and other != file.resolve():
            stem = name.removeprefix("edlpipe_local_")
            raise PluginLoadError(f"{_shown(file)}: plugin module name {stem!r} is taken by {_shown(other)} "
                                  "(plugin_paths files need distinct names: rename one)")
        taken[name] = file.resolve()
        source = file.read_bytes()
        source_hash = hashlib.sha256(source).hexdigest()
        cached = sys.modules.get(name)
        if (
            cached is not None
            and getattr(cached, "__file__", None) == str(file.resolve())
            and getattr(cached, "__edlpipe_source_hash__", None) == source_hash
        ):
            modules.append(cached)
            continue
        spec = importlib.util.spec_from_file_location(
            name, file.resolve(), submodule_search_locations=[str(file.parent)] if file.name == "__init__.py" else None
        )
        if spec is None or spec.loader is None:
            raise PluginLoadError(f"{_shown(file)}: cannot import as a plugin")
        module = importlib.util.module_from_spec(spec)
        module.__edlpipe_source_hash__ = source_hash
        sys.modules[name] = module
        try:
            # Executed from the bytes just hashed, not through the loader: the loader may take a stale .pyc for a
            # file rewritten within the same second with the same size (its check is mtime + size).
            exec(compile(source, str(file.resolve()), "exec", dont_inherit=True), module.__dict__)
        except (Exception, SystemExit) as exc:  # sys.exit() at import time must not end the run silently
            del sys.modules[name]
            first = shorten((str(exc).splitlines() or [""])[0], 200)
            raise PluginLoadError(f"{_shown(file)}: plugin failed to import: {type(exc).__name__}: {first}") from exc
        modules.append(module)
    return modules


def _shown(path: Path) -> str:
    """A path as the user would write it: relative to the working directory when below it."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)
