"""The run record: one ``.npz`` file per simulation, read by every later analysis and replay.

Arrays (SI units, joints in model order, K control steps):

    t (K+1,) [s]; q, dq, z, q_des, dq_des, ddq_des (K+1, n) [rad, rad/s, rad, rad, rad/s, rad/s^2]
    u, tau_dist (K, n) [N m]: torques held on [t_k, t_k+1)
    sig__<name>: the controller's internal signals, first dimension K or K+1
    meta: JSON string (schema version, controller and parameters with provenance, friction and
          plant parameters, URDF SHA-256, integrator settings, toolkit version, completeness)

Saving is atomic (temporary file + rename); loading checks the schema and every shape.
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ToolkitError
from .io import atomic_write

__all__ = ["SCHEMA_VERSION", "RecordError", "RunRecord", "load_record"]

SCHEMA_VERSION = 1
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


def load_record(path: str | os.PathLike) -> RunRecord:
    """Load and validate a run record; raises :class:`RecordError` saying what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise RecordError(f"run record not found: {path}")
    with open(path, "rb") as f:
        magic = f.read(4)
    if magic != b"PK\x03\x04":
        raise RecordError(f"{path}: not a run record (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, ValueError, OSError, EOFError, KeyError) as exc:
        raise RecordError(f"{path}: not a readable run record (corrupt or truncated .npz: {exc})") from None
    if "meta" not in data:
        raise RecordError(f"{path}: no 'meta' entry; not a run record")
    try:
        meta = json.loads(str(data.pop("meta")))
    except json.JSONDecodeError as exc:
        raise RecordError(f"{path}: 'meta' is not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise RecordError(f"{path}: 'meta' is not a JSON object")
    missing = [k for k in ("t", *STATE_KEYS, *INPUT_KEYS) if k not in data]
    if missing:
        raise RecordError(f"{path}: missing arrays {missing}")
    signals = {k[len(SIGNAL_PREFIX) :]: data.pop(k) for k in list(data) if k.startswith(SIGNAL_PREFIX)}
    rec = RunRecord(**{k: data[k] for k in ("t", *STATE_KEYS, *INPUT_KEYS)}, signals=signals, meta=meta)
    return rec.validate(str(path))
