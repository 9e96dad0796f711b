"""Cache keys, atomic entries, verification and Parquet metadata (edlpipe.cache)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from edlpipe.cache import Cache, canonical_json, code_hash, read_parquet, write_parquet

KEY = "ab" + "0" * 62


def _df():
    df = pd.DataFrame({"t_s": [0.0, 1.0], "v": [1.0, 2.0]})
    df.attrs["units"] = {"v": "V"}
    df.attrs["meta"] = {"source": "unit test"}
    return df


def test_canonical_json_is_order_independent_and_refuses_paths():
    assert canonical_json({"b": 1, "a": [1.0, (2, 3)]}) == canonical_json({"a": [1.0, [2, 3]], "b": 1})
    assert canonical_json({"x": 0.1}) != canonical_json({"x": 0.3 - 0.2})  # floats are exact (repr)
    with pytest.raises(TypeError, match="absolute paths"):
        canonical_json({"p": Path("/tmp/x")})


def test_parquet_round_trip_keeps_units_meta_provenance(tmp_path):
    write_parquet(_df(), tmp_path / "x.parquet", {"stage": "s"})
    back = read_parquet(tmp_path / "x.parquet")
    pd.testing.assert_frame_equal(back, _df())
    assert back.attrs == {"units": {"t_s": "s", "v": "V"}, "meta": {"source": "unit test"},
                          "provenance": {"stage": "s"}}


def test_write_lookup_and_verify(tmp_path):
    cache = Cache(tmp_path / "c")
    assert cache.lookup(KEY) is None
    with cache.lock(KEY):
        entry = cache.write(KEY, {"out": _df()}, {"plot.png": b"\x89PNG"}, {"stage": "s"})
    assert entry.path == cache.entry_dir(KEY) and entry.key == KEY
    manifest = json.loads((entry.path / "manifest.json").read_text())
    assert manifest["complete"] is True and set(manifest["files"]) == {"out.parquet", "artifacts/plot.png"}
    found = cache.lookup(KEY)
    pd.testing.assert_frame_equal(found.load("out"), _df())
    assert [p.name for p in found.artifact_paths()] == ["plot.png"]
    assert not any((tmp_path / "c" / "tmp").iterdir())
    (entry.path / "artifacts" / "plot.png").write_bytes(b"\x89PNX")
    assert cache.lookup(KEY, quarantine=False) is None and entry.path.exists()
    assert cache.lookup(KEY) is None and not entry.path.exists()
    assert len(cache.warnings) == 2 and "artifacts/plot.png checksum mismatch" in cache.warnings[0]


def test_failed_write_leaves_nothing(tmp_path):
    cache = Cache(tmp_path / "c")
    with pytest.raises(Exception):
        cache.write(KEY, {"out": pd.DataFrame({"x": [object()]})}, {}, {})
    assert cache.lookup(KEY) is None and not any((tmp_path / "c" / "tmp").iterdir())


def test_state_and_remove(tmp_path):
    cache = Cache(tmp_path / "c")
    cache.update_state("p", "a", {"key": "1"})
    cache.update_state("p", "b", {"key": "2"})
    assert cache.read_state("p") == {"a": {"key": "1"}, "b": {"key": "2"}}
    assert cache.read_state("other") == {}
    cache.write(KEY, {"out": _df()}, {}, {})
    assert [k for k, _ in cache.entries()] == [KEY]
    cache.remove(KEY)
    assert cache.entries() == []


def test_code_hash_changes_with_module_source(tmp_path, monkeypatch):
    mod = tmp_path / "codehash_probe.py"
    mod.write_text("def f():\n    return 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import codehash_probe

    h1 = code_hash([codehash_probe.f])
    assert h1 == code_hash([codehash_probe.f])
    mod.write_text("def f():\n    return 1  # edited\n")
    assert code_hash([codehash_probe.f]) != h1


@pytest.mark.parametrize("statement", [
    "from hashprobe_pkg.impl import value",         # absolute, inside the function
    "from .impl import value",                      # relative
    "from hashprobe_pkg import impl; value = impl.value",  # a submodule named after import
    "import hashprobe_pkg.impl as impl; value = impl.value",
])
def test_code_hash_follows_imports_inside_functions(tmp_path, monkeypatch, statement):
    """A stage that imports its implementation when it computes (a lazy import) must still rerun when that
    implementation is edited, though the module is not imported when the key is computed."""
    import importlib
    import sys

    pkg = tmp_path / "hashprobe_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "stage.py").write_text(f"def f():\n    {statement}\n    return value()\n")
    (pkg / "impl.py").write_text("from .deeper import k\n\ndef value():\n    return k\n")
    (pkg / "deeper.py").write_text("k = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in [n for n in sys.modules if n.startswith("hashprobe_pkg")]:
        del sys.modules[name]
    monkeypatch.setattr(sys, "dont_write_bytecode", True)
    stage = importlib.import_module("hashprobe_pkg.stage")
    assert "hashprobe_pkg.impl" not in sys.modules
    h1 = code_hash([stage.f])
    assert "hashprobe_pkg.impl" not in sys.modules  # found from the source, nothing imported
    (pkg / "impl.py").write_text("from .deeper import k\n\ndef value():\n    return k + 0  # edited\n")
    h2 = code_hash([stage.f])
    assert h2 != h1
    (pkg / "deeper.py").write_text("k = 2\n")  # a module the lazily imported one imports
    assert code_hash([stage.f]) != h2
    assert stage.f() == 2
    for name in [n for n in sys.modules if n.startswith("hashprobe_pkg")]:
        del sys.modules[name]


def test_the_report_stage_key_follows_the_figure_modules():
    """The report stage imports edlpipe.figures.* inside its function; an edit of a figure must rerun it."""
    from pathlib import Path

    from edlpipe.cache import _import_statements, _source_deps
    from edlpipe.stages import report

    statements = _import_statements(Path(report.__file__).read_bytes())
    deps = _source_deps(statements, "edlpipe.stages", frozenset({"edlpipe"}))
    assert {"edlpipe.figures.trajectory", "edlpipe.figures.render", "edlpipe.figures.common"} <= deps


def test_state_file_written_once_per_run_and_not_when_unchanged(demo, monkeypatch):
    from edlpipe import cache as cache_mod
    from edlpipe.runner import Session

    writes = []
    real = cache_mod._write_text_atomic

    def counting(path, text):
        if path.parent.name == "state":
            writes.append(path.name)
        return real(path, text)

    monkeypatch.setattr(cache_mod, "_write_text_atomic", counting)
    session = Session(demo, demo.parent / ".cache")
    session.run()
    assert writes == ["demo.json"]  # one write for all stages
    state = session.cache.read_state("demo")
    assert sorted(state) == sorted(n.id for n in session.pipeline.nodes)
    Session(demo, demo.parent / ".cache").run()
    assert writes == ["demo.json"]  # an all-cached rerun changes nothing: no write
    assert session.cache.read_state("demo") == state


def test_state_records_the_stages_finished_before_a_failure(demo, monkeypatch):
    from edlpipe.runner import Session

    session = Session(demo, demo.parent / ".cache")
    last = session.pipeline.nodes[-1].id
    real = Session._compute

    def failing(self, node, *args, **kwargs):
        if node.id == last:
            raise RuntimeError("boom")
        return real(self, node, *args, **kwargs)

    monkeypatch.setattr(Session, "_compute", failing)
    with pytest.raises(RuntimeError, match="boom"):
        session.run()
    assert sorted(session.cache.read_state("demo")) == sorted(n.id for n in session.pipeline.nodes[:-1])


def test_reference_path_results_are_cached_apart(demo, monkeypatch):
    from edlpipe.runner import Session

    jit_keys = {k: v[0] for k, v in Session(demo, demo.parent / ".cache").keys().items()}
    monkeypatch.setenv("EDLPIPE_JIT", "0")
    ref = Session(demo, demo.parent / ".cache").keys()
    assert all(ref[k][0] != jit_keys[k] for k in jit_keys)
    assert all(rec["kernels"] == "reference" for _, rec in ref.values())


@pytest.mark.parametrize("name,suffix", [
    ("a.csv", ".csv"), ("A.CSV", ".csv"), ("imu.csv.gz", ".csv.gz"), ("IMU.CSV.GZ", ".csv.gz"), ("x.parquet", ".parquet"),
    ("run.2024.csv", ".csv"), ("data.gz", ".gz"), ("noext", ""), ("v1.2/table.csv", ".csv"),
])
def test_read_suffix_is_the_part_of_the_name_that_picks_the_parser(name, suffix):
    from edlpipe.cache import read_suffix

    assert read_suffix(Path(name)) == suffix


def test_the_key_of_a_file_reading_stage_follows_the_suffix_not_the_name(tmp_path):
    """Issue 14 class 6: the same bytes under a .parquet name are another input (they are read by another parser);
    a renamed file with the same suffix and bytes is the same input (no recompute)."""
    from edlpipe.runner import Session

    text = "t_s,a_m_s2\n0.0,1.0\n0.1,2.0\n0.2,3.0\n"
    for name in ("a.csv", "b.csv", "a.parquet", "a.CSV"):
        (tmp_path / name).write_text(text)

    def key(source: str) -> str:
        p = tmp_path / "p.toml"
        p.write_text(f'[pipeline]\nname = "k"\n\n[stages.read]\nuses = "read_telemetry"\nsource = "{source}"\n'
                     'reader = { name = "table", columns = { a_z_m_s2 = "a_m_s2" } }\nentry_epoch_offset_s = 0.0\n'
                     'outputs = { telemetry = "tel" }\n')
        return Session(p, tmp_path / "cache").keys()["read"][0]

    assert key("a.csv") == key("b.csv") == key("a.CSV")
    assert key("a.parquet") != key("a.csv")
