"""edlpipe.science.compiled: numba is imported only when a kernel runs; EDLPIPE_JIT selects the path; a cached
kernel is recompiled when a kernel it calls from another file changes (numba alone would serve it stale)."""

import os
import subprocess
import sys
import textwrap

import pytest

from edlpipe.science import compiled


def _python(code: str, cwd=None, env=None) -> str:
    full = {k: v for k, v in os.environ.items() if not k.startswith("EDLPIPE_")}
    full.update(env or {})
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=cwd, env=full, capture_output=True,
                         text=True, check=True)
    return out.stdout.strip()


def test_importing_kernels_does_not_import_numba():
    out = _python("""
        import sys
        import edlpipe.science.kalman, edlpipe.science.kalman_core
        print('numba' in sys.modules)
        import numpy as np
        from edlpipe.science import kalman_core
        kalman_core.filter_core(jit=False).predict(np.eye(2), np.eye(2), np.eye(2))
        print('numba' in sys.modules)
        kalman_core.filter_core(jit=True).predict(np.eye(2), np.eye(2), np.eye(2))
        print('numba' in sys.modules)
    """)
    assert out.split() == ["False", "False", "True"]


def test_enabled_reads_the_environment(monkeypatch):
    monkeypatch.delenv(compiled.JIT_ENV, raising=False)
    assert compiled.enabled()
    monkeypatch.setenv(compiled.JIT_ENV, "0")
    assert not compiled.enabled()
    monkeypatch.setenv(compiled.JIT_ENV, "1")
    assert compiled.enabled()


def test_kernel_wraps_function_and_calls_kernels_by_name_and_attribute():
    import numpy as np

    from edlpipe.science import kalman_core

    @compiled.kernel
    def double(x):
        return 2.0 * x

    @compiled.kernel
    def uses_both(A):
        L, ok = kalman_core.cholesky_kernel(A)  # module attribute
        return double(L[0, 0]) if ok else -1.0  # global name (closure here)

    assert "not compiled yet" in repr(double)
    assert uses_both(np.array([[4.0, 0.0], [0.0, 1.0]])) == 4.0
    assert "compiled" in repr(double) and double.py_func(3.0) == 6.0
    assert double.options["cache"] and double.options["error_model"] == "numpy"


def test_edit_of_a_called_kernel_in_another_file_recompiles_the_caller(tmp_path):
    pkg = tmp_path / "kpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    callee = pkg / "callee.py"
    callee.write_text("from edlpipe.science import compiled\n\n@compiled.kernel\ndef inc(x):\n    return x + 1.0\n")
    (pkg / "caller.py").write_text(textwrap.dedent("""
        from edlpipe.science import compiled
        from .callee import inc

        @compiled.kernel
        def twice_inc(x):
            return 2.0 * inc(x)
    """))
    run = "from kpkg.caller import twice_inc; print(twice_inc(1.0))"
    assert _python(run, cwd=tmp_path) == "4.0"
    assert _python(run, cwd=tmp_path) == "4.0"  # from numba's cache
    assert list((pkg / "__pycache__").glob("caller.twice_inc-*.nbi.edlpipe-deps"))
    callee.write_text(callee.read_text().replace("x + 1.0", "x + 2.0"))
    assert _python(run, cwd=tmp_path) == "6.0"  # not the stale 4.0 numba's cache alone would return


@pytest.mark.parametrize("value,expected", [("0", False), (" 0 ", False), ("1", True), ("yes", True)])
def test_jit_env_values(monkeypatch, value, expected):
    monkeypatch.setenv(compiled.JIT_ENV, value)
    assert compiled.enabled() is expected


def test_as_array_gives_one_array_type():
    import numpy as np

    ro = np.broadcast_to(np.arange(3.0), (3,))
    assert not ro.flags.writeable
    a = compiled.as_array(ro)
    assert a.flags.writeable and a.flags.c_contiguous and a.dtype == np.float64
    w = np.arange(4.0)
    assert compiled.as_array(w) is w  # no copy when it already is one


def test_read_only_inputs_do_not_compile_a_second_version():
    """numba compiles (and caches) a kernel again for read-only arrays (a pandas column, np.broadcast_to); the
    filter core's wrappers hand it writable copies, so every signature stays writable."""
    import numpy as np

    from edlpipe.science import kalman_core

    def ro(a):
        a = np.array(a, float)
        a.flags.writeable = False
        return a

    core = kalman_core.filter_core(jit=True)
    core.update(ro(np.zeros(3)), ro(np.eye(3)), ro([0.1]), ro([[1.0, 0.0, 0.0]]), ro([[0.5]]))
    core.predict(ro(np.eye(3)), ro(np.eye(3)), ro(np.eye(3)))
    for k in (kalman_core.update_into_kernel, kalman_core.predict_into_kernel):
        for sig in k.dispatcher.signatures:
            assert all(getattr(t, "mutable", True) for t in sig), sig


@compiled.kernel(inline="always", cache=False)
def _inlined_helper(arrays, i):
    a, b = arrays
    return a[i] * b[i]


@compiled.kernel(inline="never", cache=False)
def _called_helper(arrays, i):
    a, b = arrays
    return a[i] * b[i]


@compiled.kernel(cache=False)
def _sum_inlined(a, b):
    s = 0.0
    for i in range(a.shape[0]):
        s += _inlined_helper((a, b), i)
    return s


@compiled.kernel(cache=False)
def _sum_called(a, b):
    s = 0.0
    for i in range(a.shape[0]):
        s += _called_helper((a, b), i)
    return s


def test_inline_always_kernels_are_inlined_into_their_callers():
    """numba's inlining pass reads ``targetoptions``: an ``inline="always"`` kernel leaves no call in its caller
    (a call would count references of the arrays it is passed at every iteration); the result is the same."""
    import numpy as np

    assert _inlined_helper.targetoptions["inline"] == "always"
    a, b = np.arange(5.0), np.arange(5.0) + 1.0
    assert _sum_inlined(a, b) == _sum_called(a, b) == float(np.dot(a, b))
    ir_inlined = "".join(_sum_inlined.dispatcher.inspect_llvm().values())
    ir_called = "".join(_sum_called.dispatcher.inspect_llvm().values())
    assert "_called_helper" in ir_called and "NRT_incref" in ir_called
    assert "_inlined_helper" not in ir_inlined
