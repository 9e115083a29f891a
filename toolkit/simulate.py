"""Sampled-data simulation of a Python controller (any object with ``control()``: a test's own law,
a baseline being tried): the controller sampled every T seconds, its torque held (zero-order hold),
the plant advanced between samples by the compiled plant step that both engines run
(:func:`step_plant`, Pinocchio's ABA as the rigid-body solve). Produces a
:class:`~toolkit.record.RunRecord` with the metrics of toolkit.metric_defs.

The registered laws run through :func:`toolkit.runner.run` (their compiled steps, in the compiled
loop). A non-finite torque or state, or an interruption, stops the run at that step; the record up
to there is returned, marked incomplete in ``meta`` with the time and the reason.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from . import __version__
from .controllers.base import Controller
from .errors import ControllerStop, InputError
from .params import Param
from .plant import Plant
from .record import SCHEMA_VERSION, RunRecord
from .reference import PAPER_INITIAL_Q, PAPER_REFERENCE, SineReference

__all__ = ["simulate", "step_plant", "run_meta", "DEFAULT_PERIOD", "DEFAULT_DURATION"]

DEFAULT_PERIOD = Param(1e-3, "s", "paper: Section 4 (1 kHz sampling)")
DEFAULT_DURATION = Param(10.0, "s", "paper: Figs. 3-6 (10 s runs)")


MAX_STEPS = 50_000_000  # choice: ~2.4 GB of arrays; beyond it a run is refused rather than exhausting memory


def _check_positive(name, x):
    if not (isinstance(x, (int, float)) and np.isfinite(x) and x > 0):
        raise InputError(f"{name} must be a positive finite number, got {x!r}")


def steps_for(duration: float, sample_period: float) -> int:
    """The number of control steps K of a run of ``duration`` [s] sampled every ``sample_period``
    [s]; refuses (InputError) a non-positive value, more than MAX_STEPS steps, a run shorter than
    one period, or a duration that is not a whole number of periods."""
    _check_positive("duration", duration)
    _check_positive("sample period", sample_period)
    ratio = duration / sample_period
    if ratio > MAX_STEPS:
        raise InputError(
            f"{duration:g} s at {sample_period:g} s is more than the limit of {MAX_STEPS:.0e} steps per run"
        )
    K = int(round(ratio))
    if K < 1:
        raise InputError(f"duration {duration} s is shorter than one sample period {sample_period} s")
    if abs(K * sample_period - duration) > 1e-9 * duration:
        raise InputError(
            f"duration {duration:g} s is not a whole number of sample periods {sample_period:g} s "
            f"({ratio:.6g} periods); use a multiple, e.g. {K * sample_period:.6g} s"
        )
    return K


class _CompiledPlant:
    """The compiled plant step of ``plant`` (its model registered for the Pinocchio solve)."""

    def __init__(self, plant: Plant):
        from .batch import _plant_pin
        from .batch.compile import loop_module

        self.mod = loop_module(None, "pin", plant.model.nv)
        self.key = _plant_pin.register(plant.model)
        self.pm = np.array([float(self.key)])
        fr = plant.friction
        self.fp = np.array(fr.joint_params, dtype=float) if fr is not None else np.zeros((plant.n, 6))
        st = plant.settings
        self.args = (int(st.substeps), int(st.refine), float(st.v_small), float(st.dv_rel), plant.gravity_compensation)


_COMPILED: dict = {}


def step_plant(plant: Plant, q, dq, z, u, d, period: float):
    """Advance (q, dq, z) (n,) [rad, rad/s, rad] by ``period`` [s] with u, d [N m] held: the compiled
    step of both engines (LuGre's exact bristle step, RK4, refinement; toolkit/batch/_loop.py).
    Returns arrays (q, dq, z); counts refined substeps in ``plant.refined_steps``."""
    c = _COMPILED.get(id(plant))
    if c is None or c[0] is not plant:
        c = _COMPILED[id(plant)] = (plant, _CompiledPlant(plant))
    cp = c[1]
    q, dq, z = (np.array(x, dtype=float) for x in (q, dq, z))
    u, d = np.asarray(u, dtype=float), np.asarray(d, dtype=float)
    plant.refined_steps += cp.mod.step_once(
        cp.pm, cp.fp, plant.friction is not None, q, dq, z, u, d, float(period), *cp.args
    )
    return q, dq, z


def simulate(
    plant: Plant,
    controller: Controller,
    *,
    duration: float = float(DEFAULT_DURATION),
    sample_period: float = float(DEFAULT_PERIOD),
    reference: SineReference = PAPER_REFERENCE,
    q0=None,
    dq0=None,
    z0=None,
    disturbance: Callable[[float], np.ndarray] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RunRecord:
    """Run ``controller`` on ``plant`` for ``duration`` [s] sampled every ``sample_period`` [s].

    q0 [rad], dq0 [rad/s], z0 [rad]: initial state (default: the paper's q(0) = (-0.05, 0.05),
    dq(0) = 0, z(0) = 0). disturbance: t [s] -> F_d (n,) [N m], sampled and held like u.
    Integration settings are the plant's (:class:`~toolkit.plant.IntegratorSettings`).
    """
    if not callable(getattr(controller, "control", None)):
        raise InputError(
            f"{type(controller).__name__} has no control(): a registered law runs through toolkit.runner.run(scenario)"
        )
    K = steps_for(duration, sample_period)
    n = plant.n
    q = np.array([float(p) for p in PAPER_INITIAL_Q] if q0 is None else q0, dtype=float).reshape(-1)
    dq = np.zeros(n) if dq0 is None else np.array(dq0, dtype=float)
    z = np.zeros(n) if z0 is None else np.array(z0, dtype=float)
    for name, a in (("q0", q), ("dq0", dq), ("z0", z)):
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise InputError(f"{name} must be {n} finite numbers, got {a.tolist()}")

    t = np.arange(K + 1) * sample_period
    q_des, dq_des, ddq_des = reference(t)
    Q, DQ, Z = np.empty((K + 1, n)), np.empty((K + 1, n)), np.empty((K + 1, n))
    U, D = np.empty((K, n)), np.zeros((K, n))
    Q[0], DQ[0], Z[0] = q, dq, z
    signals: dict[str, np.ndarray] = {}
    controller.reset()
    if hasattr(controller, "check_initial"):
        controller.check_initial(t[0], q, q_des[0])  # e.g. BSMC refuses a start outside the funnel
    zero = [0.0] * n
    stop_reason, done = None, K
    isfinite = math.isfinite
    control = controller.control
    ql, dql, zl = q.copy(), dq.copy(), z.copy()
    wall0 = time.perf_counter()
    k = 0
    numpy_errors = np.seterr(all="ignore")  # a non-finite torque is caught below, not warned about per step
    try:
        for k in range(K):
            tk = t[k]
            try:
                u, sig = control(tk, Q[k], DQ[k], q_des[k], dq_des[k], ddq_des[k])
            except ControllerStop as exc:
                stop_reason, done = str(exc), k
                break
            except (OverflowError, ZeroDivisionError, FloatingPointError) as exc:
                stop_reason, done = f"numerical failure of the controller at t = {tk:.6g} s ({exc})", k
                break
            if sig:
                for name, val in sig.items():
                    if name not in signals:
                        signals[name] = np.full((K,) + np.shape(val), np.nan)
                    signals[name][k] = val
            ul = u.tolist()
            if not isfinite(sum(ul)):
                stop_reason, done = f"non-finite torque from the controller at t = {tk:.6g} s", k
                break
            d = zero if disturbance is None else np.asarray(disturbance(tk), dtype=float).tolist()
            U[k] = ul
            D[k] = d
            try:
                ql, dql, zl = step_plant(plant, ql, dql, zl, ul, d, sample_period)
            except (OverflowError, ZeroDivisionError, FloatingPointError, ValueError) as exc:
                stop_reason, done = f"numerical failure of the plant at t = {tk:.6g} s ({exc})", k
                break
            if not isfinite(float(ql.sum() + dql.sum() + zl.sum())):
                stop_reason, done = f"non-finite plant state at t = {t[k + 1]:.6g} s", k
                break
            Q[k + 1] = ql
            DQ[k + 1] = dql
            Z[k + 1] = zl
            if progress is not None and (k + 1) % 500 == 0:
                progress(k + 1, K)
    except KeyboardInterrupt:
        stop_reason, done = f"interrupted at t = {t[k]:.6g} s", k
    finally:
        np.seterr(**numpy_errors)
    wall = time.perf_counter() - wall0
    cut = done  # samples 0..cut are valid states, u[0..cut-1] valid torques
    meta = run_meta(
        plant, controller, reference, disturbance, Q[0], DQ[0], Z[0], duration, sample_period, cut, wall, stop_reason,
        None if stop_reason is None else float(t[cut]),
    )  # fmt: skip
    return RunRecord(
        t=t[: cut + 1],
        q=Q[: cut + 1],
        dq=DQ[: cut + 1],
        z=Z[: cut + 1],
        q_des=q_des[: cut + 1],
        dq_des=dq_des[: cut + 1],
        ddq_des=ddq_des[: cut + 1],
        u=U[:cut],
        tau_dist=D[:cut],
        signals={k: v[:cut] for k, v in signals.items()},
        meta=meta,
    )


def run_meta(
    plant, controller, reference, disturbance, q0, dq0, z0, duration, sample_period, steps, wall, stop_reason, stop_time
) -> dict:
    """The meta of a run record (schema: toolkit/schemas/run_record.schema.json), shared by the
    simulator and the batch kernels' single-run path (toolkit.runner.run, engine "kernels")."""
    return {
        "schema_version": SCHEMA_VERSION,
        "toolkit_version": __version__,
        "complete": stop_reason is None,
        "stop_reason": stop_reason,
        "stop_time": stop_time,
        "duration": float(duration),
        "sample_period": float(sample_period),
        "steps": int(steps),
        "wall_time": wall,
        "controller": controller.describe(),
        "plant": plant.describe(),
        "reference": reference.as_dict(),
        "initial_state": {
            "q": np.asarray(q0, dtype=float).tolist(),
            "dq": np.asarray(dq0, dtype=float).tolist(),
            "z": np.asarray(z0, dtype=float).tolist(),
            "units": ["rad", "rad/s", "rad"],
        },
        "disturbance": None if disturbance is None else repr(disturbance),
        "integrator": {
            "scheme": "exact mean bristle torque for a frozen rate + RK4 of (q, dq), "
            "refined near low or reversing rates (toolkit.plant)",
            **plant.settings.as_dict(),
            "hold": "zero-order hold of u and F_d over each sample period",
        },
        "units": {"t": "s", "q": "rad", "dq": "rad/s", "z": "rad", "u": "N m", "tau_dist": "N m"},
    }
