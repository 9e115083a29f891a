"""A study's store: a folder holding ``spec.toml`` (the spec that runs), ``study.json`` (its name,
size and identity) and ``chunks/chunk-NNNNNN.parquet``, one Parquet file per finished chunk of
runs, each written atomically (:func:`toolkit.io.atomic_write`) as its chunk finishes.

A study's **identity** is everything that decides its runs: the SHA-256 of the spec's text, the
chunk size, the toolkit's version and the SHA-256 of every file its runs read (the URDFs and the
meshes they name). A store whose identity is not the study's is refused with one line naming what
changed. Every chunk carries, in its Parquet key-value metadata (``scorbot.chunk``), the study's
identity, its chunk number, its first run and run count, and the SHA-256 of its content (every
column's name, type, nulls and values). On resume and on ``show`` every chunk is read and checked:
a chunk under another chunk's name (a copy), a chunk number past the study's, a foreign file, a
schema that is not the study's, runs that are not the ones its name says or content that fails its
checksum is refused with one line naming the file (choice: refused, not repaired; delete the file
and run the study again to have that chunk run again); a hidden file there (``.DS_Store``, the
toolkit's own temporaries) is not a chunk and is skipped, as Parquet readers skip it. So ``runs_done`` never exceeds
``runs_total``. Symbolic links at or in the store are refused, never followed, as for every
output (:mod:`toolkit.io`). A lock (``fcntl.flock`` on ``.lock``) keeps two studies from writing
one store at once.
"""

from __future__ import annotations

import dataclasses
import errno
import fcntl
import hashlib
import json
import os
import re
import stat
import time
from pathlib import Path

import numpy as np

from . import __version__
from .errors import InputError, ToolkitError
from .identity import _what_changed, study_identity

__all__ = ["StudyStore", "Totals", "read_store", "content_sha256", "STORE_VERSION"]

STORE_VERSION = 2
META_KEY = b"scorbot.chunk"
_CHUNK_RE = re.compile(r"^chunk-(\d{6,})\.parquet$")


def content_sha256(table) -> str:
    """SHA-256 (hex) of a table's content: every column's name, type, nulls and values."""
    import pyarrow as pa

    h = hashlib.sha256()
    for name, col in zip(table.column_names, table.columns, strict=True):
        arr = col.combine_chunks()
        h.update(f"{name}\0{arr.type}\0{len(arr)}\0".encode())
        h.update(np.asarray(arr.is_null().to_numpy(zero_copy_only=False), dtype=bool).tobytes())
        t = arr.type
        if pa.types.is_floating(t) or pa.types.is_integer(t):
            h.update(arr.fill_null(0).to_numpy(zero_copy_only=False).tobytes())
        elif pa.types.is_boolean(t):
            h.update(arr.fill_null(False).to_numpy(zero_copy_only=False).tobytes())
        else:
            h.update(json.dumps(arr.to_pylist(), default=str).encode("utf-8"))
    return h.hexdigest()


def schema_of(st, joints: int | None = None):
    """The Parquet schema of the study's rows (joints: the arm's joint count; None: the study's own,
    which loads its robot)."""
    import pyarrow as pa

    from .study_chunk import row_columns

    types = {"int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_(), "string": pa.string()}
    return pa.schema([(name, types[t]) for name, t in row_columns(st, joints)])


@dataclasses.dataclass
class Totals:
    """Counts of the runs in a store [runs] and their simulated time [s], per grid point too."""

    done: int = 0
    failed: int = 0
    left_funnel: int = 0
    sim_seconds: float = 0.0
    per_point: dict = dataclasses.field(default_factory=dict)  # grid point: [done, failed, left_funnel]

    def add(self, table) -> None:
        g = np.asarray(table.column("grid_point"))
        failed = np.asarray(table.column("failed"), dtype=bool)
        left = np.asarray(table.column("left_funnel"), dtype=bool)
        self.done += table.num_rows
        self.failed += int(failed.sum())
        self.left_funnel += int(left.sum())
        self.sim_seconds += float(np.sum(table.column("sim_seconds")))
        for p in np.unique(g).tolist():
            m = g == p
            c = self.per_point.setdefault(int(p), [0, 0, 0])
            c[0] += int(m.sum())
            c[1] += int(failed[m].sum())
            c[2] += int(left[m].sum())


def _refuse_link(path: Path, what: str) -> None:
    try:
        if stat.S_ISLNK(os.lstat(path).st_mode):
            raise ToolkitError(f"{path} is a symbolic link; {what} is never followed through one")
    except FileNotFoundError:
        pass
    except OSError as exc:
        raise ToolkitError(f"cannot open the study store {path}: {exc.strerror}") from None


def _read_text(f: Path) -> str:
    """The text of a store's file, read up to the input layer's limit (a larger file is refused
    without being read whole)."""
    from .inputs import MAX_TEXT_BYTES

    with open(f, "rb") as fh:
        data = fh.read(MAX_TEXT_BYTES + 1)
    if len(data) > MAX_TEXT_BYTES:
        raise ValueError(f"{f.name} is larger than {MAX_TEXT_BYTES} bytes")
    return data.decode("utf-8")


def _read_info(path: Path):
    """(info, spec text) of a store; one line if they cannot be read."""
    for name in ("study.json", "spec.toml"):
        _refuse_link(path / name, "a store's file")
    from .inputs import expect_object, load_json

    try:
        raw, text = (_read_text(path / name) for name in ("study.json", "spec.toml"))
    except (OSError, ValueError) as exc:
        raise InputError(f"{path} is not a study store ({getattr(exc, 'strerror', None) or exc})") from None
    info = expect_object(load_json(raw, f"{path / 'study.json'}"), f"{path / 'study.json'}")
    if info.get("store_version") != STORE_VERSION or not isinstance(info.get("identity"), dict):
        version = info.get("store_version")
        raise InputError(
            f"{path} is not a study store of this toolkit (store version {version!r}, expected {STORE_VERSION}); "
            "run the study into a new --out"
        )
    ident = info["identity"]
    files = ident.get("files")
    if not (
        isinstance(ident.get("id"), str)
        and isinstance(ident.get("chunk_size"), int)
        and not isinstance(ident.get("chunk_size"), bool)
        and ident["chunk_size"] >= 1
        and isinstance(files, dict)
        and all(isinstance(k, str) and isinstance(v, str) for k, v in files.items())
    ):
        raise InputError(f"{path}: study.json's identity is not one the toolkit writes (id, chunk_size, files)")
    if ident.get("spec_sha256") != hashlib.sha256(text.encode("utf-8")).hexdigest():
        raise InputError(f"{path}: spec.toml is not the spec the store was made with (its SHA-256 differs)")
    return info, text


def _chunk_files(path: Path, n_chunks: int) -> dict[int, Path]:
    """{chunk number: file} of the store's chunks folder; a hidden file is skipped, anything else
    there is refused."""
    folder = path / "chunks"
    _refuse_link(folder, "a store's chunks folder")
    try:
        names = sorted(os.listdir(folder))
    except FileNotFoundError:
        return {}
    except OSError as exc:
        raise ToolkitError(f"cannot read the study store's chunks {folder}: {exc.strerror}") from None
    out = {}
    for name in names:
        if name.startswith("."):
            # a save in progress or left by a killed process (toolkit.io deletes it), or a hidden
            # file that is not the store's (.DS_Store): never a chunk, and Parquet readers skip it too
            continue
        f = folder / name
        m = _CHUNK_RE.match(name)
        if not m:
            raise ToolkitError(f"{f} is not a chunk of this store; move it out of {folder}")
        c = int(m.group(1))
        if c >= n_chunks:
            raise ToolkitError(f"{f} is not a chunk of this study (it has chunks 0..{n_chunks - 1}); move it out")
        if c in out:
            raise ToolkitError(f"{f} and {out[c]} are both chunk {c}; move one out")
        st_ = os.lstat(f)
        if not stat.S_ISREG(st_.st_mode):
            raise ToolkitError(f"{f} is not a regular file (a symbolic link or other); a chunk must be one")
        out[c] = f
    return out


def _check_chunk(f: Path, c: int, runs: range, ident: str, schema):
    """The table of chunk file f (chunk c, holding ``runs``), or one line saying why it is refused."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    fix = "delete it to have its runs run again"
    try:
        table = pq.read_table(f)
    except (OSError, pa.ArrowException) as exc:
        raise ToolkitError(f"{f} is not a readable chunk ({' '.join(str(exc).split())[:200]}); {fix}") from None
    raw = (table.schema.metadata or {}).get(META_KEY)
    try:
        meta = json.loads(raw) if raw else None
    except ValueError:
        meta = None
    if not isinstance(meta, dict):
        raise ToolkitError(f"{f} is not a chunk written by a study (no readable {META_KEY.decode()} metadata); {fix}")
    if meta.get("study") != ident:
        raise ToolkitError(f"{f} is a chunk of another study (or of this one before a change); {fix}")
    if meta.get("chunk") != c:
        raise ToolkitError(f"{f} holds chunk {meta.get('chunk')!r}'s runs under chunk {c}'s name; {fix}")
    table = table.replace_schema_metadata(None)
    if not table.schema.equals(schema):
        raise ToolkitError(f"{f}: its columns are not the store's; {fix}")
    if content_sha256(table) != meta.get("sha256"):
        raise ToolkitError(f"{f}: its content does not match its checksum (the file was changed or corrupted); {fix}")
    got = np.asarray(table.column("run"))
    if (meta.get("first_run"), meta.get("runs")) != (runs.start, len(runs)) or not np.array_equal(
        got, np.arange(runs.start, runs.stop)
    ):
        raise ToolkitError(f"{f}: its runs are not chunk {c}'s ({runs.start}..{runs.stop - 1}); {fix}")
    return table


class StudyStore:
    """A study's store (see the module docstring). Use as a context manager: it holds the store's
    lock while open, and on entry checks every chunk there (:attr:`totals` counts them)."""

    def __init__(self, path, st, chunk_size: int, identity: dict | None = None):
        self.path = Path(path)
        self.spec = st
        self.chunk_size = int(chunk_size)
        self.identity = identity or study_identity(st, chunk_size)
        self.schema = schema_of(st)
        self.totals = Totals()
        self.done: set[int] = set()
        self._lock = None

    def __enter__(self):
        from .io import write_json, write_text

        _refuse_link(self.path, "a study store")
        try:  # a folder of the user's that is not a store is never written into
            foreign = self.path.is_dir() and not (self.path / "study.json").exists() and any(self.path.iterdir())
        except OSError as exc:
            raise ToolkitError(f"cannot open the study store {self.path}: {exc.strerror}") from None
        if foreign:
            raise ToolkitError(f"{self.path} is not empty and not a study store: use a new or empty folder for --out")
        _refuse_link(self.path / "chunks", "a store's chunks folder")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            (self.path / "chunks").mkdir(exist_ok=True)
        except OSError as exc:
            raise ToolkitError(f"cannot open the study store {self.path}: {exc.strerror} ({exc.filename})") from None
        try:
            fd = os.open(self.path / ".lock", os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666)
            self._lock = os.fdopen(fd, "a")
        except OSError as exc:
            why = "it is a symbolic link, never followed" if exc.errno == errno.ELOOP else exc.strerror
            raise ToolkitError(f"cannot open the study store {self.path} (lock {self.path / '.lock'}): {why}") from None
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise ToolkitError(
                f"the study store {self.path} is in use by another study (lock {self.path / '.lock'})"
            ) from None
        try:
            self._open(write_json, write_text)
        except BaseException:
            self.__exit__()
            raise
        return self

    def _open(self, write_json, write_text) -> None:
        st = self.spec
        if (self.path / "study.json").exists() or os.path.lexists(self.path / "study.json"):
            info, text = _read_info(self.path)
            if text != st.text or info["identity"] != self.identity:
                why = _what_changed(info["identity"], self.identity)
                raise ToolkitError(
                    f"{self.path} holds another study ('{info.get('name')}'): {why}; "
                    "use another --out, or the same spec, --runs, --set and files"
                )
        else:
            write_text(self.path / "spec.toml", st.text)
            info = {"store_version": STORE_VERSION, "name": st.name, "runs_total": st.total}
            info |= {"chunk_size": self.chunk_size, "identity": self.identity, "toolkit_version": __version__}
            info["joints"] = st.joints  # the columns per metric: what reading the store needs of its robot
            write_json(self.path / "study.json", info | {"created": time.strftime("%Y-%m-%dT%H:%M:%S%z")})
        chunks = self.chunks()
        for c, f in _chunk_files(self.path, len(chunks)).items():
            self.totals.add(_check_chunk(f, c, chunks[c], self.identity["id"], self.schema))
            self.done.add(c)

    def __exit__(self, *exc):
        if self._lock is not None:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()
            self._lock = None

    def chunks(self) -> list[range]:
        n = self.spec.total
        return [range(a, min(a + self.chunk_size, n)) for a in range(0, n, self.chunk_size)]

    def chunk_file(self, c: int) -> Path:
        return self.path / "chunks" / f"chunk-{c:06d}.parquet"

    def missing(self) -> list[int]:
        """The chunks still to run (every chunk there was checked on entry)."""
        return [c for c in range(len(self.chunks())) if c not in self.done]

    def write_chunk(self, c: int, rows: list[dict]) -> None:
        """Write chunk c atomically, with the study's schema (a metric no run of the chunk has is a
        float64 column of nulls) and its metadata (identity, chunk, runs, content checksum), and
        count it in :attr:`totals`; a signal during both is raised once both are done."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        from .io import _signals_deferred, atomic_write

        names = set(self.schema.names)
        extra = sorted({k for r in rows for k in r} - names)
        if extra:
            raise ToolkitError(f"chunk {c}: the runs gave columns the store does not have: {extra[:3]}")
        runs = self.chunks()[c]
        if [r["run"] for r in rows] != list(runs):
            raise ToolkitError(f"chunk {c}: the rows are not the chunk's runs")
        table = pa.Table.from_pylist(rows, schema=self.schema)
        meta = {"study": self.identity["id"], "chunk": c, "first_run": runs.start, "runs": len(runs),
                "sha256": content_sha256(table)}  # fmt: skip
        out = table.replace_schema_metadata({META_KEY: json.dumps(meta).encode()})
        with _signals_deferred():  # Ctrl-C/SIGTERM held until the chunk is both saved and counted
            atomic_write(self.chunk_file(c), lambda tmp: pq.write_table(out, tmp))
            self.totals.add(table)
            self.done.add(c)


def read_store(path):
    """(spec, info, table) of a study store, every chunk checked (see the module docstring) against
    the identity in its study.json; table: a pyarrow Table of every finished run, sorted by run."""
    import pyarrow as pa

    from .study import StudySpec

    path = Path(path)
    _refuse_link(path, "a study store")
    if not path.is_dir():
        raise InputError(f"{path} is not a study store (not a folder)")
    info, text = _read_info(path)
    st = StudySpec.from_toml(text, str(path / "spec.toml"), check=False)
    size = info["identity"]["chunk_size"]
    st.know_joints(int(info.get("joints", 2)))  # a store needs no robot to be read
    schema = schema_of(st)
    chunks = [range(a, min(a + size, st.total)) for a in range(0, st.total, size)]
    tables = [
        _check_chunk(f, c, chunks[c], info["identity"]["id"], schema)
        for c, f in sorted(_chunk_files(path, len(chunks)).items())
    ]
    table = pa.concat_tables(tables) if tables else schema.empty_table()
    return st, info, table
