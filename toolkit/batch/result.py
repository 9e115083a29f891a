"""What a batch returns: :class:`BatchResult` (bounded per-run outputs) and :class:`BatchTraces`
(decimated traces, only when asked); the stop reasons in words (:func:`stop_text`), one
enumeration for both engines (toolkit/physics.py)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import physics as ph
from ..errors import InputError

__all__ = ["BatchResult", "BatchTraces", "STOP_REASONS", "stop_text"]

STOP_REASONS = {
    ph.STOP_NONE: "completed",
    ph.STOP_FUNNEL: "left the funnel",
    ph.STOP_TORQUE: "non-finite torque",
    ph.STOP_STATE: "non-finite plant state",
    ph.STOP_INITIAL: "start outside the funnel",
    ph.STOP_INTERRUPTED: "interrupted",
}
"""code -> the reason's name (the store's ``stop_reason`` column)."""


def stop_text(code: int, t: float, joint: int = -1, value: float = float("nan")) -> str | None:
    """The stop in words with the numbers that triggered it (None: the run completed). t: the
    sample where it stopped [s]; joint (0-based) and value: the joint and its |e| / rho [1]."""
    j = joint + 1
    if code == ph.STOP_NONE:
        return None
    if code == ph.STOP_FUNNEL:
        return f"the error left the funnel: |e_{j}| / rho_{j} = {value:.6g} >= 1 at t = {t:.6g} s"
    if code == ph.STOP_INITIAL:
        return f"the start is outside the funnel: |e_{j}(0)| / rho_{j}(0) = {value:.6g} >= 1"
    if code == ph.STOP_TORQUE:
        return f"non-finite torque from the controller at t = {t:.6g} s"
    if code == ph.STOP_STATE:
        return f"non-finite plant state after the step at t = {t:.6g} s"
    if code == ph.STOP_INTERRUPTED:
        return f"interrupted at t = {t:.6g} s"
    raise ValueError(f"unknown stop code {code}")


@dataclass(frozen=True)
class BatchTraces:
    """Every ``every``-th sample of the traced runs ``runs`` (R,), J = K_max // every + 1 slots,
    NaN where a run has no such sample. t: (R, J) [s]. States at t_j (R, J, n): q [rad], dq
    [rad/s], z [rad], the reference q_des [rad], dq_des [rad/s], ddq_des [rad/s^2]. Held on
    [t_j, t_j + T): u, tau_dist [N m], rho [rad] (eq. 8 at t_j), and the law's signals
    {name: (R, J, n)} (units: ``Law.signal_units``)."""

    every: int
    runs: np.ndarray
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    z: np.ndarray
    q_des: np.ndarray
    dq_des: np.ndarray
    ddq_des: np.ndarray
    u: np.ndarray
    tau_dist: np.ndarray
    rho: np.ndarray
    signals: dict = field(default_factory=dict)

    @property
    def nbytes(self) -> int:
        names = ("t", "q", "dq", "z", "q_des", "dq_des", "ddq_des", "u", "tau_dist", "rho")
        return sum(getattr(self, f).nbytes for f in names) + sum(a.nbytes for a in self.signals.values())


@dataclass(frozen=True)
class BatchResult:
    """Per run (N runs): completed (N,) bool; stop_step (N,) int (steps done: the run's samples are
    0..stop_step); stop_code (N,) int (:data:`STOP_REASONS`); stop_time (N,) [s]; stop_joint (N,)
    (0-based, -1: none) and stop_value (N,) [1] (|e| / rho that stopped it); steps (N,) planned K;
    refined_steps (N,) substeps the plant refined. metrics: name -> (N, n) per joint, the
    metrics of :mod:`toolkit.metric_defs` (NaN: undefined, e.g. no violation). engine: "numba"
    or "pinocchio"; wall_time [s]; threads used; traces: :class:`BatchTraces` or None; params:
    the resolved per-run parameters."""

    law: str
    variant: str | None
    engine: str
    completed: np.ndarray
    stop_step: np.ndarray
    stop_code: np.ndarray
    stop_time: np.ndarray
    stop_joint: np.ndarray
    stop_value: np.ndarray
    steps: np.ndarray
    refined_steps: np.ndarray
    metrics: dict
    wall_time: float
    threads: int
    traces: BatchTraces | None = None
    params: dict = field(default_factory=dict, repr=False)
    signals: tuple = ()

    @property
    def n(self) -> int:
        return len(self.completed)

    def record_arrays(self, i: int, signals: tuple | None = None) -> dict:
        """The arrays of a :class:`~toolkit.record.RunRecord` of run i, traced with ``traces=1``:
        t (K+1,) [s]; q, dq, z, q_des, dq_des, ddq_des (K+1, n); u, tau_dist (K, n) [N m]; signals
        {name: (K, n)} for the law's signals (or those named). K: the run's stop step."""
        tr = self.traces
        if tr is None or tr.every != 1 or i not in set(tr.runs.tolist()):
            raise InputError(f"run {i} was not traced with traces=1 (pass traces=1, trace_runs=[{i}])")
        j = int(np.flatnonzero(tr.runs == i)[0])
        K = int(self.stop_step[i])
        names = self.signals if signals is None else signals
        return {
            "t": tr.t[j, : K + 1],
            **{nm: getattr(tr, nm)[j, : K + 1] for nm in ("q", "dq", "z", "q_des", "dq_des", "ddq_des")},
            "u": tr.u[j, :K],
            "tau_dist": tr.tau_dist[j, :K],
            "signals": {nm: tr.signals[nm][j, :K] for nm in names},
        }

    def stop_reason(self, i: int) -> str:
        """The reason's name (:data:`STOP_REASONS`)."""
        return STOP_REASONS[int(self.stop_code[i])]

    def stop_words(self, i: int) -> str | None:
        """The stop of run i in words with its numbers (None: completed)."""
        return stop_text(
            int(self.stop_code[i]), float(self.stop_time[i]), int(self.stop_joint[i]), float(self.stop_value[i])
        )
