"""The runner: the only place that loads inputs, calls stages, saves outputs and fires lifecycle hooks.

``Session`` ties a pipeline file to its plugin manager, its registered stages and models, and its cache folder.
``Session.run`` computes each stage in dependency order unless its cache key already has a valid entry.

A stage's cache key hashes (see :mod:`edlpipe.cache`): the stage name, its declared version and a hash of its
source (and of the package-local modules it imports); its canonical parameters; the name, options, version and
source hash of every model it uses; the content hash of every file it reads and the suffix that decides how it is
read (:func:`edlpipe.cache.read_suffix`); and the keys of its input datasets
(and, on the pure-numpy reference path selected by ``EDLPIPE_JIT=0``, that fact: see
:mod:`edlpipe.science.compiled`). The state file (what each key was made of, for ``status``) is written once per
run, and not at all when an all-cached run changes nothing in it.

Failures: anything a stage, its models or a plugin hook raises, ``sys.exit()`` and ``KeyboardInterrupt`` in a stage
included, becomes one :class:`~edlpipe.errors.StageFailed` line naming the pipeline file, the stage (and the plugin
for a hook) with its exit code: 2 for a :class:`~edlpipe.errors.DataError`, 130 for an interrupt, else 1. Nothing of
a failed stage is cached; the stages that finished before it stay cached and recorded.
"""

from __future__ import annotations

import hashlib
import os
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Mapping


from . import __version__
from .cache import (CACHE_FORMAT, Cache, CacheWriteError, Entry, OutputNotStorable, canonical_json, code_hash,
                    read_suffix)
from .errors import DataError, EdlpipeError, StageFailed, StaleError, ValidationError, shorten
from .models import ModelRegistry, ModelSpec, read_data_file
from .pipeline import ModelRef, Pipeline, StageNode, _label, _suggest, read_pipeline_file, resolve_pipeline
from .plugins import PluginLoadError, make_plugin_manager
from .stage import Params, Stage

if TYPE_CHECKING:  # imported where used, so that neither CLI start nor a cached run loads them
    import pandas as pd

__all__ = ["Session", "StageResult", "Reporter", "default_cache_dir", "collect_registry"]

CACHE_ENV = "EDLPIPE_CACHE_DIR"


def default_cache_dir(pipeline_path: Path, override: str | os.PathLike | None = None) -> Path:
    """``--cache-dir`` if given, else ``$EDLPIPE_CACHE_DIR``, else ``.edlpipe-cache/`` beside the pipeline."""
    if override:
        return Path(override).resolve()
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).resolve()
    return Path(pipeline_path).resolve().parent / ".edlpipe-cache"


class Reporter:
    """Receives run events; the CLI subclasses it to print. The default does nothing."""

    def stage_start(self, stage_id: str, index: int, total: int) -> None: ...

    def stage_progress(self, stage_id: str, done: float, total: float | None, label: str) -> None: ...

    def stage_done(self, result: "StageResult") -> None: ...

    def warning(self, message: str) -> None: ...


@dataclass
class StageResult:
    name: str
    status: str  # "ran" | "cached"; in the results of a failed run also "failed" and "not run"
    seconds: float
    outputs: dict[str, Path]
    artifacts: list[Path] = field(default_factory=list)
    key: str = ""


def _origin(plugin: object) -> str:
    return getattr(plugin, "__name__", type(plugin).__name__)


def collect_registry(pm) -> tuple[dict[str, Stage], dict[str, str], ModelRegistry]:
    """Stages (name -> Stage), their origins, and the model registry, from every registered plugin."""
    stages: dict[str, Stage] = {}
    origins: dict[str, str] = {}
    problems = []
    for impl in pm.hook.edlpipe_register_stages.get_hookimpls():
        for st in _registered(impl, "edlpipe_register_stages", problems):
            if not isinstance(st, Stage):
                problems.append(f"plugin {_origin(impl.plugin)}: edlpipe_register_stages returned {_what(st)}; "
                                "expected edlpipe.Stage declarations")
                continue
            if st.name in stages:
                problems.append(
                    f"stage {st.name!r} registered twice ({origins[st.name]} and {_origin(impl.plugin)})"
                )
                continue
            stages[st.name] = st
            origins[st.name] = _origin(impl.plugin)
    models = ModelRegistry()
    for hook_name, kind in MODEL_HOOKS.items():
        for impl in getattr(pm.hook, hook_name).get_hookimpls():
            for spec in _registered(impl, hook_name, problems):
                if not isinstance(spec, ModelSpec):
                    problems.append(f"plugin {_origin(impl.plugin)}: {hook_name} returned {_what(spec)}; expected "
                                    f"edlpipe.ModelSpec declarations of kind {kind!r}")
                    continue
                if spec.kind != kind:
                    right = next((h for h, k in MODEL_HOOKS.items() if k == spec.kind), "?")
                    problems.append(f"plugin {_origin(impl.plugin)}: {hook_name} returned {spec.kind} model "
                                    f"{spec.name!r}; it registers {kind} models (return it from {right})")
                    continue
                try:
                    models.add(spec, _origin(impl.plugin))
                except ValueError as exc:
                    problems.append(str(exc))
    if problems:
        raise ValidationError(problems)
    return stages, origins, models


MODEL_HOOKS = {
    "edlpipe_register_readers": "reader",
    "edlpipe_register_aero_models": "aero",
    "edlpipe_register_atmosphere_models": "atmosphere",
    "edlpipe_register_gravity_models": "gravity",
    "edlpipe_register_measurement_models": "measurement",
    "edlpipe_register_entry_states": "entry_state",
    "edlpipe_register_vehicle_models": "vehicle",
    "edlpipe_register_instrument_models": "instrument",
}
"""Registration hook -> the model kind it registers (a model returned from another hook is refused)."""


def _what(obj) -> str:
    name = type(obj).__name__
    return f"{'an' if name[:1] in 'aeiouAEIOU' else 'a'} {name} ({shorten(repr(obj), 40)})"


def _registered(impl, hook_name: str, problems: list[str]) -> list:
    """The declarations one plugin returns from a registration hook (a list or tuple; None = nothing); a plugin
    that raises or returns anything else is reported in one line naming it, not with a traceback."""
    try:
        got = impl.function()
    except (Exception, SystemExit) as exc:
        first = shorten((str(exc).splitlines() or [""])[0], 200)
        problems.append(f"plugin {_origin(impl.plugin)}: {hook_name} failed: {type(exc).__name__}: {first}")
        return []
    if got is None:
        return []
    if not isinstance(got, (list, tuple)):
        problems.append(f"plugin {_origin(impl.plugin)}: {hook_name} returned {_what(got)}; expected a list of "
                        "declarations")
        return []
    return list(got)


class _Context:
    """The StageContext the runner hands a stage."""

    def __init__(self, stage_id: str, constants: Mapping[str, Any], reporter: Reporter, artifact_dir: Path,
                 pipeline: str = "", run_id: str = ""):
        self.stage_id = stage_id
        self.pipeline = pipeline
        self.run_id = run_id
        self.constants = dict(constants)
        self._reporter = reporter
        self.artifacts: dict[str, bytes] = {}
        self._artifact_dir = artifact_dir
        self.warnings: list[str] = []

    def progress(self, done: float, total: float | None = None, label: str = "") -> None:
        self._reporter.stage_progress(self.stage_id, done, total, label)

    def warn(self, message: str) -> None:
        self.warnings.append(message)
        self._reporter.warning(f"[{self.stage_id}] {message}")

    def artifact(self, filename: str, data: bytes) -> Path:
        if "/" in filename or "\\" in filename or filename.startswith("."):
            raise ValueError(f"artifact name must be a plain file name; got {filename!r}")
        self.artifacts[filename] = bytes(data)
        return self._artifact_dir / "artifacts" / filename


class Session:
    """A pipeline file with its plugins, registry and cache.

    Raises
    ------
    ValidationError
        If the pipeline file or its plugins are invalid (every problem listed).
    """

    def __init__(self, pipeline_path: Path, cache_dir: str | os.PathLike | None = None, *, extra_plugins=(),
                 overrides=()):
        pfile = read_pipeline_file(Path(pipeline_path), overrides)
        try:
            self.pm = make_plugin_manager(pfile.plugin_paths, extra=extra_plugins)
        except PluginLoadError as exc:
            raise ValidationError([f"{_label(Path(pipeline_path))}: {exc}"]) from None
        self.stages, self.origins, self.models = collect_registry(self.pm)
        self.pipeline: Pipeline = resolve_pipeline(pfile, self.stages, self.models)
        self.cache = Cache(default_cache_dir(pfile.path, cache_dir))
        self._file_hashes: dict[Path, str] = {}
        self._keys: dict[str, tuple[str, dict]] | None = None
        self._frozen = False

    # -- keys --------------------------------------------------------------------------------------------
    def _file_hash(self, path: Path) -> str:
        if path not in self._file_hashes:
            try:
                self._file_hashes[path] = self.cache.memo.sha256(path)
            except OSError as exc:  # vanished or unreadable since validation
                raise ValidationError([f"{_label(self.pipeline.path)}: cannot read {_label(path)}: "
                                       f"{exc.strerror or type(exc).__name__}"]) from None
        return self._file_hashes[path]

    def _model_fingerprint(self, ref: ModelRef) -> dict:
        spec: ModelSpec = self.models.get(ref.kind, ref.name)
        options = {k: v for k, v in ref.options.items() if getattr(spec.param(k), "affects_results", True)}
        return {
            "ref": {"kind": ref.kind, "name": ref.name, "options": options},
            "version": spec.version,
            "code": code_hash([spec.factory], memo=self._code_memo, files=self.cache.memo),
            "data": [hashlib.sha256(read_data_file(f)).hexdigest() for f in spec.data_files],
        }

    def keys(self) -> dict[str, tuple[str, dict]]:
        """Node id -> (cache key, key components), computed in dependency order."""
        from .science.compiled import enabled as jit_enabled  # here: it imports numpy (not at CLI start)

        if self._keys is not None:
            return self._keys
        self._code_memo: dict = {}  # module sources and imports, read once for all the keys of this run
        out: dict[str, tuple[str, dict]] = {}
        dataset_keys: dict[str, str] = {}
        for node in self.pipeline.nodes:
            params, files, models, file_names, suffixes = {}, {}, {}, {}, {}
            for p in node.stage.params:
                v = node.params.get(p.name)
                if not p.affects_results:  # execution-only (executor, chunk size): results do not depend on it
                    continue
                if p.type == "path" and v is not None:
                    files[p.name] = self._file_hash(v)
                    suffixes[p.name] = read_suffix(v)  # the suffix picks the parser: the same bytes as .parquet
                    file_names[p.name] = _display_path(v, self.pipeline.path.parent)
                elif isinstance(v, ModelRef):
                    models[p.name] = self._model_fingerprint(v)
                elif isinstance(v, list) and v and all(isinstance(x, ModelRef) for x in v):
                    models[p.name] = [self._model_fingerprint(x) for x in v]
                else:
                    params[p.name] = v
            inputs = {slot: dataset_keys[ds] for slot, ds in node.inputs.items()}
            comps = {
                "format": CACHE_FORMAT,
                "stage": node.stage.name,
                "version": node.stage.version,
                "code": code_hash([node.stage.func], node.stage.code_modules, memo=self._code_memo,
                                  files=self.cache.memo),
                "params": params,
                "files": files,
                "models": models,
                "inputs": inputs,
            }
            if suffixes:
                comps["file_suffixes"] = suffixes
            if not jit_enabled():  # EDLPIPE_JIT=0: results of the numpy reference path are cached apart
                comps["kernels"] = "reference"
            key = hashlib.sha256(canonical_json(comps).encode()).hexdigest()
            record = {
                **comps,
                "key": key,
                "file_names": file_names,
                "upstream": {slot: node.upstream[slot] for slot in node.inputs},
            }
            out[node.id] = (key, record)
            for slot, ds in node.outputs.items():
                dataset_keys[ds] = hashlib.sha256(f"{key}:{slot}".encode()).hexdigest()
        self._keys = out
        return out

    # -- running -----------------------------------------------------------------------------------------
    def plan(self, until: str | None = None) -> list[StageNode]:
        nodes = self.pipeline.nodes
        if until is None:
            return list(nodes)
        ids = {n.id for n in nodes}
        if until not in ids:
            raise ValidationError([f"{_label(self.pipeline.path)}: --until: unknown stage {until!r}"
                                   f"{_suggest(until, ids)}"])
        keep = self.pipeline.ancestors(until) | {until}
        return [n for n in nodes if n.id in keep]

    def run(
        self,
        *,
        force: Iterable[str] | bool = (),
        until: str | None = None,
        reporter: Reporter | None = None,
        frozen: bool = False,
    ) -> list[StageResult]:
        """Run the pipeline; return one result per stage, in order.

        ``frozen``: compute nothing; if any stage of the plan is not cached, raise :class:`StaleError` listing every
        such stage and why, before loading anything (the CI gate ``run --frozen``)."""
        reporter = reporter or Reporter()
        plan = self.plan(until)
        if frozen:
            from .status import frozen_problems

            if force:
                raise ValidationError([f"{_label(self.pipeline.path)}: --frozen recomputes nothing; drop --force"])
            problems = frozen_problems(self, until)
            if problems:
                raise StaleError(problems)
        self._frozen = frozen
        ids = [n.id for n in self.pipeline.nodes]
        if force is True:
            forced = set(ids)
        else:
            forced = set(force)
            unknown = forced - set(ids)
            if unknown:
                raise ValidationError([f"{_label(self.pipeline.path)}: --force: unknown stage {u!r}"
                                       f"{_suggest(u, ids)}" for u in sorted(unknown)])
        keys = self.keys()
        self.cache.clean_tmp()
        entries: dict[str, Entry] = {}  # node id -> entry
        memory: dict[str, pd.DataFrame] = {}  # dataset name -> frame produced or loaded in this run
        results = []
        state: dict[str, dict] = {}  # node id -> key record, written to the state file once, at the end
        self._stage_t0 = time.perf_counter()
        try:
            self._run_plan(plan, keys, forced, reporter, entries, memory, results, state)
        except BaseException as failure:
            self.cache.save_memo()  # the finished stages are recorded for `status`, not masking the failure
            if isinstance(failure, EdlpipeError) and len(results) < len(plan):
                # what the run did before it stopped, for the run summary: the finished stages, the one that
                # failed, the ones not reached
                node = plan[len(results)]
                failure.results = [*results, StageResult(node.id, "failed", time.perf_counter() - self._stage_t0, {},
                                                         [], keys[node.id][0]),
                                   *(StageResult(n.id, "not run", 0.0, {}, [], keys[n.id][0])
                                     for n in plan[len(results) + 1:])]
                failure.failed_stage = node.id
            if state:
                try:
                    self.cache.update_states(self.pipeline.name, state)
                except (OSError, EdlpipeError) as exc:
                    if not isinstance(failure.__cause__, CacheWriteError):  # the same full disk: said already
                        reporter.warning(f"could not record the finished stages for `status`: "
                                         f"{shorten(str(exc), 200)}")
            self._state_warnings(reporter)
            raise
        self.cache.save_memo()  # the digests of the files checked and hashed: the next run need not re-read them
        if state:
            try:
                self.cache.update_states(self.pipeline.name, state)
            except OSError as exc:
                raise CacheWriteError(f"cannot write the run state in {self.cache.root}: "
                                      f"{exc.strerror or type(exc).__name__} (errno {exc.errno})") from exc
            finally:
                self._state_warnings(reporter)
        return results

    def _state_warnings(self, reporter: Reporter) -> None:
        for w in self.cache.state_warnings:
            reporter.warning(w)
        self.cache.state_warnings.clear()

    def _fire(self, hook: str, node: StageNode, **kwargs) -> None:
        """Call a lifecycle hook; a plugin whose hookimpl raises is one StageFailed line naming the plugin (exit 1)."""
        try:
            getattr(self.pm.hook, hook)(pipeline=self.pipeline.name, stage_id=node.id, stage=node.stage, **kwargs)
        except (Exception, SystemExit) as exc:
            raise StageFailed(self._hook_failure(hook, node, exc)) from exc

    def _hook_failure(self, hook: str, node: StageNode, exc: BaseException) -> str:
        culprit = _raising_plugin(getattr(self.pm.hook, hook).get_hookimpls(), exc)
        first = shorten((str(exc).splitlines() or [""])[0], 200)
        return (f"{_label(self.pipeline.path)}: [stages.{node.id}] plugin {culprit}: {hook} hook failed: "
                f"{type(exc).__name__}: {first}")

    def _run_plan(self, plan, keys, forced, reporter, entries, memory, results, state) -> None:
        for index, node in enumerate(plan):
            key, record = keys[node.id]
            reporter.stage_start(node.id, index, len(plan))
            self._stage_t0 = time.perf_counter()
            self._fire("edlpipe_before_stage", node, key=key)
            t0 = time.perf_counter()
            with self.cache.lock(key):
                entry = None if node.id in forced else self.cache.lookup(key)
                if entry is not None and not all(s in entry.manifest["datasets"] for s in node.outputs):
                    self.cache.warnings.append(f"cache entry {key[:12]} is invalid (manifest lacks an output of "
                                               "the stage); recomputing")
                    self.cache.remove_unlocked(key)
                    entry = None
                for w in self.cache.warnings:
                    reporter.warning(f"[{node.id}] {w}")
                self.cache.warnings.clear()
                status = "cached"
                if entry is None and self._frozen:  # vanished since the check (another process cleaned it)
                    raise StaleError([f"{_label(self.pipeline.path)}: --frozen: stage {node.id} would recompute "
                                      "(its cache entry disappeared during the run)"])
                if entry is None:
                    status = "ran"
                    entry = self._compute(node, key, entries, memory, reporter)
            entries[node.id] = entry
            seconds = time.perf_counter() - t0
            outputs = {ds: entry.dataset_path(slot).resolve() for slot, ds in node.outputs.items()}
            result = StageResult(node.id, status, seconds, outputs, entry.artifact_paths(), key)
            state[node.id] = record
            self._fire("edlpipe_after_stage", node, key=key, cache_hit=status == "cached", seconds=seconds,
                       outputs=outputs)
            reporter.stage_done(result)
            results.append(result)

    def _load_input(self, ds: str, entries: dict[str, Entry], memory: dict[str, pd.DataFrame]) -> pd.DataFrame:
        if ds not in memory:
            node_id, slot = self.pipeline.producers[ds]
            memory[ds] = entries[node_id].load(slot)
        df = memory[ds]
        copy = df.copy(deep=True)
        copy.attrs = _deep_attrs(df.attrs)
        return copy

    def _compute(self, node: StageNode, key: str, entries, memory, reporter: Reporter) -> Entry:
        """Build the models, call the stage, check and store its outputs. Every failure on the way fires
        ``edlpipe_stage_error`` and becomes a one-line StageFailed (exit 2 for a DataError, else 1); nothing of the
        stage is left in the cache."""
        inputs = {slot: self._load_input(ds, entries, memory) for slot, ds in node.inputs.items()}
        where = f"{_label(self.pipeline.path)}: [stages.{node.id}]"
        ctx = _Context(node.id, self.pipeline.constants, reporter, self.cache.entry_dir(key),
                       pipeline=self.pipeline.name, run_id=key[:12])
        phase = "could not build its models: "
        try:
            params = Params(self._build_params(node))
            phase = ""
            out = node.stage.func(inputs, params, ctx)
            self._check_outputs(node, out)
            phase = "could not store its outputs: "
            entry = self.cache.write(key, out, ctx.artifacts, self._provenance(node, key))
        except BaseException as exc:  # sys.exit() and Ctrl-C in a stage too: a failure of this stage
            tb = traceback.format_exc()
            hook_problem = None
            try:
                self.pm.hook.edlpipe_stage_error(pipeline=self.pipeline.name, stage_id=node.id, stage=node.stage,
                                                 key=key, error=exc)
            except (Exception, SystemExit) as hook_exc:  # report it too, but never instead of the stage's failure
                hook_problem = self._hook_failure("edlpipe_stage_error", node, hook_exc)
            code = exc.exit_code if isinstance(exc, EdlpipeError) else 130 if isinstance(exc, KeyboardInterrupt) else 1
            first = (str(exc).splitlines() or [""])[0]
            if isinstance(exc, DataError):
                for v in node.params.values():  # the files the stage read, as the user wrote them (before the
                    if isinstance(v, Path):     # line is shortened, which could cut a path in two)
                        first = first.replace(str(v), _label(v))
            first = shorten(first, 300)
            if isinstance(exc, DataError):
                msg = f"{where}: {phase}{first}"
            elif isinstance(exc, (OutputNotStorable, CacheWriteError)):
                msg = f"{where} failed: {first}"
            elif isinstance(exc, SystemExit):
                msg = (f"{where} failed: {phase}the stage called sys.exit({shorten(repr(exc.code), 40)}) (SystemExit); "
                       "a stage must return its outputs or raise")
            elif isinstance(exc, KeyboardInterrupt):
                msg = f"{where} interrupted (KeyboardInterrupt) while computing; nothing of it is cached"
            else:
                msg = f"{where} failed: {phase}{type(exc).__name__}: {first}"
            err = StageFailed(msg if hook_problem is None else f"{msg}\n{hook_problem}", code)
            err.__cause__ = exc
            err.traceback = tb
            raise err from exc
        for slot, ds in node.outputs.items():
            memory[ds] = out[slot]
        return entry

    def _provenance(self, node: StageNode, key: str) -> dict:
        return {
            "pipeline": self.pipeline.name,
            "stage_id": node.id,
            "stage": node.stage.name,
            "version": node.stage.version,
            "edlpipe_version": __version__,
            "key": key,
            "params": _jsonable_params(node),
            "input_keys": self.keys()[node.id][1]["inputs"],
        }

    def _build_params(self, node: StageNode) -> dict:
        values = {}
        for name, v in node.params.items():
            if isinstance(v, ModelRef):
                v = self.models.build(v.kind, v.name, v.options)
            elif isinstance(v, list) and v and all(isinstance(x, ModelRef) for x in v):
                v = [self.models.build(x.kind, x.name, x.options) for x in v]
            values[name] = v
        return values

    @staticmethod
    def _check_outputs(node: StageNode, out) -> None:
        import pandas as pd
        if not isinstance(out, Mapping):
            raise TypeError(f"stage {node.stage.name} must return a dict of DataFrames; got {type(out).__name__}")
        if set(out) != set(node.stage.outputs):
            raise TypeError(
                f"stage {node.stage.name} returned outputs {sorted(out)}; declared {sorted(node.stage.outputs)}"
            )
        for slot, df in out.items():
            if not isinstance(df, pd.DataFrame):
                raise TypeError(f"stage {node.stage.name} output {slot!r} is a {type(df).__name__}, not a DataFrame")
            bad = [c for c in df.columns if not isinstance(c, str)]
            if bad:  # Parquet would store them as text: the cached frame would not be the one returned
                raise TypeError(f"stage {node.stage.name} output {slot!r} has column names that are not strings: "
                                f"{bad[:5]}")

    # -- queries -----------------------------------------------------------------------------------------
    def entry_for_dataset(self, dataset: str) -> Entry | None:
        if dataset not in self.pipeline.producers:
            raise ValidationError(
                [f"{self.pipeline.path.name}: no stage produces dataset {dataset!r}; datasets: "
                 + ", ".join(sorted(self.pipeline.producers))]
            )
        node_id, _ = self.pipeline.producers[dataset]
        return self.cache.lookup(self.keys()[node_id][0], quarantine=False)

    def load_dataset(self, dataset: str) -> pd.DataFrame:
        from .errors import NotCachedError

        entry = self.entry_for_dataset(dataset)
        if entry is None:
            raise NotCachedError(f"dataset {dataset!r} is not cached (or is stale); run the pipeline first")
        return entry.load(self.pipeline.producers[dataset][1])

    def status(self) -> list[tuple[str, str, list[str]]]:
        """For each stage: (id, "cached" | "stale", reasons); :func:`edlpipe.status.pipeline_status` has more."""
        from .status import pipeline_status

        return [(s.id, s.status, list(s.reasons)) for s in pipeline_status(self)]


def _raising_plugin(impls, exc: BaseException) -> str:
    """Name of the plugin whose hookimpl is in ``exc``'s traceback (the innermost), else the hook's plugins."""
    codes = {impl.function.__code__: impl.plugin_name for impl in impls if hasattr(impl.function, "__code__")}
    found = None
    tb = exc.__traceback__
    while tb is not None:
        found = codes.get(tb.tb_frame.f_code, found)
        tb = tb.tb_next
    return found or " / ".join(sorted(set(codes.values()))) or "?"


def _jsonable_params(node: StageNode) -> dict:
    out = {}
    for k, v in node.params.items():
        if isinstance(v, Path):
            out[k] = v.name
        elif isinstance(v, ModelRef):
            out[k] = v.canonical()
        elif isinstance(v, list) and v and all(isinstance(x, ModelRef) for x in v):
            out[k] = [x.canonical() for x in v]
        else:
            out[k] = v
    return out


def _deep_attrs(attrs: dict) -> dict:
    import copy

    return copy.deepcopy(attrs)


def _display_path(path: Path, base: Path) -> str:
    try:
        return os.path.relpath(path, base)
    except ValueError:
        return str(path)
