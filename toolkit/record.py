"""The run record: one ``.npz`` file per simulation, read by every later analysis and replay.

Arrays (SI units, joints in model order, K control steps):

    t (K+1,) [s]; q, dq, z, q_des, dq_des, ddq_des (K+1, n) [rad, rad/s, rad, rad, rad/s, rad/s^2]
    u, tau_dist (K, n) [N m]: torques held on [t_k, t_k+1)
    sig__<name>: the controller's internal signals, first dimension K or K+1
    meta: JSON string (schema version, controller and parameters with provenance, friction and
          plant parameters, URDF SHA-256, integrator settings, toolkit version, completeness)

Saving is atomic (:func:`toolkit.io.atomic_write`); loading (:func:`load_record`) checks the meta
against the JSON Schema ``toolkit/schemas/run_record.schema.json`` and every array's header
against the meta before reading any data, so a hostile file is refused in bounded time and memory.
"""

from __future__ import annotations

import json
import os
import stat
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ToolkitError
from .io import atomic_write

__all__ = [
    "MAX_META_BYTES",
    "MAX_META_DEPTH",
    "MAX_RECORD_BYTES",
    "MAX_RECORD_STEPS",
    "SCHEMA_VERSION",
    "RecordError",
    "RunRecord",
    "load_record",
]

SCHEMA_VERSION = 1
MAX_META_BYTES = 4 * 2**20  # choice: 4 MiB of meta JSON (a paper run's meta is ~10 kB)
MAX_META_DEPTH = 64  # choice: nesting depth of the meta JSON (a run's meta has ~5)
MAX_RECORD_STEPS = 50_000_000  # choice: as toolkit.simulate.MAX_STEPS (the longest run it makes)
MAX_RECORD_BYTES = 2**32  # choice: 4 GiB of arrays in memory (a 10 s run at 1 kHz: ~2 MB)
STATE_KEYS = ("q", "dq", "z", "q_des", "dq_des", "ddq_des")
INPUT_KEYS = ("u", "tau_dist")
SIGNAL_PREFIX = "sig__"


class RecordError(ToolkitError):
    """A run record is missing, unreadable, truncated, or does not match the schema."""


@dataclass
class RunRecord:
    """One simulation. Shapes as in the module docstring; signals: {name: array}."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    z: np.ndarray
    q_des: np.ndarray
    dq_des: np.ndarray
    ddq_des: np.ndarray
    u: np.ndarray
    tau_dist: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    @property
    def steps(self) -> int:
        return len(self.u)

    @property
    def complete(self) -> bool:
        return bool(self.meta.get("complete", False))

    def validate(self, where: str = "record") -> RunRecord:
        if self.meta.get("schema_version") != SCHEMA_VERSION:
            raise RecordError(f"{where}: schema version {self.meta.get('schema_version')!r}, expected {SCHEMA_VERSION}")
        t = np.asarray(self.t)
        if t.ndim != 1 or len(t) < 1:
            raise RecordError(f"{where}: 't' must be a non-empty 1-D array, got shape {t.shape}")
        K1 = len(t)
        n = np.shape(self.q)[1] if np.ndim(self.q) == 2 else -1
        if n < 1:
            raise RecordError(f"{where}: 'q' must have shape (K+1, n), got {np.shape(self.q)}")
        for key in STATE_KEYS:
            if np.shape(getattr(self, key)) != (K1, n):
                raise RecordError(f"{where}: '{key}' has shape {np.shape(getattr(self, key))}, expected {(K1, n)}")
        for key in INPUT_KEYS:
            if np.shape(getattr(self, key)) != (K1 - 1, n):
                raise RecordError(f"{where}: '{key}' has shape {np.shape(getattr(self, key))}, expected {(K1 - 1, n)}")
        for name, a in self.signals.items():
            if np.ndim(a) < 1 or len(a) not in (K1, K1 - 1):
                raise RecordError(f"{where}: signal '{name}' has first dimension {np.shape(a)[:1]}, expected K or K+1")
        if np.any(np.diff(t) <= 0):
            raise RecordError(f"{where}: 't' is not strictly increasing")
        return self

    def save(self, path: str | os.PathLike) -> Path:
        """Write atomically to ``path`` (.npz); returns the path."""
        self.validate()
        arrays = {k: np.asarray(getattr(self, k)) for k in ("t", *STATE_KEYS, *INPUT_KEYS)}
        arrays.update({SIGNAL_PREFIX + k: np.asarray(v) for k, v in self.signals.items()})
        arrays["meta"] = np.array(json.dumps(self.meta, allow_nan=False, default=_json_default))

        def writer(tmp):
            with open(tmp, "wb") as f:
                np.savez_compressed(f, **arrays)

        return atomic_write(path, writer)


def _json_default(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def _schema_validator():
    global _VALIDATOR
    if _VALIDATOR is None:
        import jsonschema

        schema = json.loads((Path(__file__).parent / "schemas" / "run_record.schema.json").read_text(encoding="utf-8"))
        _VALIDATOR = jsonschema.Draft202012Validator(schema)
    return _VALIDATOR


_VALIDATOR = None


def _parse_meta(text: str, where: str) -> dict:
    from .errors import InputError
    from .inputs import load_json

    try:  # the input layer: depth, integer range, finite numbers, duplicate keys (toolkit.inputs)
        meta = load_json(text, "'meta'", max_depth=MAX_META_DEPTH, max_bytes=MAX_META_BYTES)
    except InputError as exc:
        raise RecordError(f"{where}: {_one_line(exc)}") from None
    if not isinstance(meta, dict):
        raise RecordError(f"{where}: 'meta' is not a JSON object")
    v = meta.get("schema_version")
    if type(v) is not int or v != SCHEMA_VERSION:  # type(): True == 1 in Python
        raise RecordError(f"{where}: schema version {v!r}, expected {SCHEMA_VERSION}")
    errors = sorted(_schema_validator().iter_errors(meta), key=lambda e: (list(e.absolute_path), e.message))
    if errors:
        e = errors[0]
        at = "/".join(str(x) for x in e.absolute_path) or "(top level)"
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise RecordError(f"{where}: 'meta' does not match the run record schema at {at}: {_one_line(e.message)}{more}")
    return meta


def _one_line(x, limit: int = 200) -> str:
    s = " ".join(str(x).split())
    return s if len(s) <= limit else s[:limit] + "..."


def _member_header(zf: zipfile.ZipFile, info: zipfile.ZipInfo, where: str):
    """(shape, dtype, data offset) of an .npy member, read from its first bytes only."""
    key = info.filename[:-4]
    with zf.open(info) as f:
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
        elif version == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            raise RecordError(f"{where}: member '{key}' has .npy format version {version}, expected 1.0 or 2.0")
        offset = f.tell()
    if dtype.hasobject:
        raise RecordError(f"{where}: member '{key}' holds Python objects; refused")
    return shape, fortran, dtype, offset


def _read_member(zf, info, shape, fortran, dtype, offset, where) -> np.ndarray:
    key = info.filename[:-4]
    nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    with zf.open(info) as f:
        f.read(offset)
        data = f.read(nbytes)
        if len(data) != nbytes or f.read(1):  # the last read also makes zipfile check the CRC
            raise RecordError(f"{where}: member '{key}' is truncated or longer than its header says")
    a = np.frombuffer(data, dtype=dtype)
    return a.reshape(shape, order="F" if fortran else "C")


def load_record(path: str | os.PathLike) -> RunRecord:
    """Load and validate a run record; raises :class:`RecordError` (one line) saying what is wrong.

    Nothing is inflated before it is checked: the meta (at most :data:`MAX_META_BYTES`, nesting at
    most :data:`MAX_META_DEPTH`) is read first and validated against the JSON Schema
    ``toolkit/schemas/run_record.schema.json``; then each array member's .npy header (dtype,
    shape) and the zip's declared size are checked against the meta's step count, the joint count
    and :data:`MAX_RECORD_BYTES`, before its data is read. Duplicate members, non-finite times or
    states, and a record that says complete but does not span its duration are refused.
    """
    path = Path(path)
    where = str(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise RecordError(f"run record not found: {path}") from None
    except OSError as exc:
        raise RecordError(f"{where}: cannot read the run record: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise RecordError(f"{where}: not a run record (not a regular file)")
    try:
        with open(path, "rb") as f:
            magic = f.read(4)
    except OSError as exc:
        raise RecordError(f"{where}: cannot read the run record: {exc.strerror}") from None
    if magic != b"PK\x03\x04":
        raise RecordError(f"{path}: not a run record (not an .npz archive)")
    try:
        with zipfile.ZipFile(path) as zf:
            return _load_zip(zf, where)
    except RecordError:
        raise
    except (zipfile.BadZipFile, zlib.error, ValueError, OSError, EOFError, KeyError, NotImplementedError) as exc:
        msg = _one_line(exc.strerror if isinstance(exc, OSError) and exc.strerror else exc)
        raise RecordError(f"{where}: not a readable run record (corrupt or truncated .npz: {msg})") from None


def _load_zip(zf: zipfile.ZipFile, where: str) -> RunRecord:
    infos = zf.infolist()
    names = [i.filename for i in infos]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise RecordError(f"{where}: duplicate members {dup}; refused (which one is meant is ambiguous)")
    members = {i.filename[:-4]: i for i in infos if i.filename.endswith(".npy")}
    if "meta" not in members:
        raise RecordError(f"{where}: no 'meta' entry; not a run record")
    mi = members["meta"]
    if mi.file_size > MAX_META_BYTES + 1024:
        raise RecordError(f"{where}: 'meta' is {mi.file_size} bytes, more than the limit of {MAX_META_BYTES}")
    shape, fortran, dtype, offset = _member_header(zf, mi, where)
    if shape != () or dtype.kind not in "US" or dtype.itemsize > 4 * MAX_META_BYTES:
        raise RecordError(f"{where}: 'meta' must be one string of at most {MAX_META_BYTES} bytes, got {dtype} {shape}")
    text = str(_read_member(zf, mi, shape, fortran, dtype, offset, where)[()])
    if len(text) > MAX_META_BYTES:
        raise RecordError(f"{where}: 'meta' is {len(text)} characters, more than the limit of {MAX_META_BYTES}")
    meta = _parse_meta(text, where)

    K = meta["steps"]
    if K > MAX_RECORD_STEPS:
        raise RecordError(f"{where}: {K} steps, more than the limit of {MAX_RECORD_STEPS} per record")
    n0 = meta.get("initial_state", {}).get("q")
    missing = [k for k in ("t", *STATE_KEYS, *INPUT_KEYS) if k not in members]
    if missing:
        raise RecordError(f"{where}: missing arrays {missing}")
    headers, total = {}, 0
    for key, info in members.items():
        if key == "meta" or not (key in ("t", *STATE_KEYS, *INPUT_KEYS) or key.startswith(SIGNAL_PREFIX)):
            continue  # unknown members are never read
        shape, fortran, dtype, offset = _member_header(zf, info, where)
        headers[key] = (info, shape, fortran, dtype, offset)
    n = headers["q"][1][1] if len(headers["q"][1]) == 2 else -1
    if n < 1:
        raise RecordError(f"{where}: 'q' must have shape (K+1, n), got {headers['q'][1]}")
    if n0 is not None and len(n0) != n:
        raise RecordError(f"{where}: 'q' has {n} joints, the meta's initial state {len(n0)}")
    expect = {"t": (K + 1,), **{k: (K + 1, n) for k in STATE_KEYS}, **{k: (K, n) for k in INPUT_KEYS}}
    for key, (_info, shape, _f, dtype, _o) in headers.items():
        if key in expect:
            if shape != expect[key]:
                raise RecordError(
                    f"{where}: '{key}' has shape {shape}, expected {expect[key]} ({K} steps, {n} joints per the meta)"
                )
            if dtype.kind != "f":
                raise RecordError(f"{where}: '{key}' has dtype {dtype}, expected real floating point numbers")
        else:
            name = key[len(SIGNAL_PREFIX) :]
            if len(shape) < 1 or shape[0] not in (K, K + 1):
                raise RecordError(f"{where}: signal '{name}' has shape {shape}, expected (K or K+1, ...) with K = {K}")
            if dtype.kind not in "biuf":
                raise RecordError(f"{where}: signal '{name}' has dtype {dtype}, expected real numbers")
    for key, (info, shape, _f, dtype, offset) in headers.items():
        nbytes = int(np.prod(shape, dtype=np.float64) * dtype.itemsize)
        if info.file_size != offset + nbytes:
            raise RecordError(
                f"{where}: member '{key}' declares {info.file_size} bytes in the archive, its header {offset + nbytes}"
            )
        total += nbytes
    if total > MAX_RECORD_BYTES:
        raise RecordError(f"{where}: the arrays would take {total} bytes, more than the limit of {MAX_RECORD_BYTES}")
    data = {key: _read_member(zf, *h, where) for key, h in headers.items()}
    for key in ("t", *STATE_KEYS, *INPUT_KEYS):
        if not np.all(np.isfinite(data[key])):
            raise RecordError(f"{where}: '{key}' holds non-finite values")
    signals = {k[len(SIGNAL_PREFIX) :]: data.pop(k) for k in list(data) if k.startswith(SIGNAL_PREFIX)}
    rec = RunRecord(
        **{k: data[k].astype(float, copy=False) for k in ("t", *STATE_KEYS, *INPUT_KEYS)}, signals=signals, meta=meta
    )
    rec.validate(where)
    t = rec.t
    span = float(t[-1] - t[0])
    T = meta["sample_period"]
    if K and span > K * T * (1 + 1e-9) + 1e-12:
        raise RecordError(f"{where}: 't' spans {span:.6g} s, more than {K} steps of {T:g} s")
    if rec.complete and abs(span - meta["duration"]) > 1e-9 * max(1.0, meta["duration"]) + 1e-6 * T:
        raise RecordError(
            f"{where}: says complete but spans {span:.6g} s of its {meta['duration']:.6g} s ({K} steps of {T:g} s)"
        )
    return rec
