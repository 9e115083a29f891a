"""The per-run parameters of the batch engine: names, shapes, units and defaults.

Every parameter is an array with one row per run: ``scalar`` -> (N,), ``joint`` -> (N, 2) (joint 1,
joint 2), ``plane`` -> (N, 2) (a vector in the arm's plane, in the coordinates of
:func:`toolkit.closed_form.planar2r_from_model`). A value given as a scalar or one row is broadcast
to every run; a joint parameter given as (N,) with N != 2 is one value per run on both joints
(a (2,) array is always per joint). The names are those of the toolkit's dataclasses (the scenario's keys, last part):

* robot (closed form of the planar 2R, :class:`toolkit.closed_form.Planar2R`): ``m1, m2`` [kg],
  ``I1, I2`` [kg m^2] (about each link's centre of mass), ``c1, c2`` [m] (centres of mass from
  joint 1 / joint 2), ``p`` [m] (joint 2 from joint 1); default: read off the Pinocchio model;
* plant: ``gravity`` [m/s^2] (magnitude along the world's -z, as ``plant.gravity``);
  ``friction`` [1] (1 LuGre, 0 none); ``gravity_compensation`` [1] (1: G(q_k) added to the held
  torque outside the law, as ``plant.gravity_compensation``; recorded u excludes it);
  ``Fs, Fc`` [N m], ``vs`` [rad/s], ``sigma0`` [N m/rad],
  ``sigma1, sigma2`` [N m s/rad] (Table 1); ``substeps, refine`` [1], ``v_small`` [rad/s],
  ``dv_rel`` [1] (:class:`toolkit.plant.IntegratorSettings`);
* disturbance F_d(t) = ``dist_constant`` + ``dist_amplitude`` sin(2 pi ``dist_frequency`` t) per
  joint [N m, N m, Hz], sampled at t_k and held (as ``plant.disturbance``);
* run: ``period`` [s] (sample period), ``duration`` [s] (K = round(duration / period) steps; may
  differ per run), ``q0`` [rad], ``dq0`` [rad/s], ``z0`` [rad] (initial state);
* reference q_d = ``ref_offset`` + ``ref_amplitude`` sin(``ref_omega`` t) [rad, rad, rad/s];
* funnel rho(t) = (rho_0 - rho_ss) exp(-alpha t) + rho_ss (eq. 8): ``rho_0, rho_ss`` [rad],
  ``alpha`` [1/s]; used by the laws that have one and by every run's metrics;
* laws (their dataclasses in :mod:`toolkit.controllers`): ``c`` [1/s], ``k`` [1/s], ``varsigma``
  [1/s for bsmc, rad/s for smc and logblf], ``M_n`` [kg m^2] (nominal inertia; default M_ii(q = 0)
  of the run's model), ``kp`` [N m/rad], ``kd`` [N m s/rad], ``omega_n`` [rad/s] (PD gain rule),
  ``beta`` (ftsmc: [s^gamma rad^(1-gamma)], joint; logblf: [1/s^2], scalar), ``gamma, zeta`` [1],
  ``K1`` [1/s^2], ``K2`` [rad^(1-zeta)/s^2], ``g`` [1/s^2] (known model's -g sgn(s)), ``k1, k2``
  [1/s] (logblf); adaptive laws (eqs. 28-29): ``eta_f, eta_f_leak, eta_s, eta_s_leak`` [1],
  ``q_scale`` [rad], ``dq_scale`` [rad/s] (RBF inputs; the lattice ``grid`` is one per batch);
* metrics: ``rms_window`` [s] (t_lo, t_hi; default [0.2 T, T] of the run's duration T, as
  :func:`toolkit.metrics.rms_window`), ``du_threshold`` [N m] (|u_k - u_k-1| counted above it),
  ``hf_window`` [s] (moving-average window of the high-frequency RMS of u, default 51 ms; used as
  the odd number of samples 2 floor(hf_window / (2 period)) + 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["ParamInfo", "PARAMS", "LAW_PARAMS", "ADAPTIVE", "SIGMA", "DEFAULT_HF_WINDOW", "DEFAULT_DU_THRESHOLD"]

DEFAULT_HF_WINDOW = 0.051  # choice: 51 ms, about 20 periods of the 0.4 Hz reference's harmonics apart
DEFAULT_DU_THRESHOLD = 0.1  # choice: 0.1 N m per sample, ~1/30 of the paper's plotted input range


@dataclass(frozen=True)
class ParamInfo:
    """kind: scalar (N,) | joint (N, 2) | plane (N, 2); unit: SI unit; doc: one line."""

    kind: str
    unit: str
    doc: str


def _j(unit, doc):
    return ParamInfo("joint", unit, doc)


def _s(unit, doc):
    return ParamInfo("scalar", unit, doc)


PARAMS: dict[str, ParamInfo] = {
    "m1": _s("kg", "mass of link 1"),
    "m2": _s("kg", "mass of link 2 (forearm and payload)"),
    "I1": _s("kg m^2", "inertia of link 1 about its centre of mass, along the joint axis"),
    "I2": _s("kg m^2", "inertia of link 2 about its centre of mass, along the joint axis"),
    "c1": ParamInfo("plane", "m", "centre of mass of link 1 from joint 1"),
    "p": ParamInfo("plane", "m", "joint 2 from joint 1"),
    "c2": ParamInfo("plane", "m", "centre of mass of link 2 from joint 2"),
    "gravity": _s("m/s^2", "gravity along the world's -z"),
    "friction": _s("1", "1: LuGre friction, 0: none"),
    "gravity_compensation": _s("1", "1: G(q_k) of the run's model added to the held torque outside the law"),
    "Fs": _j("N m", "LuGre stiction level"),
    "Fc": _j("N m", "LuGre Coulomb level"),
    "vs": _j("rad/s", "LuGre Stribeck velocity"),
    "sigma0": _j("N m/rad", "LuGre bristle stiffness"),
    "sigma1": _j("N m s/rad", "LuGre bristle damping"),
    "sigma2": _j("N m s/rad", "viscous damping"),
    "substeps": _s("1", "RK4 substeps per period"),
    "refine": _s("1", "substeps of a refined substep"),
    "v_small": _s("rad/s", "refine below this rate"),
    "dv_rel": _s("1", "refine above this relative change of rate"),
    "period": _s("s", "sample period T"),
    "duration": _s("s", "planned duration (K = round(duration / T) steps)"),
    "q0": _j("rad", "initial angles"),
    "dq0": _j("rad/s", "initial rates"),
    "z0": _j("rad", "initial bristle deflection"),
    "ref_amplitude": _j("rad", "amplitude of q_d"),
    "ref_omega": _j("rad/s", "angular frequency of q_d"),
    "ref_offset": _j("rad", "offset of q_d"),
    "dist_constant": _j("N m", "constant part of F_d"),
    "dist_amplitude": _j("N m", "amplitude of the sinusoidal part of F_d"),
    "dist_frequency": _j("Hz", "frequency of the sinusoidal part of F_d"),
    "rho_0": _j("rad", "rho(0) of eq. 8"),
    "rho_ss": _j("rad", "rho(inf) of eq. 8"),
    "alpha": _j("1/s", "decay rate of eq. 8"),
    "c": _j("1/s", "surface slope (eqs. 9, 10)"),
    "k": _j("1/s", "reaching gain"),
    "varsigma": _j("1/s (bsmc) or rad/s (smc, logblf)", "boundary layer of the sigma^ term"),
    "M_n": _j("kg m^2", "nominal inertia M^_i / M_ni (default M_ii(q = 0) of the run's model)"),
    "kp": _j("N m/rad", "PD stiffness (default M_ii(0) omega_n^2)"),
    "kd": _j("N m s/rad", "PD damping (default 2 M_ii(0) omega_n)"),
    "omega_n": _s("rad/s", "PD gain rule"),
    "beta": _j("s^gamma rad^(1-gamma) (ftsmc) or 1/s^2 (logblf, joint 1's column)", "beta"),
    "gamma": _j("1", "FTSMC gamma (eq. 36)"),
    "K1": _j("1/s^2", "FTSMC K1 (eq. 38)"),
    "K2": _j("rad^(1-zeta)/s^2", "FTSMC K2 (eq. 38)"),
    "zeta": _j("1", "FTSMC zeta (eq. 38)"),
    "g": _j("1/s^2", "known model: gain of -g sgn(s) (eq. 21)"),
    "k1": _j("1/s", "logblf: gain of the virtual rate"),
    "k2": _j("1/s", "logblf: gain of -k2 z2"),
    "eta_f": _j("1", "Gamma_f of eq. 28"),
    "eta_f_leak": _j("1", "eta'_f of eq. 28"),
    "eta_s": _j("1", "eta_sigma of eq. 29"),
    "eta_s_leak": _j("1", "eta'_sigma of eq. 29"),
    "q_scale": _s("rad", "RBF input scale of q_i"),
    "dq_scale": _s("rad/s", "RBF input scale of dq_i"),
    "rms_window": ParamInfo("plane", "s", "(t_lo, t_hi) of the RMS error (default [0.2 T, T])"),
    "du_threshold": _s("N m", "a step |u_k - u_k-1| above it is counted (du_fraction)"),
    "hf_window": _s("s", "moving-average window of hf_rms_u"),
}

ADAPTIVE = ("eta_f", "eta_f_leak", "q_scale", "dq_scale", "M_n")
SIGMA = ADAPTIVE + ("eta_s", "eta_s_leak")
LAW_PARAMS: dict[str, tuple[str, ...]] = {
    "zero": (),
    "pd": ("kp", "kd", "omega_n"),
    "smc": ("c", "k", "varsigma") + SIGMA,
    "ftsmc": ("beta", "gamma", "K1", "K2", "zeta") + ADAPTIVE,
    "bsmc": ("c", "k", "varsigma") + SIGMA,
    "known_model": ("c", "k", "g"),
    "logblf": ("k1", "k2", "beta", "varsigma") + SIGMA,
}
LAW_PARAM_NAMES = {n for v in LAW_PARAMS.values() for n in v}


def broadcast(name: str, value, n: int) -> np.ndarray:
    """The value of parameter ``name`` as an array of shape (n,) or (n, 2); refuses a wrong shape
    or a non-finite entry with one line."""
    info = PARAMS.get(name)
    if info is None:
        raise InputError(f"unknown batch parameter {name!r} (known: {', '.join(sorted(PARAMS))})")
    a = np.asarray(value, dtype=float)
    shape = (n,) if info.kind == "scalar" else (n, 2)
    if info.kind != "scalar" and a.ndim == 1 and a.shape[0] == n and n != 2:
        a = a[:, None]  # one value per run, the same on both joints ((2,) stays per joint)
    if a.shape == shape:
        out = a.copy()
    else:
        try:
            out = np.broadcast_to(a, shape).astype(float, copy=True)
        except ValueError:
            raise InputError(f"batch parameter {name!r} must broadcast to {shape}, got shape {a.shape}") from None
    if not np.isfinite(out).all():
        raise InputError(f"batch parameter {name!r} has non-finite entries")
    return out


def n_runs(params: dict) -> int:
    """The number of runs N: the largest leading dimension among the arrays given (1 if none)."""
    n = 1
    for name, v in params.items():
        a = np.asarray(v)
        info = PARAMS.get(name)
        if info is None:
            raise InputError(f"unknown batch parameter {name!r} (known: {', '.join(sorted(PARAMS))})")
        lead = a.ndim >= (1 if info.kind == "scalar" else 2) or (info.kind != "scalar" and a.ndim == 1 and a.size != 2)
        if lead:
            if n > 1 and a.shape[0] not in (1, n):
                raise InputError(f"batch parameter {name!r} has {a.shape[0]} rows, others {n}")
            n = max(n, a.shape[0])
    return n
