"""Content-addressed Parquet cache: keys, manifests, atomic entries, per-entry locks.

Layout of a cache folder::

    entries/<k[:2]>/<key>/manifest.json     written last; lists every file with its size and SHA-256
    entries/<k[:2]>/<key>/<dataset>.parquet one per output slot; schema metadata carries units and provenance
    entries/<k[:2]>/<key>/artifacts/...     files a stage handed over (e.g. PNG plots)
    tmp/                                    entries being written (renamed into entries/ when complete)
    locks/<key>.lock                        one lock file per entry (fcntl.flock)
    state/<pipeline>.json                   what each stage's key was made of at its last run (for `status`)
    memo/file-hashes.json                   SHA-256 of files already read, with their time stamps (HashMemo)

An entry counts only if its manifest parses, has the expected shape, and every file it lists exists with the
recorded size and checksum (a checksum already computed by an earlier run is reused for a file whose size, time
stamps and inode have not changed since: :class:`HashMemo`; ``edlpipe verify`` re-reads every file); anything else is reported with a one-line warning, moved away and recomputed. A state
file that is not a table of stage records (damaged, or valid JSON of another shape) is warned about and replaced;
it only feeds ``status``. Names that come from users (the pipeline name in ``state/`` and ``locks/``) are turned
into safe file names (:func:`file_component`). Entries are written into ``tmp/``
and renamed into place in one step, so a run killed at any moment leaves no entry that a later run trusts.
Keys contain no absolute path, time stamp or host name, so a cache folder copied elsewhere gives all hits.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import inspect
import json
import os
import re
import shutil
import sys
import time
import uuid
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Iterable, Mapping


from .errors import EdlpipeError, shorten
from .units import column_units

if TYPE_CHECKING:  # imported where used, so that neither CLI start nor a cached run loads them
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

__all__ = [
    "CACHE_FORMAT",
    "Cache",
    "CacheWriteError",
    "OutputNotStorable",
    "file_component",
    "read_suffix",
    "Entry",
    "canonical_json",
    "sha256_file",
    "HashMemo",
    "code_hash",
    "write_parquet",
    "read_parquet",
]

CACHE_FORMAT = 1
METADATA_KEY = b"edlpipe"

# Framework modules are not part of a stage's code hash: editing the runner must not invalidate every entry.
_FRAMEWORK_MODULES = {
    "edlpipe", "edlpipe.stage", "edlpipe.models", "edlpipe.hookspecs", "edlpipe.plugins", "edlpipe.cache",
    "edlpipe.runner", "edlpipe.pipeline", "edlpipe.errors", "edlpipe.testing", "edlpipe.units", "edlpipe.contracts",
    "edlpipe.conformance",
}


class OutputNotStorable(TypeError):
    """A stage returned a frame Parquet cannot hold (the message names the output slot and the column)."""


class CacheWriteError(EdlpipeError):
    """The cache folder cannot be written (disk full, read-only, permissions): one line naming the folder and the
    system's reason; exit 1. Nothing half-written is trusted by a later run."""

    exit_code = 1


def _io_reason(exc: OSError) -> str:
    """``No space left on device (errno 28)`` for an OSError from the OS or from pyarrow (which puts the errno in
    its message)."""
    import re

    errno = exc.errno
    if not errno:
        m = re.search(r"\[errno (\d+)\]", str(exc), re.I)
        errno = int(m.group(1)) if m else None
    return f"{os.strerror(errno)} (errno {errno})" if errno else shorten(str(exc), 200)


_SAFE = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.+-"


def file_component(name: str) -> str:
    """``name`` as one safe file-name component: unchanged when it is 1-100 characters of letters, digits and
    ``_.+-`` not starting with ``.``; otherwise those characters (others become ``_``), cut to 60, plus ``-`` and 12
    hex digits of its SHA-256 (so distinct names never share a file)."""
    if 0 < len(name) <= 100 and all(c in _SAFE for c in name) and not name.startswith("."):
        return name
    safe = "".join(c if c in _SAFE else "_" for c in name)[:60].lstrip(".")
    return f"{safe}-{hashlib.sha256(name.encode('utf-8', 'surrogatepass')).hexdigest()[:12]}"


_COMPRESSION_SUFFIXES = (".gz", ".bz2", ".xz", ".zst", ".zip", ".tar")


def read_suffix(path: Path) -> str:
    """The part of a file name that decides how it is read: its last suffix, lower case, and the one before when the
    last is a compression suffix (``.csv.gz``). Part of every cache key that hashes the file (the CSV's bytes
    under a ``.parquet`` name are a different input)."""
    suffixes = [x.lower() for x in Path(path).suffixes]
    if not suffixes:
        return ""
    if suffixes[-1] in _COMPRESSION_SUFFIXES and len(suffixes) > 1:
        return "".join(suffixes[-2:])
    return suffixes[-1]


def canonical_json(obj: Any) -> str:
    """Deterministic JSON (sorted keys, no whitespace); Paths and tuples are normalised."""
    return json.dumps(_canon(obj), sort_keys=True, separators=(",", ":"), allow_nan=True)


def _canon(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _canon(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_canon(v) for v in obj]
    if isinstance(obj, float):
        return repr(obj)  # exact, and distinguishes 5 from 5.0 only via the declared type (already coerced)
    if isinstance(obj, Path):
        raise TypeError("absolute paths must not enter a cache key")
    if hasattr(obj, "canonical"):
        return _canon(obj.canonical())
    return obj


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


RACY_MARGIN_NS = 2_000_000_000
"""A remembered digest is trusted only for a file last changed (mtime and ctime) more than this before it was
hashed: the time-stamp granularity of common file systems (ns on ext4/xfs/btrfs, 1-2 s on FAT, exFAT and some
network file systems)."""

_MEMO_FORMAT = 1
_MEMO_MAX_RECORDS = 20_000
_now_ns = time.time_ns


class HashMemo:
    """SHA-256 digests of files remembered across runs in one JSON file, so that a run does not re-read files that
    have not changed (the cache entries it checks, the data files it hashes into keys).

    A digest is reused only when the file's ``(size, mtime_ns, ctime_ns, inode, device)`` are exactly those seen
    when it was hashed AND both time stamps are older than that moment by more than :data:`RACY_MARGIN_NS` (git's
    racy-timestamp rule: a file changed within the time-stamp granularity of its hashing could change again
    without its time stamps changing; such a file is hashed again at every run until it is old enough). The
    ctime cannot be set by a user (``touch -d``, ``cp -p``, archives and ``os.utime`` set mtime only) and moves to
    "now" at every write, rename or chmod, so an edit that keeps the size and restores the mtime is still seen. A
    file that changed while it was being hashed is not remembered. A missing, damaged or foreign memo file counts
    as empty, and writing it is best effort (a read-only cache folder just hashes every time). What it cannot see
    is a change below the file system (bit rot): ``edlpipe verify`` never uses the memo, it re-reads every file."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._records: dict[str, list] | None = None
        self._changed: dict[str, list] = {}
        self._derived: dict[str, dict] | None = None
        self._derived_changed: dict[str, dict] = {}

    @staticmethod
    def _doc(path: Path) -> dict:
        try:
            doc = json.loads(path.read_text())
        except (OSError, ValueError):
            return {}
        return doc if isinstance(doc, dict) and doc.get("format") == _MEMO_FORMAT else {}

    @classmethod
    def _read(cls, path: Path) -> dict[str, list]:
        files = cls._doc(path).get("files")
        if not isinstance(files, dict):
            return {}
        return {k: v for k, v in files.items() if isinstance(v, list) and len(v) == 7
                and all(isinstance(x, int) and not isinstance(x, bool) for x in v[:6]) and isinstance(v[6], str)}

    @classmethod
    def _read_derived(cls, path: Path) -> dict[str, dict]:
        derived = cls._doc(path).get("derived")
        if not isinstance(derived, dict):
            return {}
        return {kind: table for kind, table in derived.items() if isinstance(table, dict)}

    def derived(self, kind: str, digest: str):
        """A value computed from the content with SHA-256 ``digest`` (hex) by a pure function named ``kind``
        (e.g. the import statements of a source), remembered by :meth:`remember`; None if not known. Keyed by
        content, so no time-stamp rule is needed."""
        if self._derived is None:
            self._derived = self._read_derived(self.path)
        return self._derived.get(kind, {}).get(digest)

    def remember(self, kind: str, digest: str, value):
        """Remember ``value`` (JSON) as the result of ``kind`` for the content ``digest``; returns ``value``."""
        if self._derived is None:
            self._derived = self._read_derived(self.path)
        self._derived.setdefault(kind, {})[digest] = value
        self._derived_changed.setdefault(kind, {})[digest] = value
        return value

    def sha256(self, path: Path, name: str | None = None) -> str:
        """SHA-256 (hex) of the file ``path``; ``name`` is its record in the memo (default: the SHA-256 of its
        absolute path: no absolute path is stored in a cache folder, which stays valid when copied elsewhere)."""
        if self._records is None:
            self._records = self._read(self.path)
        name = name or "path:" + hashlib.sha256(os.fsencode(os.path.abspath(path))).hexdigest()
        st = os.stat(path)
        sig = [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino, st.st_dev]
        rec = self._records.get(name)
        if rec is not None and rec[:5] == sig and max(sig[1], sig[2]) < rec[5] - RACY_MARGIN_NS:
            return rec[6]
        hashed_at = _now_ns()
        digest = sha256_file(path)
        st = os.stat(path)
        if [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino, st.st_dev] == sig:  # unchanged meanwhile
            self._records[name] = self._changed[name] = [*sig, hashed_at, digest]
        return digest

    def save(self) -> None:
        """Merge what this process hashed into the memo file (atomic replace; silent if it cannot be written)."""
        if not self._changed and not self._derived_changed:
            return
        records = {**self._read(self.path), **self._changed}
        if len(records) > _MEMO_MAX_RECORDS:  # entries removed long ago: keep the most recently hashed
            records = dict(sorted(records.items(), key=lambda kv: kv[1][5])[-_MEMO_MAX_RECORDS:])
        derived = self._read_derived(self.path)
        for kind, table in self._derived_changed.items():
            merged = {**derived.get(kind, {}), **table}
            derived[kind] = dict(list(merged.items())[-_MEMO_MAX_RECORDS:])  # the newest, if it ever grows large
        self._changed, self._derived_changed = {}, {}
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.{uuid.uuid4().hex[:6]}.tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp.write_text(json.dumps({"format": _MEMO_FORMAT, "files": records, "derived": derived},
                                      separators=(",", ":")))
            os.replace(tmp, self.path)
        except OSError:
            with contextlib.suppress(OSError):
                tmp.unlink()


def _package_root(name: str) -> str:
    return name.split(".", 1)[0]


_IMPORT_RE = re.compile(
    rb"^[ \t]*(?:from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n#;]+)|import[ \t]+([\w., \t]+))", re.M)


def _import_statements(source: bytes) -> list:
    """The import statements of a module's source (module level and inside functions), as parsed from the text
    alone (a pure function of the bytes, so :class:`HashMemo` may remember it by the source's digest):
    ``["import", [names]]`` for ``import a.b, c as d``, ``["from", base, [names]]`` for ``from base import x, y``
    (``base`` as written, with its leading dots)."""
    out = []
    for m in _IMPORT_RE.finditer(source):
        if m.group(3) is not None:  # import a.b, c as d
            out.append(["import", [part.split()[0] for part in m.group(3).decode().split(",") if part.strip()]])
        else:
            items = m.group(2).decode().strip().strip("()")
            out.append(["from", m.group(1).decode(),
                        [item.split()[0] for item in items.replace("\n", " ").split(",") if item.strip()]])
    return out


def _source_deps(statements: list, package: str, roots: frozenset[str]) -> frozenset[str]:
    """Package-local module names that the import ``statements`` (:func:`_import_statements`) of a module of
    ``package`` name, found without importing anything: ``from a.b import c`` gives ``a.b`` and, when a file of
    that name exists now, ``a.b.c``; relative imports are resolved against ``package``."""
    deps = set()
    for statement in statements:
        if statement[0] == "import":
            candidates = statement[1]
        else:
            base = statement[1]
            if base.startswith("."):
                level = len(base) - len(base.lstrip("."))
                parent = package.split(".") if package else []
                parent = parent[: len(parent) - (level - 1)] if level > 1 else parent
                rest = base.lstrip(".")
                base = ".".join(parent + ([rest] if rest else []))
            subs = [f"{base}.{item}" for item in statement[2]]
            candidates = [base] + ([s for s in subs if _module_file(s) is not None] if _is_package(base) else [])
        for name in candidates:
            if name and _package_root(name) in roots and name not in _FRAMEWORK_MODULES:
                deps.add(name)
    return frozenset(deps)


def _is_package(name: str) -> bool:
    """Whether a package-local name is a package (``from package import submodule`` can name modules)."""
    mod = sys.modules.get(name)
    if mod is not None:
        return hasattr(mod, "__path__")
    file = _module_file(name)
    return file is not None and file.name == "__init__.py"


def _module_file(name: str) -> Path | None:
    """The source file of a package-local module, located from its (imported) top-level package's folder without
    importing the module itself."""
    root = sys.modules.get(_package_root(name))
    for folder in getattr(root, "__path__", None) or ():
        path = os.path.join(folder, *name.split(".")[1:])
        for candidate in (path + ".py", os.path.join(path, "__init__.py")):
            if os.path.isfile(candidate):
                return Path(candidate)
    return None


def _module_source(mod: ModuleType) -> bytes:
    """The module's source as on disk (the file, not linecache, so an edit is seen at once)."""
    file = getattr(mod, "__file__", None)
    if file and file.endswith(".py"):
        try:
            return Path(file).read_bytes()
        except OSError:
            pass
    try:
        return inspect.getsource(mod).encode()
    except (OSError, TypeError):
        return mod.__name__.encode()


def code_hash(objs: Iterable[Any], extra_modules: Iterable[str] = (), memo: dict | None = None,
              files: HashMemo | None = None) -> str:
    """Hash of the source of the modules defining ``objs`` and of the package-local modules they import,
    transitively, including imports inside functions (the edlpipe framework modules excluded). An edit anywhere in
    that code changes the hash. ``memo`` (a dict the caller keeps for one set of keys, e.g. one run) holds each
    module's source digest and dependencies, read once for all the stages and models that share them. ``files``
    (a cache's :class:`HashMemo`) remembers across runs the digest of each unchanged source file and the import
    statements parsed from each digest: a rerun then reads no source (the hash is the same with or without it)."""
    memo = {} if memo is None else memo
    start = set(extra_modules)
    roots = {"edlpipe"}
    for obj in objs:
        name = getattr(obj, "__module__", None)
        if name:
            start.add(name)
            roots.add(_package_root(name))
    seen: dict[str, bytes] = {}  # module name -> SHA-256 of its source
    stack = sorted(start)
    while stack:
        name = stack.pop()
        if name in seen:
            continue
        memo_key = (name, frozenset(roots))
        if memo_key not in memo:
            # The module's imports are read from its source (module level and inside functions), never from its
            # namespace, so the closure does not depend on what this process happens to have imported.
            mod = sys.modules.get(name)
            file = None if mod is not None else _module_file(name)
            if mod is None and file is None:  # not a module (an attribute imported with ``from package import x``)
                memo[memo_key] = None
            else:
                is_pkg = hasattr(mod, "__path__") if mod is not None else file.name == "__init__.py"
                package = name if is_pkg else name.rpartition(".")[0]
                digest, statements = _module_digest(mod, file, files)
                memo[memo_key] = (digest, _source_deps(statements, package, frozenset(roots)))
        if memo[memo_key] is None:
            continue
        digest, deps = memo[memo_key]
        seen[name] = digest
        stack.extend(sorted(deps - seen.keys()))
    h = hashlib.sha256()
    for name in sorted(seen):
        h.update(name.encode() + b"\0" + seen[name])
    return h.hexdigest()


def _module_digest(mod: ModuleType | None, file: Path | None, files: HashMemo | None) -> tuple[bytes, list]:
    """SHA-256 (bytes) of a module's source as on disk, and its import statements; through ``files`` when given
    and the module has a source file."""
    if file is None and mod is not None:
        path = getattr(mod, "__file__", None)
        file = Path(path) if path and path.endswith(".py") else None
    if files is not None and file is not None:
        try:
            digest = files.sha256(file)
        except OSError:
            pass
        else:
            statements = files.derived("imports", digest)
            if statements is None:
                source = file.read_bytes()
                if hashlib.sha256(source).hexdigest() == digest:  # not rewritten since it was hashed
                    statements = files.remember("imports", digest, _import_statements(source))
                else:
                    return hashlib.sha256(source).digest(), _import_statements(source)
            return bytes.fromhex(digest), statements
    source = _module_source(mod) if mod is not None else file.read_bytes()
    return hashlib.sha256(source).digest(), _import_statements(source)


def write_parquet(df: pd.DataFrame, path: Path, provenance: Mapping[str, Any]) -> None:
    """Write ``df`` with units, ``attrs['meta']`` and provenance in the schema metadata.

    Raises :class:`OutputNotStorable` (one line naming the column or metadata key) for a frame Parquet cannot hold
    faithfully: duplicate or non-string column names, an object column mixing kinds of values, units or metadata
    that are not JSON."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    _check_storable(df)
    units = column_units(df.columns, df.attrs.get("units"))
    meta = {"units": units, "meta": df.attrs.get("meta", {}), "provenance": dict(provenance)}
    plain = df.copy(deep=False)
    plain.attrs = {}  # units/meta/provenance go in our own metadata key below, not (again) in pandas' one
    try:
        table = pa.Table.from_pandas(plain, preserve_index=False)
    except (pa.ArrowException, TypeError, ValueError) as exc:
        raise OutputNotStorable(f"cannot be stored as Parquet: {type(exc).__name__}: "
                                f"{shorten((str(exc).splitlines() or [''])[0], 200)}") from exc
    md = dict(table.schema.metadata or {})
    md[METADATA_KEY] = json.dumps(meta, default=_json_default).encode()
    table = table.replace_schema_metadata(md)
    pq.write_table(table, path)


def _check_storable(df: pd.DataFrame) -> None:
    """One line naming the first thing in ``df`` that Parquet would refuse or silently change."""
    cols = list(df.columns)
    bad = [c for c in cols if not isinstance(c, str)]
    if bad:
        raise OutputNotStorable(f"has column names that are not strings: {shorten(repr(bad[:5]))}")
    dup = sorted({c for c in cols if cols.count(c) > 1}) if len(set(cols)) != len(cols) else []
    if dup:
        raise OutputNotStorable(f"has duplicate column names: {shorten(', '.join(map(repr, dup)))} (Parquet needs "
                                "one column per name)")
    for i, c in enumerate(cols):
        col = df.iloc[:, i]
        if col.dtype != object:
            continue
        kinds: dict[str, int] = {}
        for row, v in enumerate(col.tolist()):
            if v is None or (isinstance(v, float) and v != v):
                continue
            kind = ("bool" if isinstance(v, bool) else "number" if isinstance(v, (int, float, complex))
                    else "text" if isinstance(v, str) else "bytes" if isinstance(v, bytes) else type(v).__name__)
            kinds.setdefault(kind, row)
            if len(kinds) > 1:
                first, second = sorted(kinds, key=kinds.get)[:2]
                raise OutputNotStorable(
                    f"column {shorten(repr(c))} mixes {first} and {second} values (first {second} in row "
                    f"{kinds[second]}: {shorten(repr(v), 40)}); a Parquet column holds one type")
    for key in ("meta", "units"):
        where = _not_json(df.attrs.get(key, {}), f"attrs[{key!r}]")
        if where:
            raise OutputNotStorable(f"{where}; metadata must be JSON: numbers, strings, booleans, lists, tables")


def _not_json(value, where: str, depth: int = 0) -> str | None:
    """Where in ``value`` something is not JSON (after numpy scalars/arrays and paths are converted), else None."""
    import numpy as np

    if value is None or isinstance(value, (str, bool, int, float, np.generic, np.ndarray, Path)):
        return None
    if depth > 32:
        return f"{where} is nested more than 32 levels deep"
    if isinstance(value, dict):
        for k, v in value.items():
            if not isinstance(k, (str, int, float, bool)) and k is not None:
                return f"{where} has a key of type {type(k).__name__} ({shorten(repr(k), 40)})"
            found = _not_json(v, f"{where}[{shorten(repr(k), 40)}]", depth + 1)
            if found:
                return found
        return None
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            found = _not_json(v, f"{where}[{i}]", depth + 1)
            if found:
                return found
        return None
    return f"{where} is a {type(value).__name__} ({shorten(repr(value), 40)})"


def _json_default(obj):
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def read_parquet(path: Path) -> pd.DataFrame:
    """Read a cached dataset and restore ``attrs['units']``, ``attrs['meta']`` and ``attrs['provenance']``."""
    import pyarrow.parquet as pq
    table = pq.read_table(path)
    df = table.to_pandas()
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    if raw:
        meta = json.loads(raw)
        df.attrs["units"] = meta.get("units", {})
        df.attrs["meta"] = meta.get("meta", {})
        df.attrs["provenance"] = meta.get("provenance", {})
    return df


class Entry:
    """A complete, verified cache entry."""

    def __init__(self, path: Path, manifest: dict):
        self.path = path
        self.manifest = manifest

    @property
    def key(self) -> str:
        return self.manifest["key"]

    def dataset_path(self, slot: str) -> Path:
        return self.path / self.manifest["datasets"][slot]

    def artifact_paths(self) -> list[Path]:
        return [self.path / rel for rel in self.manifest.get("artifacts", [])]

    def load(self, slot: str) -> pd.DataFrame:
        return read_parquet(self.dataset_path(slot))


class Cache:
    """A cache folder. All methods are safe to call from concurrent processes."""

    def __init__(self, root: Path):
        self.root = Path(root)
        self.warnings: list[str] = []
        """One-line warnings about damaged entries found by :meth:`lookup` (the caller prints and clears them)."""
        self.state_warnings: list[str] = []
        """One-line warnings about a damaged state file found by :meth:`read_state` (printed once by the CLI)."""
        self.memo = HashMemo(self.root / "memo" / "file-hashes.json")
        """Digests of the entry files (and of the data files a :class:`~edlpipe.runner.Session` hashes) checked
        by earlier runs; :meth:`save_memo` writes what this process added."""

    # -- paths -------------------------------------------------------------------------------------------
    def entry_dir(self, key: str) -> Path:
        return self.root / "entries" / key[:2] / key

    def _ensure(self) -> None:
        for sub in ("entries", "tmp", "locks", "state"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)

    # -- locking -----------------------------------------------------------------------------------------
    @contextlib.contextmanager
    def lock(self, key: str):
        """Exclusive lock on one entry, held while it is checked, computed and written."""
        try:
            self._ensure()
            fh = open(self.root / "locks" / f"{file_component(key)}.lock", "a+")
        except OSError as exc:
            raise CacheWriteError(f"cannot lock an entry of the cache in {self.root}: {_io_reason(exc)}") from exc
        with fh:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)

    # -- lookup ------------------------------------------------------------------------------------------
    def lookup(self, key: str, *, quarantine: bool = True) -> Entry | None:
        """Return the verified entry for ``key``, or None. A damaged entry is moved away with a warning."""
        path = self.entry_dir(key)
        if not path.exists():
            return None
        manifest, problem = self._verify(path, key)
        if problem is None:
            return Entry(path, manifest)
        self.warnings.append(f"cache entry {key[:12]} is invalid ({problem}); recomputing")
        if quarantine:
            self._discard(path)
        return None

    def save_memo(self) -> None:
        """Write the digests this process computed to the memo file (:class:`HashMemo`), if any."""
        self.memo.save()

    def _verify(self, path: Path, key: str, *, memo: bool = True) -> tuple[dict | None, str | None]:
        """``(manifest, None)`` for a complete entry, else ``(None, problem)``. ``memo``: reuse the digest an
        earlier run computed for a file that has not changed since (:class:`HashMemo`); False re-reads every
        file."""
        mpath = path / "manifest.json"
        try:
            manifest = json.loads(mpath.read_text())
        except FileNotFoundError:
            return None, "manifest missing"
        except (OSError, ValueError):
            return None, "manifest unreadable"
        shape = _manifest_shape_problem(manifest)
        if shape:
            return None, f"manifest malformed: {shape}"
        if manifest["key"] != key or manifest["format"] != CACHE_FORMAT or manifest["complete"] is not True:
            return None, "manifest incomplete or for another key"
        root = path.resolve()
        for rel, info in manifest["files"].items():
            fpath = path / rel
            if root not in fpath.resolve().parents:
                return None, f"manifest names a file outside the entry ({shorten(rel, 60)})"
            try:
                if fpath.stat().st_size != info["size"]:
                    return None, f"{rel} has the wrong size"
                digest = (self.memo.sha256(fpath, f"entries/{key[:2]}/{key}/{rel}") if memo
                          else sha256_file(fpath))
                if digest != info["sha256"]:
                    return None, f"{rel} checksum mismatch"
            except FileNotFoundError:
                return None, f"{rel} missing"
            except OSError:
                return None, f"{rel} unreadable"
        return manifest, None

    def _discard(self, path: Path) -> None:
        try:
            self._ensure()
        except OSError:
            return
        trash = self.root / "tmp" / f"trash-{uuid.uuid4().hex}"
        try:
            os.rename(path, trash)
        except OSError:
            return
        shutil.rmtree(trash, ignore_errors=True)

    # -- writing -----------------------------------------------------------------------------------------
    def write(
        self,
        key: str,
        datasets: Mapping[str, pd.DataFrame],
        artifacts: Mapping[str, bytes],
        provenance: Mapping[str, Any],
    ) -> Entry:
        """Write a complete entry atomically (caller holds the lock) and return it. A frame Parquet cannot hold is
        an :class:`OutputNotStorable`; a folder that cannot be written (disk full, permissions) a
        :class:`CacheWriteError`. Either way nothing of the entry is left behind."""
        tmp = self.root / "tmp" / f"{key}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        try:
            self._ensure()
            tmp.mkdir(parents=True)
        except OSError as exc:
            raise CacheWriteError(f"cannot write the cache in {self.root}: {_io_reason(exc)}") from exc
        try:
            files: dict[str, dict] = {}
            names: dict[str, str] = {}
            for slot, df in datasets.items():
                rel = f"{slot}.parquet"
                try:
                    write_parquet(df, tmp / rel, {**provenance, "slot": slot})
                except OSError:
                    raise
                except OutputNotStorable as exc:
                    raise OutputNotStorable(f"output {slot!r} {exc}") from exc
                except Exception as exc:  # pyarrow cannot represent the frame (odd dtype)
                    raise OutputNotStorable(f"output {slot!r} cannot be stored as Parquet: {type(exc).__name__}: "
                                            f"{shorten((str(exc).splitlines() or [''])[0], 200)}") from exc
                names[slot] = rel
            art_rel = []
            for fname, data in artifacts.items():
                rel = f"artifacts/{fname}"
                (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
                (tmp / rel).write_bytes(data)
                art_rel.append(rel)
            for rel in list(names.values()) + art_rel:
                fpath = tmp / rel
                files[rel] = {"size": fpath.stat().st_size, "sha256": sha256_file(fpath)}
            manifest = {
                "format": CACHE_FORMAT,
                "key": key,
                "datasets": names,
                "artifacts": art_rel,
                "files": files,
                "provenance": dict(provenance),
                "complete": True,
            }
            _write_text_atomic(tmp / "manifest.json", json.dumps(manifest, indent=1, default=_json_default))
            _fsync_dir(tmp)
            final = self.entry_dir(key)
            final.parent.mkdir(parents=True, exist_ok=True)
            if final.exists():
                self._discard(final)
            os.rename(tmp, final)
        except OSError as exc:
            shutil.rmtree(tmp, ignore_errors=True)
            raise CacheWriteError(f"cannot write the cache in {self.root}: {_io_reason(exc)}") from exc
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return Entry(final, manifest)

    # -- state (for `status`) ----------------------------------------------------------------------------
    def state_path(self, pipeline: str) -> Path:
        return self.root / "state" / f"{file_component(pipeline)}.json"

    def read_state(self, pipeline: str) -> dict:
        """The pipeline's state file: stage id -> key record. A damaged one (not JSON, or JSON of another shape:
        ``[]``, records that are not tables) is warned about (:attr:`warnings`) and read as empty or without the
        bad records; the next run writes a good one."""
        path = self.state_path(pipeline)
        try:
            state = json.loads(path.read_text())
        except FileNotFoundError:
            return {}
        except (OSError, ValueError):
            self._state_warning(f"state file {path.name} is damaged (not JSON); ignored, rewritten by the next run")
            return {}
        if not isinstance(state, dict):
            self._state_warning(f"state file {path.name} is damaged (a JSON {type(state).__name__}, expected a "
                                "table of stage records); ignored, rewritten by the next run")
            return {}
        bad = [k for k, v in state.items() if not isinstance(v, dict)]
        if bad:
            self._state_warning(f"state file {path.name}: {len(bad)} damaged stage record(s) ignored "
                                f"({shorten(', '.join(bad), 60)})")
        return {k: v for k, v in state.items() if isinstance(v, dict)}

    def _state_warning(self, message: str) -> None:
        if message not in self.state_warnings:
            self.state_warnings.append(message)

    def update_state(self, pipeline: str, stage_id: str, record: dict) -> None:
        self.update_states(pipeline, {stage_id: record})

    def update_states(self, pipeline: str, records: Mapping[str, dict]) -> None:
        """Merge ``records`` (stage id -> key record) into the pipeline's state file in one locked write; nothing
        is written when they are already there (an all-cached rerun)."""
        self._ensure()
        with self.lock(f"state-{file_component(pipeline)}"):
            state = self.read_state(pipeline)
            new = {**state, **records}
            if canonical_json(new) != canonical_json(state) or self.state_warnings:
                _write_text_atomic(self.state_path(pipeline), json.dumps(new, indent=1, sort_keys=True))

    # -- housekeeping ------------------------------------------------------------------------------------
    def entries(self) -> list[tuple[str, Path]]:
        base = self.root / "entries"
        if not base.exists():
            return []
        return [(p.name, p) for sub in sorted(base.iterdir()) if sub.is_dir() for p in sorted(sub.iterdir())]

    def manifest_of(self, path: Path) -> dict:
        """The manifest of the entry folder ``path`` as a table ({} if missing, damaged or of another shape)."""
        try:
            manifest = json.loads((path / "manifest.json").read_text())
        except (OSError, ValueError):
            return {}
        return manifest if isinstance(manifest, dict) else {}

    def verify_all(self, *, remove: bool = True) -> tuple[int, list[tuple[str, dict, str]]]:
        """Re-check every entry's manifest and checksums (``edlpipe verify``). Returns ``(n_checked, bad)`` with
        ``bad`` = ``[(key or folder name, manifest or {}, problem)]``; bad entries (and stray files among them)
        are removed unless ``remove=False``. Each entry is checked under its lock, so a run writing it meanwhile is
        not disturbed."""
        bad: list[tuple[str, dict, str]] = []
        base = self.root / "entries"
        if not base.exists():
            return 0, bad
        n = 0
        for sub in sorted(base.iterdir()):
            if not sub.is_dir():
                n += 1
                bad.append((sub.name, {}, "stray file in entries/"))
                if remove:
                    sub.unlink(missing_ok=True)
                continue
            for path in sorted(sub.iterdir()):
                n += 1
                key = path.name
                if not path.is_dir() or key[:2] != sub.name:
                    bad.append((key, {}, f"not an entry (entries/{sub.name}/{key})"))
                    if remove:
                        (shutil.rmtree(path, ignore_errors=True) if path.is_dir() else path.unlink(missing_ok=True))
                    continue
                with self.lock(key):
                    problem = self._verify(path, key, memo=False)[1] if path.exists() else None
                    if problem is not None:
                        bad.append((key, self.manifest_of(path), problem))
                        if remove:
                            self._discard(path)
        return n, bad

    def remove(self, key: str) -> None:
        with self.lock(key):
            self.remove_unlocked(key)

    def remove_unlocked(self, key: str) -> None:
        """Remove the entry of ``key``; the caller holds its lock."""
        path = self.entry_dir(key)
        if path.exists():
            self._discard(path)

    def clean_tmp(self) -> int:
        """Remove leftovers of killed runs from tmp/ (only ones no live process is writing)."""
        n = 0
        tmp = self.root / "tmp"
        if not tmp.exists():
            return 0
        for p in tmp.iterdir():
            parts = p.name.split("-")
            pid = int(parts[1]) if len(parts) >= 3 and parts[1].isdigit() else None
            if pid is not None and _pid_alive(pid) and pid != os.getpid():
                continue
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    p.unlink()
            n += 1
        return n


def _manifest_shape_problem(m) -> str | None:
    """What is wrong with the shape of a parsed manifest (valid JSON, but not what :meth:`Cache.write` writes)."""
    if not isinstance(m, dict):
        return f"a JSON {type(m).__name__}, expected a table"
    for field, kind in (("key", str), ("format", int), ("complete", bool), ("files", dict), ("datasets", dict),
                        ("artifacts", list)):
        if not isinstance(m.get(field), kind) or (kind is int and isinstance(m.get(field), bool)):
            return f"{field!r} missing or not a {kind.__name__}"
    for rel, info in m["files"].items():
        if (not isinstance(info, dict) or not isinstance(info.get("size"), int) or isinstance(info.get("size"), bool)
                or not isinstance(info.get("sha256"), str)):
            return f"files[{shorten(repr(rel), 40)}] is not {{size, sha256}}"
    listed = set(m["files"])
    for rel in [*m["datasets"].values(), *m["artifacts"]]:
        if not isinstance(rel, str) or rel not in listed:
            return f"{shorten(repr(rel), 40)} is not among its checksummed files"
    return None


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _write_text_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:6]}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
