"""How large the coupling term R_i is (eq. 3), where it comes from, and the bounds of eqs. 4-5.

All functions take a dynamics *source* (see :mod:`toolkit.decentralized`) and return result
objects; SI units throughout. References are q_d = A sin(2 pi f t) on both joints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .decentralized import PARTS, Split, decentralize
from .errors import InputError
from .friction import LuGre
from .params import Param

__all__ = [
    "PAPER_AMPLITUDE",
    "PAPER_FREQUENCY",
    "CouplingReport",
    "SweepResult",
    "sine_trajectory",
    "coupling_on_reference",
    "coupling_sweep",
    "nominal_sweep",
    "inertia_bounds",
    "fu_bound",
]

PAPER_AMPLITUDE = Param(0.1, "rad", "paper: Section 4, q_d = 0.1 sin(2.5132 t)")
PAPER_FREQUENCY = Param(2.5132 / (2 * np.pi), "Hz", "paper: Section 4, omega = 2.5132 rad/s (0.4 Hz)")
KEYS = ("tau", "R", *PARTS)


def _check_positive(name, x):
    if not (np.isfinite(x) and x > 0):
        raise InputError(f"{name} must be a positive finite number, got {x}")


def sine_trajectory(amplitude: float, frequency: float, duration: float = 10.0, rate: float = 1000.0):
    """(t (K,), q, dq, ddq (K, 2)): q_d = A sin(2 pi f t) on both joints, sampled at ``rate`` [Hz]
    over [0, duration] [s]; A [rad], f [Hz]."""
    for name, x in (("amplitude", amplitude), ("frequency", frequency), ("duration", duration), ("rate", rate)):
        _check_positive(name, x)
    t = np.arange(int(round(duration * rate)) + 1) / rate
    w = 2 * np.pi * frequency
    s, c = np.sin(w * t), np.cos(w * t)
    q = np.repeat((amplitude * s)[:, None], 2, axis=1)
    dq = np.repeat((amplitude * w * c)[:, None], 2, axis=1)
    ddq = np.repeat((-amplitude * w * w * s)[:, None], 2, axis=1)
    return t, q, dq, ddq


@dataclass(frozen=True)
class CouplingReport:
    """One reference. peak, rms: {key: (2,)} for key in tau, R, inertial, mismatch, velocity,
    gravity [N m]; peak_ratio: peak |R_i| / peak |tau_i| (2,); t (K,) [s] and split: the split
    result along the reference (for figures)."""

    amplitude: float
    frequency: float
    duration: float
    rate: float
    split: Split
    peak: dict
    rms: dict
    peak_ratio: np.ndarray
    t: np.ndarray
    result: object

    def as_dict(self, joint_names=("joint 1", "joint 2")) -> dict:
        return {
            "reference": {
                "amplitude": self.amplitude,
                "frequency": self.frequency,
                "duration": self.duration,
                "rate": self.rate,
                "units": {"amplitude": "rad", "frequency": "Hz", "duration": "s", "rate": "Hz"},
            },
            "nominal": list(self.split.nominal),
            "coriolis": self.split.coriolis,
            "split": self.split.kind,
            "units": {"peak": "N m", "rms": "N m", "peak_ratio_R_tau": "1"},
            "joints": [
                {
                    "name": joint_names[i],
                    "peak": {k: float(self.peak[k][i]) for k in KEYS},
                    "rms": {k: float(self.rms[k][i]) for k in KEYS},
                    "peak_ratio_R_tau": float(self.peak_ratio[i]),
                }
                for i in range(2)
            ],
        }


def _series(res) -> dict:
    return {"tau": res.tau, "R": res.R, **res.parts}


def coupling_on_reference(
    source,
    split: Split,
    amplitude: float = float(PAPER_AMPLITUDE),
    frequency: float = float(PAPER_FREQUENCY),
    duration: float = 10.0,
    rate: float = 1000.0,
) -> CouplingReport:
    """R_i and its parts along q_d = A sin(2 pi f t), torques by inverse dynamics (rigid body,
    no friction)."""
    t, q, dq, ddq = sine_trajectory(amplitude, frequency, duration, rate)
    res = decentralize(source, split, q, dq, ddq)
    s = _series(res)
    peak = {k: np.abs(v).max(axis=0) for k, v in s.items()}
    rms = {k: np.sqrt(np.mean(v**2, axis=0)) for k, v in s.items()}
    return CouplingReport(amplitude, frequency, duration, rate, split, peak, rms, peak["R"] / peak["tau"], t, res)


@dataclass(frozen=True)
class SweepResult:
    """amplitudes (nA,) [rad], frequencies (nf,) [Hz]; peak: {key: (nA, nf, 2)} [N m];
    ratio: peak |R| / peak |tau| (nA, nf, 2); dominant: index into PARTS of the part with the
    largest peak (nA, nf, 2); within_limits: (nA,) whether q_d stays inside the joint limits."""

    amplitudes: np.ndarray
    frequencies: np.ndarray
    peak: dict
    ratio: np.ndarray
    dominant: np.ndarray
    within_limits: np.ndarray
    split: Split
    duration: float
    rate: float

    def as_dict(self) -> dict:
        return {
            "amplitudes": self.amplitudes.tolist(),
            "frequencies": self.frequencies.tolist(),
            "duration": self.duration,
            "rate": self.rate,
            "split": self.split.as_dict(),
            "parts": list(PARTS),
            "units": {"amplitudes": "rad", "frequencies": "Hz", "peak": "N m", "ratio": "1"},
            "ratio_R_tau": [self.ratio[..., i].tolist() for i in range(2)],
            "dominant_part": [[[PARTS[k] for k in row] for row in self.dominant[..., i]] for i in range(2)],
            "peak": {k: [v[..., i].tolist() for i in range(2)] for k, v in self.peak.items()},
            "within_joint_limits": self.within_limits.tolist(),
        }


def coupling_sweep(
    source,
    split: Split,
    amplitudes,
    frequencies,
    duration: float = 10.0,
    rate: float = 1000.0,
    lower=None,
    upper=None,
    progress=None,
) -> SweepResult:
    """Peak |R_i| / peak |tau_i| and the dominant part over a grid of references (both joints
    q_d = A sin(2 pi f t)); computed one amplitude row at a time (nf trajectories batched)."""
    A = np.asarray(amplitudes, dtype=float)
    f = np.asarray(frequencies, dtype=float)
    for name, x in (("amplitudes", A), ("frequencies", f)):
        if x.ndim != 1 or x.size == 0 or not np.all(np.isfinite(x)) or np.any(x <= 0):
            raise InputError(f"{name} must be a non-empty list of positive finite numbers")
    t = np.arange(int(round(duration * rate)) + 1) / rate
    K = len(t)
    peak = {k: np.empty((len(A), len(f), 2)) for k in KEYS}
    w = 2 * np.pi * f
    s, c = np.sin(np.outer(w, t)), np.cos(np.outer(w, t))  # (nf, K)
    for a_i, amp in enumerate(A):
        q1 = (amp * s).reshape(-1)
        dq1 = (amp * w[:, None] * c).reshape(-1)
        ddq1 = (-amp * (w**2)[:, None] * s).reshape(-1)
        res = decentralize(source, split, np.stack([q1, q1], 1), np.stack([dq1, dq1], 1), np.stack([ddq1, ddq1], 1))
        for k, v in _series(res).items():
            peak[k][a_i] = np.abs(v.reshape(len(f), K, 2)).max(axis=1)
        if progress is not None:
            progress(a_i + 1, len(A))
    ratio = peak["R"] / peak["tau"]
    dominant = np.argmax(np.stack([peak[p] for p in PARTS], axis=-1), axis=-1)
    lo = -np.inf if lower is None else np.asarray(lower, dtype=float)
    hi = np.inf if upper is None else np.asarray(upper, dtype=float)
    if lower is not None and upper is not None:  # a joint with no range given (lower = upper) is not limited
        none = ~(hi > lo)
        lo, hi = np.where(none, -np.inf, lo), np.where(none, np.inf, hi)
    within = np.array([bool(np.all(-a >= lo) and np.all(a <= hi)) for a in A])
    return SweepResult(A, f, peak, ratio, dominant, within, split, duration, rate)


def nominal_sweep(
    source,
    base: Split,
    grid1,
    grid2,
    amplitude=float(PAPER_AMPLITUDE),
    frequency=float(PAPER_FREQUENCY),
    duration=10.0,
    rate=1000.0,
) -> dict:
    """Peak |R_i| [N m] and peak |R_i| / peak |tau_i| on one reference for each nominal
    configuration q̄ = (g1, g2) of a grid; returns {"grid1", "grid2", "peak_R" (n1, n2, 2),
    "ratio" (n1, n2, 2)}."""
    t, q, dq, ddq = sine_trajectory(amplitude, frequency, duration, rate)
    peak_R = np.empty((len(grid1), len(grid2), 2))
    ratio = np.empty_like(peak_R)
    for a, g1 in enumerate(grid1):
        for b, g2 in enumerate(grid2):
            sp = Split(base.kind, (float(g1), float(g2)), base.coriolis, base.M_nominal)
            res = decentralize(source, sp, q, dq, ddq)
            peak_R[a, b] = np.abs(res.R).max(axis=0)
            ratio[a, b] = peak_R[a, b] / np.abs(res.tau).max(axis=0)
    return {"grid1": np.asarray(grid1), "grid2": np.asarray(grid2), "peak_R": peak_R, "ratio": ratio}


def inertia_bounds(source, split: Split, lower, upper, n: int = 201) -> dict:
    """lambda_l, lambda_h of eq. 4 [kg m^2]: min and max over the joint range of M_ii(q) (what
    bounds M_i for any split) and of the split's M_i(q_i)."""
    g1, g2 = np.linspace(lower[0], upper[0], n), np.linspace(lower[1], upper[1], n)
    Q = np.stack(np.meshgrid(g1, g2, indexing="ij"), axis=-1).reshape(-1, 2)
    Mdiag = np.diagonal(source.mass_matrix(Q), axis1=1, axis2=2)
    res = decentralize(source, split, Q, np.zeros_like(Q), np.zeros_like(Q))
    return {
        "M_ii_over_joint_range": {"lambda_l": Mdiag.min(axis=0).tolist(), "lambda_h": Mdiag.max(axis=0).tolist()},
        "M_i_of_split": {"lambda_l": res.M_local.min(axis=0).tolist(), "lambda_h": res.M_local.max(axis=0).tolist()},
        "joint_range": {"lower": list(map(float, lower)), "upper": list(map(float, upper))},
        "units": "kg m^2",
    }


def fu_bound(source, split: Split, envelope: dict, friction: LuGre | None = None, n_q: int = 41) -> dict:
    """A bound rho_ui on |F_ui| of eq. 5, F_ui = -M_i^-1 [C_i q_i' + G_i + R_i + F_fi + F_di],
    as the max over a grid of the operating envelope: q in [q_lo, q_hi] (n_q points per joint),
    every joint rate in {-V, 0, V} and acceleration in {-A, 0, A} (the terms are at most quadratic
    in the rates, so the extremes over the rate box lie at these points or the grid resolves them).
    Friction bound (if given): |F_f| <= Fs + sigma1 |v| (1 + Fs/Fc) + sigma2 |v|, F_d = 0.
    envelope: {"q_lo": (2,), "q_hi": (2,), "V": rad/s, "A": rad/s^2}."""
    g1 = np.linspace(envelope["q_lo"][0], envelope["q_hi"][0], n_q)
    g2 = np.linspace(envelope["q_lo"][1], envelope["q_hi"][1], n_q)
    Q = np.stack(np.meshgrid(g1, g2, indexing="ij"), axis=-1).reshape(-1, 2)
    V, Acc = float(envelope["V"]), float(envelope["A"])
    levels = [-1.0, 0.0, 1.0]
    rates = np.array([(a, b, c, d) for a in levels for b in levels for c in levels for d in levels])
    best = np.zeros(2)
    for v1, v2, a1, a2 in rates:
        dq = np.tile([v1 * V, v2 * V], (len(Q), 1))
        ddq = np.tile([a1 * Acc, a2 * Acc], (len(Q), 1))
        res = decentralize(source, split, Q, dq, ddq)
        unmodelled = res.C_local * dq + res.G_local + res.R
        best = np.maximum(best, np.abs(unmodelled / res.M_local).max(axis=0))
    fric = np.zeros(2)
    if friction is not None:
        fric = friction.Fs + friction.s1 * V * (1 + friction.Fs / friction.Fc) + friction.s2 * V
        Ml = decentralize(source, split, Q, np.zeros_like(Q), np.zeros_like(Q)).M_local.min(axis=0)
        fric = fric / Ml
    return {
        "rho_u": (best + fric).tolist(),
        "rigid_body_part": best.tolist(),
        "friction_part": fric.tolist(),
        "envelope": {k: (list(map(float, v)) if np.ndim(v) else float(v)) for k, v in envelope.items()},
        "units": {"rho_u": "rad/s^2", "q_lo": "rad", "q_hi": "rad", "V": "rad/s", "A": "rad/s^2"},
        "disturbance": "F_d = 0",
    }


def check_nominal(robot, nominal) -> tuple[float, float]:
    """The nominal configuration q̄ [rad] as a tuple, refused unless finite and inside the joint limits."""
    nom = np.asarray(nominal, dtype=float)
    if nom.shape != (2,) or not np.all(np.isfinite(nom)):
        raise InputError(f"nominal configuration must be 2 finite angles [rad], got {list(np.atleast_1d(nom))}")
    lo, hi = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
    ranged = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)  # a joint with no range given is not limited
    if np.any(ranged & ((nom < lo) | (nom > hi))):
        raise InputError(
            f"nominal configuration {nom.tolist()} rad is outside the joint limits "
            f"[{robot.lower.tolist()}, {robot.upper.tolist()}] rad"
        )
    return float(nom[0]), float(nom[1])


SWEEP_AMPLITUDES = np.geomspace(0.01, 1.0, 20)  # choice: 20 log-spaced amplitudes [rad] (issue 3)
SWEEP_FREQUENCIES = np.geomspace(0.05, 2.0, 20)  # choice: 20 log-spaced frequencies [Hz] (issue 3)
