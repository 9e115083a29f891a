"""The per-run parameters of the batch engine: names, shapes, units and defaults.

Every parameter is an array with one row per run: ``scalar`` -> (N,), ``joint`` -> (N, n) (joint 1
... joint n), ``plane`` -> (N, 2) (a vector in the arm's plane, in the coordinates of
:func:`toolkit.closed_form.planar2r_from_model`). A value given as a scalar or one row is broadcast
to every run; a joint parameter given as (N,) with N != n is one value per run on every joint
(an (n,) array is always per joint). The names are those of the toolkit's dataclasses (the scenario's keys, last part):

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
* the controller's model (what the law believes: its M_n, its G and inverse dynamics): ``model_m1``
  ... ``model_c2`` [as above], ``model_gravity`` [m/s^2]; default: the nominal robot (the URDF
  without the plant's link-mass changes), so that perturbing the plant never perturbs the law;
* laws: every numeric leaf of the law's parameter dataclass, by its dotted name (``c``,
  ``varsigma``, ``rbf.q_scale``; a last part that is unique also works: ``q_scale``), with the
  leaf's unit (``toolkit.controllers.base.leaf_names``; the lattice ``rbf.grid`` is one per batch);
* metrics (toolkit.metric_defs declares them and their defaults): ``rms_window`` [s] (t_lo, t_hi;
  default [0.2 T, T] of the run's duration T), ``du_threshold`` [N m] (a jump: |u_k - u_k-1|
  above it), ``hf_window`` [s] (moving-average window of chatter_hf_rms_u; used as the odd number
  of samples 2 floor(hf_window / (2 period)) + 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["ParamInfo", "PARAMS", "MODEL_PARAMS", "law_infos", "broadcast", "n_runs"]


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
    "rms_window": ParamInfo("plane", "s", "(t_lo, t_hi) of the RMS error (default [0.2 T, T])"),
    "du_threshold": _s("N m", "a step |u_k - u_k-1| above it is a jump (chatter_jump_fraction)"),
    "hf_window": _s("s", "moving-average window of chatter_hf_rms_u"),
}

MODEL_PARAMS = ("m1", "m2", "I1", "I2", "c1", "p", "c2")
for _k in MODEL_PARAMS:  # the controller's model (its M_n, G, RNEA): the nominal robot unless given
    PARAMS["model_" + _k] = ParamInfo(PARAMS[_k].kind, PARAMS[_k].unit, "the controller's model: " + PARAMS[_k].doc)
PARAMS["model_gravity"] = ParamInfo("scalar", "m/s^2", "the controller's model: gravity along the world's -z")


def law_infos(law) -> dict[str, ParamInfo]:
    """The batch parameters of a law, from its declaration (toolkit.controllers.base.leaf_names):
    dotted leaf name -> info (joint: (N, 2); scalar, int: (N,))."""
    from ..spec import keys

    out = {}
    for key, info, _ in keys(law.params()):
        if info.kind in ("joint", "scalar", "int", "bool"):
            out[key] = ParamInfo("joint" if info.kind == "joint" else "scalar", info.unit, info.doc)
    return out


def broadcast(name: str, value, n: int, infos: dict | None = None, joints: int = 2) -> np.ndarray:
    """The value of parameter ``name`` as an array of shape (n,), (n, joints) (a joint parameter)
    or (n, 2) (a plane vector, a window); refuses a wrong shape or a non-finite entry with one
    line. infos: the table to look ``name`` up in (default PARAMS)."""
    info = (infos or PARAMS).get(name)
    if info is None:
        raise InputError(f"unknown batch parameter {name!r} (known: {', '.join(sorted(PARAMS))})")
    a = np.asarray(value, dtype=float)
    width = joints if info.kind == "joint" else 2
    shape = (n,) if info.kind == "scalar" else (n, width)
    if info.kind != "scalar" and a.ndim == 1 and a.shape[0] == n and n != width:
        a = a[:, None]  # one value per run, the same on every joint ((joints,) stays per joint)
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


def n_runs(params: dict, infos: dict | None = None, joints: int = 2) -> int:
    """The number of runs N: the largest leading dimension among the arrays given (1 if none)."""
    n = 1
    for name, v in params.items():
        a = np.asarray(v)
        info = (infos or PARAMS).get(name)
        if info is None:
            raise InputError(f"unknown batch parameter {name!r} (known: {', '.join(sorted(PARAMS))})")
        width = joints if info.kind == "joint" else 2
        lead = a.ndim >= (1 if info.kind == "scalar" else 2) or (
            info.kind != "scalar" and a.ndim == 1 and a.size != width
        )
        if lead:
            if n > 1 and a.shape[0] not in (1, n):
                raise InputError(f"batch parameter {name!r} has {a.shape[0]} rows, others {n}")
            n = max(n, a.shape[0])
    return n
