"""How large the coupling term R_i is (eq. 3), where it comes from, and the bounds of eqs. 4-5.

All functions take a dynamics *source* (see :mod:`toolkit.decentralized`) and return result
objects; SI units throughout. References are q_d,i = c_i + A_i sin(2 pi f_i t) per joint
(c = 0, the same A and f on both joints for the paper's 2-DoF arm); n joints, n the length of
the split's nominal configuration. For n joints the bounds of eqs. 4-5 are maxima over seeded
samples (:func:`inertia_bounds_sampled`, :func:`fu_bound_sampled`): estimates from below of
the suprema, stated as such.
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
    "inertia_bounds_sampled",
    "fu_bound",
    "fu_bound_sampled",
    "reference_center",
    "reference_envelope",
]

PAPER_AMPLITUDE = Param(0.1, "rad", "paper: Section 4, q_d = 0.1 sin(2.5132 t)")
PAPER_FREQUENCY = Param(2.5132 / (2 * np.pi), "Hz", "paper: Section 4, omega = 2.5132 rad/s (0.4 Hz)")
KEYS = ("tau", "R", *PARTS)


def _two_joints(split: Split, what: str) -> None:
    if split.n != 2:
        raise InputError(f"{what} grids 2 joints; this split has {split.n} (inertia_bounds_sampled, fu_bound_sampled)")


def _check_positive(name, x):
    if not (np.isfinite(x) and x > 0):
        raise InputError(f"{name} must be a positive finite number, got {x}")


def _per_joint(name, x, n) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise InputError(f"{name} needs 1 value (for every joint) or {n} (one per joint), got {a.size}")
    return a


def sine_trajectory(
    amplitude, frequency, duration: float = 10.0, rate: float = 1000.0, n: int = 2, center=None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t (K,), q, dq, ddq (K, n)): q_d,i = c_i + A_i sin(2 pi f_i t) per joint, sampled at
    ``rate`` [Hz] over [0, duration] [s]; A [rad], f [Hz] scalars (every joint) or (n,);
    center c [rad] (n,), default 0."""
    A, f = _per_joint("amplitude", amplitude, n), _per_joint("frequency", frequency, n)
    for name, x in (("amplitude", A), ("frequency", f), ("duration", [duration]), ("rate", [rate])):
        for v in x:
            _check_positive(name, v)
    t = np.arange(int(round(duration * rate)) + 1) / rate
    w = 2 * np.pi * f
    wt = t[:, None] * w[None, :]
    s, c = np.sin(wt), np.cos(wt)
    q = A * s
    dq = (A * w) * c
    ddq = (-A * w * w) * s
    if center is not None:
        q = q + _per_joint("center", center, n)
    return t, q, dq, ddq


def reference_center(lower, upper, amplitude=0.0) -> np.ndarray:
    """The default center c_i of joint i's sine [rad] (choice): 0 where 0 +- A_i lies inside
    the joint's limits (the paper's reference), else the middle of its range (e.g. the Panda's
    elbow, limited to [-3.0718, -0.0698] rad, or its joint 6, [-0.0175, 3.7525] rad).
    amplitude: A [rad], scalar or (n,)."""
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    A = np.broadcast_to(np.asarray(amplitude, dtype=float), lo.shape)
    ranged = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    inside = ~ranged | ((lo <= -A) & (A <= hi))
    return np.where(inside, 0.0, 0.5 * (np.where(ranged, lo, 0) + np.where(ranged, hi, 0)))


@dataclass(frozen=True)
class CouplingReport:
    """One reference. peak, rms: {key: (n,)} for key in tau, R, inertial, mismatch, velocity,
    gravity [N m]; peak_ratio: peak |R_i| / peak |tau_i| (n,); t (K,) [s] and split: the split
    result along the reference (for figures). amplitude [rad], frequency [Hz]: floats (the same
    on every joint) or (n,); center: (n,) [rad] or None (0)."""

    amplitude: float | np.ndarray
    frequency: float | np.ndarray
    duration: float
    rate: float
    split: Split
    peak: dict
    rms: dict
    peak_ratio: np.ndarray
    t: np.ndarray
    result: object
    center: np.ndarray | None = None

    def as_dict(self, joint_names=None) -> dict:
        n = len(self.peak_ratio)
        joint_names = joint_names or tuple(f"joint {i + 1}" for i in range(n))

        def plain(x):
            return np.asarray(x, dtype=float).tolist() if np.ndim(x) else float(x)

        ref = {
            "amplitude": plain(self.amplitude),
            "frequency": plain(self.frequency),
            "duration": self.duration,
            "rate": self.rate,
            "units": {"amplitude": "rad", "frequency": "Hz", "duration": "s", "rate": "Hz", "center": "rad"},
        }
        if self.center is not None:
            ref["center"] = plain(self.center)
        return {
            "reference": ref,
            "nominal": list(self.split.nominal),
            "coriolis": self.split.coriolis,
            "split": self.split.kind,
            "units": {"peak": "N m", "rms": "N m", "peak_ratio_R_tau": "1", "rms_ratio_R_tau": "1"},
            "joints": [
                {
                    "name": joint_names[i],
                    "peak": {k: float(self.peak[k][i]) for k in KEYS},
                    "rms": {k: float(self.rms[k][i]) for k in KEYS},
                    "peak_ratio_R_tau": float(self.peak_ratio[i]),
                    "rms_ratio_R_tau": float(self.rms["R"][i] / self.rms["tau"][i]),
                }
                for i in range(n)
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
    center=None,
) -> CouplingReport:
    """R_i and its parts along q_d,i = c_i + A_i sin(2 pi f_i t) (:func:`sine_trajectory`, n =
    ``split.n`` joints), torques by inverse dynamics (rigid body, no friction)."""
    t, q, dq, ddq = sine_trajectory(amplitude, frequency, duration, rate, n=split.n, center=center)
    res = decentralize(source, split, q, dq, ddq)
    s = _series(res)
    peak = {k: np.abs(v).max(axis=0) for k, v in s.items()}
    rms = {k: np.sqrt(np.mean(v**2, axis=0)) for k, v in s.items()}
    c = None if center is None else np.asarray(center, dtype=float)
    return CouplingReport(amplitude, frequency, duration, rate, split, peak, rms, peak["R"] / peak["tau"], t, res, c)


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
    _two_joints(split, "coupling_sweep")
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
    _two_joints(base, "nominal_sweep")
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
    _two_joints(split, "inertia_bounds")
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
    _two_joints(split, "fu_bound")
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


def check_nominal(robot, nominal) -> tuple[float, ...]:
    """The nominal configuration q̄ [rad] as a tuple, refused unless one finite angle per
    joint inside the joint limits."""
    nom = np.asarray(nominal, dtype=float)
    n = len(robot.lower)
    if nom.shape != (n,) or not np.all(np.isfinite(nom)):
        raise InputError(f"nominal configuration must be {n} finite angles [rad], got {list(np.atleast_1d(nom))}")
    lo, hi = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
    ranged = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)  # a joint with no range given is not limited
    if np.any(ranged & ((nom < lo) | (nom > hi))):
        raise InputError(
            f"nominal configuration {nom.tolist()} rad is outside the joint limits "
            f"[{robot.lower.tolist()}, {robot.upper.tolist()}] rad"
        )
    return tuple(float(x) for x in nom)


SWEEP_AMPLITUDES = np.geomspace(0.01, 1.0, 20)  # choice: 20 log-spaced amplitudes [rad]
SWEEP_FREQUENCIES = np.geomspace(0.05, 2.0, 20)  # choice: 20 log-spaced frequencies [Hz]


def _sample_box(lo, hi, n_samples: int, rng) -> np.ndarray:
    """(n_samples, n) configurations uniform in the box [lo, hi] [rad] (a joint without a range
    given: [-pi, pi])."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    ranged = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    lo, hi = np.where(ranged, lo, -np.pi), np.where(ranged, hi, np.pi)
    return rng.uniform(lo, hi, size=(n_samples, len(lo)))


def inertia_bounds_sampled(source, split: Split, lower, upper, n_samples: int = 20_000, seed: int = 0) -> dict:
    """lambda_l, lambda_h of eq. 4 [kg m^2] for n joints: min and max of M_ii(q) over
    ``n_samples`` seeded configurations uniform inside the joint limits (what bounds M_i for
    any split; a sampled estimate, the true extremes lie outside it or on it), and of the
    split's M_i(q_i) over the same samples."""
    Q = _sample_box(lower, upper, n_samples, np.random.default_rng(seed))
    Mdiag = np.diagonal(source.mass_matrix(Q), axis1=1, axis2=2)
    res = decentralize(source, split, Q, np.zeros_like(Q), np.zeros_like(Q))
    return {
        "M_ii_over_joint_range": {"lambda_l": Mdiag.min(axis=0).tolist(), "lambda_h": Mdiag.max(axis=0).tolist()},
        "M_i_of_split": {"lambda_l": res.M_local.min(axis=0).tolist(), "lambda_h": res.M_local.max(axis=0).tolist()},
        "joint_range": {"lower": list(map(float, lower)), "upper": list(map(float, upper))},
        "samples": n_samples,
        "seed": seed,
        "estimate": "min/max over seeded uniform samples inside the joint limits",
        "units": "kg m^2",
    }


def reference_envelope(amplitude, frequency, center, lower, upper) -> dict:
    """The operating envelope of eq. 5's bound around a sine reference (choice: the margins the
    Scorbot's "paper reference" envelope of analyses/coupling.py puts on the paper's reference,
    0.25 rad, 0.5 rad/s, 2 rad/s^2 for A = 0.1 rad, omega = 2.5132 rad/s): q within
    c_i +- 2.5 A_i (clipped to the limits), |q'| <= 2 max_i A_i omega_i, |q''| <= 3.2 max_i
    A_i omega_i^2. Returns {"q_lo", "q_hi" (n,) [rad], "V" [rad/s], "A" [rad/s^2]}."""
    A, c = np.asarray(amplitude, dtype=float), np.asarray(center, dtype=float)
    w = 2 * np.pi * np.asarray(frequency, dtype=float)
    A, w = np.broadcast_to(A, c.shape), np.broadcast_to(w, c.shape)
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    ranged = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    q_lo = np.where(ranged, np.maximum(c - 2.5 * A, lo), c - 2.5 * A)
    q_hi = np.where(ranged, np.minimum(c + 2.5 * A, hi), c + 2.5 * A)
    return {"q_lo": q_lo, "q_hi": q_hi, "V": float(2 * np.max(A * w)), "A": float(3.2 * np.max(A * w * w))}


def fu_bound_sampled(source, split: Split, envelope: dict, n_samples: int = 20_000, seed: int = 0) -> dict:
    """rho_ui of eq. 5 for n joints, |F_ui| <= rho_ui with F_ui = -M_i^-1 [C_i q_i' + G_i + R_i]
    (rigid body: F_f = F_d = 0), as the max over ``n_samples`` seeded states of the envelope:
    q uniform in [q_lo, q_hi], every joint rate in {-V, 0, V} and acceleration in {-A, 0, A}
    (corners and centre of the box, drawn at random: the terms are at most quadratic in the
    rates). A sampled estimate from below of the supremum. envelope: as
    :func:`reference_envelope`."""
    rng = np.random.default_rng(seed)
    Q = _sample_box(envelope["q_lo"], envelope["q_hi"], n_samples, rng)
    V, Acc = float(envelope["V"]), float(envelope["A"])
    dq = rng.integers(-1, 2, size=Q.shape) * V
    ddq = rng.integers(-1, 2, size=Q.shape) * Acc
    res = decentralize(source, split, Q, dq, ddq)
    unmodelled = res.C_local * dq + res.G_local + res.R
    rho = np.abs(unmodelled / res.M_local).max(axis=0)
    return {
        "rho_u": rho.tolist(),
        "envelope": {k: (np.asarray(v, dtype=float).tolist() if np.ndim(v) else float(v)) for k, v in envelope.items()},
        "samples": n_samples,
        "seed": seed,
        "estimate": "max over seeded samples of the envelope",
        "disturbance": "F_d = 0, F_f = 0",
        "units": {"rho_u": "rad/s^2", "q_lo": "rad", "q_hi": "rad", "V": "rad/s", "A": "rad/s^2"},
    }
