"""HashMemo: digests reused across runs only for files that provably did not change (issue 15: an all-cached rerun
should not re-read every cache entry and data file). An edit that keeps the size within the same second, even with
the mtime put back, is re-hashed; a file changed within the racy margin of its hashing is re-hashed; the memo is
used by cache lookups and key computation, never by `edlpipe verify`."""

from __future__ import annotations

import hashlib
import json
import os
import time

import pandas as pd
import pytest

from edlpipe import cache as cache_mod
from edlpipe.cache import RACY_MARGIN_NS, Cache, HashMemo, code_hash

KEY = "ab" + "0" * 62


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@pytest.fixture
def later(monkeypatch):
    """Pretend the hashing happens 10 s after the files were written (so their records are trusted later)."""
    monkeypatch.setattr(cache_mod, "_now_ns", lambda: time.time_ns() + 10 * RACY_MARGIN_NS)


def _name(path) -> str:
    return "path:" + hashlib.sha256(os.fsencode(os.path.abspath(path))).hexdigest()


def _counting(monkeypatch) -> list:
    reads = []
    real = cache_mod.sha256_file
    monkeypatch.setattr(cache_mod, "sha256_file", lambda p: reads.append(os.path.basename(p)) or real(p))
    return reads


def test_an_old_unchanged_file_is_not_read_again(tmp_path, later, monkeypatch):
    f = tmp_path / "data.csv"
    f.write_bytes(b"t_s,a\n0,1\n")
    memo = HashMemo(tmp_path / "memo.json")
    assert memo.sha256(f) == _sha(f.read_bytes())
    memo.save()
    reads = _counting(monkeypatch)
    again = HashMemo(tmp_path / "memo.json")  # a later process
    assert again.sha256(f) == _sha(f.read_bytes()) and reads == []


def test_an_edit_keeping_size_and_second_is_rehashed_even_with_the_mtime_put_back(tmp_path, later):
    f = tmp_path / "data.csv"
    f.write_bytes(b"t_s,a\n0,1\n")
    st = os.stat(f)
    memo = HashMemo(tmp_path / "memo.json")
    memo.sha256(f)
    memo.save()
    f.write_bytes(b"t_s,a\n0,2\n")  # same size, same second
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))  # mtime exactly as before (cp -p, touch -d, tar x)
    assert os.stat(f).st_size == st.st_size and os.stat(f).st_mtime_ns == st.st_mtime_ns
    assert HashMemo(tmp_path / "memo.json").sha256(f) == _sha(b"t_s,a\n0,2\n")


def test_a_file_replaced_by_another_of_the_same_size_and_mtime_is_rehashed(tmp_path, later):
    f, other = tmp_path / "data.csv", tmp_path / "other.csv"
    f.write_bytes(b"aaaa")
    other.write_bytes(b"bbbb")
    memo = HashMemo(tmp_path / "memo.json")
    memo.sha256(f)
    memo.save()
    st = os.stat(f)
    os.utime(other, ns=(st.st_atime_ns, st.st_mtime_ns))
    os.replace(other, f)  # another inode (and a new ctime) under the same name
    assert HashMemo(tmp_path / "memo.json").sha256(f) == _sha(b"bbbb")


def test_racy_records_are_not_trusted(tmp_path):
    """A record whose hashing was not clearly after the file's last change is never used, even when size, times
    and inode all match (git's racy-timestamp rule); one from long after the change is."""
    f = tmp_path / "data.csv"
    f.write_bytes(b"abcd")
    st = os.stat(f)
    sig = [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino, st.st_dev]
    memo_path = tmp_path / "memo.json"
    for hashed_at, expected in ((st.st_ctime_ns, _sha(b"abcd")),  # hashed in the same instant: racy
                                (st.st_ctime_ns + RACY_MARGIN_NS, _sha(b"abcd")),  # at the margin: racy
                                (st.st_ctime_ns + RACY_MARGIN_NS + 1, "f" * 64)):  # clearly later: trusted
        memo_path.write_text(json.dumps({"format": 1, "files": {_name(f): [*sig, hashed_at, "f" * 64]}}))
        assert HashMemo(memo_path).sha256(f) == expected


def test_a_file_changing_while_hashed_is_not_remembered(tmp_path, later, monkeypatch):
    f = tmp_path / "data.csv"
    f.write_bytes(b"abcd")
    real = cache_mod.sha256_file

    def hash_then_edit(path):
        digest = real(path)
        f.write_bytes(b"abcde")
        return digest

    monkeypatch.setattr(cache_mod, "sha256_file", hash_then_edit)
    memo = HashMemo(tmp_path / "memo.json")
    memo.sha256(f)
    memo.save()
    assert not (tmp_path / "memo.json").exists()


@pytest.mark.parametrize("content", ["not json", "[]", '{"format": 99, "files": {}}', '{"format": 1, "files": []}',
                                     '{"format": 1, "files": {"x": [1, 2]}}'])
def test_a_damaged_memo_counts_as_empty_and_is_rewritten(tmp_path, later, content):
    f = tmp_path / "data.csv"
    f.write_bytes(b"abcd")
    (tmp_path / "memo.json").write_text(content)
    memo = HashMemo(tmp_path / "memo.json")
    assert memo.sha256(f) == _sha(b"abcd")
    memo.save()
    assert _name(f) in json.loads((tmp_path / "memo.json").read_text())["files"]


def test_an_unwritable_memo_is_not_an_error(tmp_path, later):
    f = tmp_path / "data.csv"
    f.write_bytes(b"abcd")
    (tmp_path / "blocked").write_text("a file where the memo's folder would be")
    memo = HashMemo(tmp_path / "blocked" / "memo.json")
    assert memo.sha256(f) == _sha(b"abcd")
    memo.save()  # no exception


def _entry(cache: Cache):
    with cache.lock(KEY):
        return cache.write(KEY, {"out": pd.DataFrame({"t_s": [0.0, 1.0]})}, {"plot.png": b"\x89PNG"}, {"stage": "s"})


def test_lookup_reuses_digests_and_still_sees_an_edited_entry_file(tmp_path, later, monkeypatch):
    cache = Cache(tmp_path / "c")
    entry = _entry(cache)
    assert cache.lookup(KEY) is not None
    cache.save_memo()
    reads = _counting(monkeypatch)
    again = Cache(tmp_path / "c")
    assert again.lookup(KEY) is not None and reads == []  # a later run: nothing re-read
    png = entry.path / "artifacts" / "plot.png"
    st = os.stat(png)
    png.write_bytes(b"\x89PNX")  # same size, same second, mtime put back
    os.utime(png, ns=(st.st_atime_ns, st.st_mtime_ns))
    third = Cache(tmp_path / "c")
    assert third.lookup(KEY, quarantine=False) is None
    assert "artifacts/plot.png checksum mismatch" in third.warnings[0]


def test_verify_rereads_every_file_whatever_the_memo_says(tmp_path, later, monkeypatch):
    cache = Cache(tmp_path / "c")
    _entry(cache)
    cache.lookup(KEY)
    cache.save_memo()
    reads = _counting(monkeypatch)
    n, bad = Cache(tmp_path / "c").verify_all()
    assert n == 1 and bad == [] and sorted(reads) == ["out.parquet", "plot.png"]


def test_an_all_cached_rerun_reads_no_file_twice(demo, later, monkeypatch):
    """The second all-cached run of the demo pipeline re-reads neither its data files nor its entries; the keys
    are the same as without the memo."""
    from edlpipe.runner import Session

    Session(demo, demo.parent / ".cache").run()
    first = Session(demo, demo.parent / ".cache")
    assert {r.status for r in first.run()} == {"cached"}
    reads = _counting(monkeypatch)
    second = Session(demo, demo.parent / ".cache")
    assert {r.status for r in second.run()} == {"cached"} and reads == []
    monkeypatch.setattr(cache_mod.HashMemo, "_read", staticmethod(lambda path: {}))  # no memo at all
    assert Session(demo, demo.parent / ".cache").keys() == second.keys()


def test_code_hash_through_the_memo_is_the_same_reads_nothing_again_and_follows_edits(tmp_path, later,
                                                                                       monkeypatch):
    """code_hash(files=memo): the same hash as without; a later run neither re-reads nor re-parses an unchanged
    source; an edit of a lazily imported module (same size, same second, mtime put back) changes the hash."""
    import importlib
    import sys

    pkg = tmp_path / "memoprobe_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "stage.py").write_text("def f():\n    from .impl import value\n    return value()\n")
    (pkg / "impl.py").write_text("def value():\n    return 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, "dont_write_bytecode", True)
    stage = importlib.import_module("memoprobe_pkg.stage")
    plain = code_hash([stage.f])
    memo = HashMemo(tmp_path / "memo.json")
    assert code_hash([stage.f], files=memo) == plain
    memo.save()
    reads = _counting(monkeypatch)
    real_parse = cache_mod._import_statements
    monkeypatch.setattr(cache_mod, "_import_statements", lambda src: pytest.fail("source parsed again"))
    assert code_hash([stage.f], files=HashMemo(tmp_path / "memo.json")) == plain and reads == []
    monkeypatch.setattr(cache_mod, "_import_statements", real_parse)
    impl = pkg / "impl.py"
    st = os.stat(impl)
    impl.write_text("def value():\n    return 2\n")
    os.utime(impl, ns=(st.st_atime_ns, st.st_mtime_ns))
    edited = code_hash([stage.f], files=HashMemo(tmp_path / "memo.json"))
    assert edited != plain and edited == code_hash([stage.f])
    for name in [n for n in sys.modules if n.startswith("memoprobe_pkg")]:
        del sys.modules[name]
