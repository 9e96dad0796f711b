"""Compiled kernels: numba on demand, a pure-numpy reference path, and the switch between them.

Why
---
Filters and integrators are sequential loops over small arrays (6 to ~21 states, 1 to 3 measurement
components). In numpy every step of such a loop pays the per-call overhead of many small array operations
(~1 us each), which is most of the time. The hot loops are therefore written once more as numba kernels
(nopython mode, plain loops over floats), and the numpy code they replace stays as the *reference path*: the
definition the tests compare the kernels with, and a fallback that needs no compiler.

Writing a kernel and its reference path
---------------------------------------
::

    from edlpipe.science import compiled

    @compiled.kernel
    def _advance_kernel(y, h):          # numba nopython code: loops, float arithmetic, np.empty, math
        ...

    def _advance_reference(y, h):       # the same computation in plain numpy
        ...

    def advance(y, h):
        if compiled.enabled():
            return _advance_kernel(y, h)
        return _advance_reference(y, h)

* :func:`kernel` does **not** import numba. It returns a :class:`Kernel`; the first call imports numba and
  compiles the function with ``numba.njit(cache=True, error_model="numpy", nogil=True)`` (options can be added:
  ``@compiled.kernel(fastmath=False, ...)``). ``error_model="numpy"`` makes a division by zero give inf/nan as
  numpy does, not raise, so kernel and reference agree on edge cases.
* A kernel may call other kernels, from its own module or imported ones, by name or as a module attribute
  (``kalman_core.update_kernel(...)``): numba sees a :class:`Kernel` as the dispatcher it wraps.
* Small helpers called in hot loops: ``@compiled.kernel(inline="always")`` inlines them into their callers in
  numba's IR (:attr:`Kernel.targetoptions`). A call that is not inlined increments and decrements the reference
  count of every array it is passed, tuples of arrays included, with atomic instructions: for the flight model's
  right-hand side that was ~40 % of its time. Inlining changes no result (the same operations, no fast-math).
* Choose once per operation (per filter run, per integration), not per step: :func:`enabled` reads the
  environment (~1 us). For the lowest call overhead in a hot Python loop use ``kernel.dispatcher`` (the numba
  dispatcher itself) after the choice is made.
* Pass float64 C-contiguous *writable* arrays (:func:`as_array`): every new combination of dtypes, layouts and
  read-only flags is a new compilation (a read-only array -- from ``np.broadcast_to`` or a pandas column --
  would compile, and cache, the whole kernel once more).
* Globals a kernel reads are frozen at compile time (numba semantics), and cached with the code: pass
  tables and parameters as arguments, never as module-level variables that change.
* Keep loops generic in the dimensions (``n = P.shape[0]``): the same kernels serve Pathfinder's 6-state and
  Phoenix's ~21-state filters.

Selecting the path
------------------
``EDLPIPE_JIT=0`` selects the reference path everywhere; unset or any other value selects the compiled kernels.
:func:`enabled` reads the variable at every call, so a test selects a path with
``monkeypatch.setenv("EDLPIPE_JIT", "0")`` (fixtures ``reference_path`` / ``jit_path`` in ``tests/conftest.py``).
The runner adds the choice to the cache key of a run on the reference path, so a cache entry computed by one
path is never served to the other. If numba cannot be imported, the first compiled call raises an ImportError
that says so and names ``EDLPIPE_JIT=0``.

Caching
-------
numba caches each compiled signature on disk (``cache=True``): in ``__pycache__`` beside the source file, or
in numba's user-wide cache directory when that is not writable, or under ``NUMBA_CACHE_DIR`` if set. numba
invalidates the entries of a file when that file changes, but not when a kernel it calls from *another* file
changes (numba issue #1833). A :class:`Kernel` that calls kernels of other modules therefore keeps a
fingerprint of those modules' sources beside numba's index file (``<index>.edlpipe-deps``) and empties the
index when the fingerprint changes, so such a kernel is recompiled rather than served stale.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import types
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["JIT_ENV", "enabled", "kernel", "Kernel", "numba_module", "DEFAULT_OPTIONS", "as_array"]

JIT_ENV = "EDLPIPE_JIT"
"""Environment variable: ``0`` selects the pure-numpy reference path, anything else the compiled kernels."""

DEFAULT_OPTIONS = {"cache": True, "error_model": "numpy", "nogil": True}
"""Options every kernel is compiled with (``numba.njit``); a kernel's own options are added to these."""


def as_array(a, dtype=np.float64) -> np.ndarray:
    """``a`` as a C-contiguous, writable array of ``dtype`` (copied only when it is not one already): the one
    array type a kernel is compiled for (see the module docstring)."""
    out = np.ascontiguousarray(a, dtype)
    return out if out.flags.writeable else out.copy()


def enabled() -> bool:
    """True unless ``EDLPIPE_JIT=0`` (see module docstring); read at every call."""
    return os.environ.get(JIT_ENV, "1").strip() != "0"


_numba: types.ModuleType | None = None


def numba_module() -> types.ModuleType:
    """Import numba (once) and teach it that a :class:`Kernel` is the dispatcher it wraps."""
    global _numba  # a memo of an import, like sys.modules itself: not configuration state
    if _numba is None:
        try:
            import numba
            from numba.core import types as nb_types
            from numba.extending import typeof_impl
        except ImportError as exc:  # pragma: no cover - numba is a base dependency
            raise ImportError(f"edlpipe's compiled kernels need numba ({exc}); install it, or set "
                              f"{JIT_ENV}=0 for the pure-numpy reference path") from exc

        @typeof_impl.register(Kernel)
        def _typeof_kernel(val, c):
            return nb_types.Dispatcher(val.dispatcher)

        _numba = numba
    return _numba


class Kernel:
    """A function compiled by numba on its first call (see :func:`kernel`).

    Attributes
    ----------
    py_func : callable
        The Python function (runs uncompiled when called directly; useful for debugging).
    options : dict
        The ``numba.njit`` options.
    """

    def __init__(self, py_func: Callable, options: dict[str, Any]):
        self.py_func = py_func
        self.options = {**DEFAULT_OPTIONS, **options}
        self._dispatcher = None
        self.__name__ = py_func.__name__
        self.__qualname__ = py_func.__qualname__
        self.__module__ = py_func.__module__
        self.__doc__ = py_func.__doc__
        self.__wrapped__ = py_func

    def __repr__(self) -> str:
        state = "compiled" if self._dispatcher is not None else "not compiled yet"
        return f"<edlpipe kernel {self.__module__}.{self.__qualname__} ({state})>"

    @property
    def dispatcher(self):
        """The numba dispatcher (imports numba and sets up caching on first access; compiles per signature on
        its first call)."""
        if self._dispatcher is None:
            disp = numba_module().njit(**self.options)(self.py_func)
            if self.options.get("cache"):
                _invalidate_on_dependency_change(disp, self)
            self._dispatcher = disp
        return self._dispatcher

    @property
    def targetoptions(self) -> dict[str, Any]:
        """The ``numba.njit`` options, under the name numba's inlining pass looks for: a kernel compiled with
        ``inline="always"`` is then inlined into the kernels that call it in numba's IR, as a numba dispatcher would
        be. (Without it the call stays a call, and every array it is passed -- alone or in a tuple -- costs an
        atomic reference-count increment and decrement per call: most of the time of small hot kernels.)"""
        return self.options

    def __call__(self, *args):
        disp = self._dispatcher
        if disp is None:
            disp = self.dispatcher
        return disp(*args)


def kernel(func: Callable | None = None, **options) -> Kernel | Callable[[Callable], Kernel]:
    """Decorator: compile ``func`` with numba on its first call (``@kernel`` or ``@kernel(**njit_options)``).

    See the module docstring for the rules a kernel follows and how its reference path is selected.
    """
    if func is None:
        return lambda f: Kernel(f, options)
    return Kernel(func, options)


# ---------------------------------------------------------------------------------------------- cache freshness
def _code_names(code: types.CodeType) -> set[str]:
    names = set(code.co_names) | set(code.co_freevars)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _code_names(const)
    return names


def _direct_dependencies(k: Kernel) -> list[Kernel]:
    """Kernels ``k`` refers to as globals, closure cells or attributes of modules it refers to."""
    f = k.py_func
    names = _code_names(f.__code__)
    scope = dict(f.__globals__)
    if f.__closure__:
        scope.update(zip(f.__code__.co_freevars, (c.cell_contents for c in f.__closure__)))
    out = []
    for name in names:
        obj = scope.get(name)
        if isinstance(obj, Kernel):
            out.append(obj)
        elif isinstance(obj, types.ModuleType):
            out.extend(a for a in (getattr(obj, n, None) for n in names) if isinstance(a, Kernel))
    return out


def _foreign_sources(k: Kernel) -> list[Path]:
    """Source files of every kernel ``k`` calls, transitively, other than ``k``'s own file."""
    own = inspect.getsourcefile(k.py_func)
    seen: dict[int, Kernel] = {}
    stack = [k]
    while stack:
        for dep in _direct_dependencies(stack.pop()):
            if id(dep) not in seen:
                seen[id(dep)] = dep
                stack.append(dep)
    files = {inspect.getsourcefile(d.py_func) for d in seen.values()} - {own, None}
    return sorted(Path(f) for f in files)


def _invalidate_on_dependency_change(disp, k: Kernel) -> None:
    """Empty numba's cache index of ``disp`` when the sources of the kernels it calls from other files changed."""
    files = _foreign_sources(k)
    if not files:
        return
    h = hashlib.sha256()
    for f in files:
        try:
            h.update(str(f).encode() + b"\0" + f.read_bytes() + b"\0")
        except OSError:
            return
    fingerprint = h.hexdigest()
    try:
        cache = disp._cache  # numba.core.caching.FunctionCache (numba >= 0.49)
        side = Path(cache._cache_file._index_path + ".edlpipe-deps")
    except AttributeError:  # pragma: no cover - a numba without this layout: rely on numba's own check
        return
    try:
        if side.exists() and side.read_text() == fingerprint:
            return
        cache.flush()
        tmp = side.with_name(f".{side.name}.{os.getpid()}.tmp")
        tmp.write_text(fingerprint)
        os.replace(tmp, side)
    except OSError:  # a read-only cache: numba already falls back to recompiling what it cannot save
        return
