"""What a batch returns: :class:`BatchResult` (bounded per-run outputs) and :class:`BatchTraces`
(decimated traces, only when asked)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from . import _kernels as kr

__all__ = ["BatchResult", "BatchTraces", "STOP_REASONS"]

STOP_REASONS = {
    kr.STOP_NONE: "completed",
    kr.STOP_FUNNEL: "the error left the funnel (|e| >= rho at a sample; the barrier law stops)",
    kr.STOP_TORQUE: "non-finite torque from the controller",
    kr.STOP_STATE: "non-finite plant state (or a numerical failure of the plant)",
    kr.STOP_INITIAL: "initial error outside the funnel (|e(0)| >= rho(0)); refused",
}


# ------------------------------------------------------------------------------------------------
# results
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BatchTraces:
    """Every ``every``-th sample of the traced runs ``runs`` (R,), J = K_max // every + 1 slots,
    NaN where a run has no such sample. t: (R, J) [s]. States at t_j: q (R, J, 2) [rad], dq
    [rad/s], z [rad], and the reference q_des [rad], dq_des [rad/s], ddq_des [rad/s^2]. Values
    held on [t_j, t_j + T) (steps j * every < K): u [N m], tau_dist [N m], s (the law's surface: s,
    S, or z2 of logblf), F_hat [rad/s^2], W_norm [1], sigma_hat, aux (BSMC and logblf: V; known
    model: ds_target), rho [rad] (the funnel of eq. 8 at t_j), each (R, J, 2)."""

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
    s: np.ndarray
    F_hat: np.ndarray
    W_norm: np.ndarray
    sigma_hat: np.ndarray
    aux: np.ndarray
    rho: np.ndarray

    @property
    def nbytes(self) -> int:
        return sum(getattr(self, f).nbytes for f in ("t", *kr.TRACE_STATE, *kr.TRACE_STEP))


@dataclass(frozen=True)
class BatchResult:
    """Per run (N runs): completed (N,) bool; stop_step (N,) int (steps done: the run's samples are
    0..stop_step); stop_code (N,) int (:data:`STOP_REASONS`); stop_time (N,) [s]; steps (N,) planned
    K; refined_steps (N,) substeps the plant refined. metrics: name -> (N, 2) per joint: max_abs_xi
    [1], violation_fraction [1], first_violation_time [s] (NaN: none), rms_error [rad] (over
    rms_window), max_abs_xi_window [1] (max |xi| over rms_window), max_abs_u [N m],
    total_variation_u [N m], hf_rms_u [N m] (RMS of u about its centred moving average over
    hf_window), du_fraction [1] (share of steps with |u_k - u_k-1| > du_threshold), final_W_norm
    [1], final_sigma_hat [rad/s^2 or as the law's sigma^] (NaN: the law has none). engine: "numba"
    or "python"; wall_time [s]; threads used; traces: :class:`BatchTraces` or None; params: the
    resolved per-run parameters (name -> (N,) or (N, 2), :func:`resolve_params`)."""

    law: str
    variant: str | None
    engine: str
    completed: np.ndarray
    stop_step: np.ndarray
    stop_code: np.ndarray
    stop_time: np.ndarray
    steps: np.ndarray
    refined_steps: np.ndarray
    metrics: dict
    wall_time: float
    threads: int
    traces: BatchTraces | None = None
    params: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        return len(self.completed)

    def record_arrays(self, i: int) -> dict:
        """The arrays of a :class:`~toolkit.record.RunRecord` of run i, traced with ``traces=1``:
        t (K+1,) [s]; q, dq, z, q_des, dq_des, ddq_des (K+1, 2); u, tau_dist (K, 2) [N m]; signals
        {name: (K, 2)} for the law's declared signals (``LAWS[law].signals``: e, xi, s or z2, rho,
        F_hat, W_norm, sigma_hat, ds_target, V). K: the run's stop step."""
        tr = self.traces
        if tr is None or tr.every != 1 or i not in set(tr.runs.tolist()):
            raise InputError(f"run {i} was not traced with traces=1 (pass traces=1, trace_runs=[{i}])")
        j = int(np.flatnonzero(tr.runs == i)[0])
        K = int(self.stop_step[i])
        t = tr.t[j, : K + 1]
        rho = tr.rho[j, :K]
        q = tr.q[j, : K + 1]
        q_des = tr.q_des[j, : K + 1]
        e = q[:K] - q_des[:K]
        from ..controllers import LAWS

        law = self.law
        avail = {"e": e, "xi": e / rho, "rho": rho, "s": tr.s[j, :K], "z2": tr.s[j, :K]}
        avail["V" if law in ("bsmc", "logblf") else "ds_target"] = tr.aux[j, :K]
        if not (law == "logblf" and self.variant == "exact"):
            avail |= {"F_hat": tr.F_hat[j, :K], "W_norm": tr.W_norm[j, :K], "sigma_hat": tr.sigma_hat[j, :K]}
        sig = {name: avail[name] for name in LAWS[law].signals if name in avail}
        return {
            "t": t,
            "q": q,
            "dq": tr.dq[j, : K + 1],
            "z": tr.z[j, : K + 1],
            "q_des": q_des,
            "dq_des": tr.dq_des[j, : K + 1],
            "ddq_des": tr.ddq_des[j, : K + 1],
            "u": tr.u[j, :K],
            "tau_dist": tr.tau_dist[j, :K],
            "signals": sig,
        }

    def stop_reason(self, i: int) -> str:
        return STOP_REASONS[int(self.stop_code[i])]
