"""``run(scenario) -> RunRecord``: the one way a run is made.

The scenario (:mod:`toolkit.scenario`) is turned into a robot (the URDF, its link masses and
gravity: :mod:`toolkit.loading`), a plant (friction, integrator), the controller's resolved
parameters (on the nominal robot: the controller's model), a reference, an initial state and a
disturbance; the compiled loop of :mod:`toolkit.batch` runs them (Pinocchio's ABA or the closed
form as the rigid-body solve), and the record's ``meta["scenario"]`` holds the scenario (with the
URDF's SHA-256), so that ``scorbot simulate --scenario`` rebuilds the same run, array for array.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .errors import InputError
from .friction import LuGre
from .loading import auto_substeps, fit_to_robot, load_robot, lugre_params
from .model import RobotModel
from .plant import IntegratorSettings, Plant
from .reference import SineReference
from .scenario import BUNDLED, Scenario
from .spec import plain

__all__ = ["run", "run_built", "build", "Built", "load_robot", "SineDisturbance"]


@dataclasses.dataclass(frozen=True)
class SineDisturbance:
    """F_d(t) = constant + amplitude sin(2 pi frequency t) [N m] per joint."""

    constant: tuple
    amplitude: tuple
    frequency: tuple

    def __call__(self, t: float) -> np.ndarray:
        c, a, f = (np.asarray(x, dtype=float) for x in (self.constant, self.amplitude, self.frequency))
        return c + a * np.sin(2.0 * math.pi * f * t)

    def __repr__(self) -> str:
        return f"F_d(t) = {list(self.constant)} + {list(self.amplitude)} sin(2 pi {list(self.frequency)} t) N m"


@dataclasses.dataclass(frozen=True)
class Built:
    """What a scenario builds: robot (with its link masses and gravity), plant, controller,
    reference, initial state (q0, dq0, z0), disturbance (None when zero), period, duration [s]
    (their descriptions go into the record), the scenario fitted to the arm, and its plan (what the
    engines run: toolkit.study_engine.Plan, resolved and checked here, once)."""

    robot: RobotModel
    plant: Plant
    controller: object
    reference: SineReference
    q0: np.ndarray
    dq0: np.ndarray
    z0: np.ndarray
    disturbance: SineDisturbance | None
    period: float
    duration: float
    scenario: Scenario
    plan: object


def build(scenario: Scenario, robot: RobotModel | None = None) -> Built:
    """Everything a run needs, from the scenario. robot: an already loaded robot of the scenario
    (as :func:`load_robot` returns it), to skip loading."""
    robot = robot or load_robot(scenario)
    scenario = fit_to_robot(scenario, robot)  # every per-joint value for the arm's n joints
    fr = scenario.plant.friction
    friction = None
    if fr.model.value == "lugre":
        friction = LuGre(lugre_params(fr))
    period, duration = float(scenario.period), float(scenario.duration)
    integ = scenario.plant.integrator
    if integ.substeps is None:
        substeps, rule = auto_substeps(robot, friction, period)
    else:
        substeps, rule = int(integ.substeps.value), integ.substeps.source
    settings = IntegratorSettings(
        substeps=substeps, refine=int(integ.refine.value), v_small=float(integ.v_small), dv_rel=float(integ.dv_rel)
    )
    plant = Plant(
        robot,
        friction,
        settings=settings,
        substeps_rule=rule,
        gravity_compensation=bool(scenario.plant.gravity_compensation.value),
    )
    law = scenario.law
    nominal = (  # the robot itself when the scenario sets no link mass
        load_robot(dataclasses.replace(scenario, robot=dataclasses.replace(scenario.robot, link_mass=())))
        if scenario.robot.link_mass
        else robot
    )
    controller = law.resolve(  # the controller's model is the nominal robot, never the perturbed plant
        nominal, scenario.controller, None if scenario.variant is None else scenario.variant.value, scenario.funnel
    )
    ref = scenario.reference
    reference = SineReference(
        tuple(plain(ref.amplitude)), tuple(plain(ref.omega)), tuple(plain(ref.offset)), source=ref.amplitude[0].source
    )
    dist = scenario.plant.disturbance
    disturbance = SineDisturbance(*(tuple(plain(getattr(dist, k))) for k in ("constant", "amplitude", "frequency")))
    if not any(disturbance.constant) and not any(disturbance.amplitude):
        disturbance = None
    init = scenario.initial
    q0, dq0, z0 = (np.array(plain(getattr(init, k)), dtype=float) for k in ("q", "dq", "z"))
    from .simulate import steps_for
    from .study_engine import plan

    steps_for(duration, period)  # a bad duration or period in the words of every run
    return Built(
        robot, plant, controller, reference, q0, dq0, z0, disturbance, period, duration, scenario,
        plan([scenario], fitted=True),
    )  # fmt: skip


ENGINES = ("pinocchio", "kernels")


def run(scenario: Scenario, *, robot: RobotModel | None = None, engine: str = "pinocchio"):
    """Run the scenario; the record's meta holds it (URDF SHA-256 filled in). A run that stops
    (the error leaves the funnel, a numerical failure, Ctrl-C or SIGTERM) keeps what it computed.

    engine: "pinocchio" (the reference path: Pinocchio's ABA as the plant's rigid-body solve) or
    "kernels" (the planar closed form read off the model, or on any other serial chain the compiled
    ABA, each checked against Pinocchio). Both run the
    same compiled loop, law and physics (toolkit.batch); they agree to 1e-12 rad (FTSMC to 1e-9,
    its non-Lipschitz |e'|^(gamma - 1) term), tests/test_engines.py."""
    if engine not in ENGINES:
        raise InputError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    return run_built(build(scenario, robot), engine=engine)


POLL_STEPS = 1000
"""choice: a single run checks for Ctrl-C / SIGTERM every 1000 control steps (1 s of simulated time
at 1 kHz: under 1 ms of wall time on the kernels, about 25 ms on the reference path). A check
leaves the compiled loop through numba's object mode (~15 us); every 200 steps cost 0.6-1 ms of
the paper's 10 s run (about 7 ms)."""


def run_built(b: Built, *, engine: str = "pinocchio"):
    """Run what :func:`build` made, its scenario in the record's meta (toolkit.batch's compiled loop,
    one run, every sample traced)."""
    import time

    from .physics import STOP_INITIAL
    from .record import RunRecord
    from .simulate import run_meta
    from .study_engine import run_plan

    p = b.plan
    structure = p.structure
    t0 = time.perf_counter()
    res = run_plan(
        p, traces=1, trace_runs=[0], threads=1, check_runs=0, engine="numba" if engine == "kernels" else "pinocchio",
        poll=POLL_STEPS,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    code = int(res.stop_code[0])
    words = res.stop_words(0)
    if code == STOP_INITIAL:  # refused, not a stopped run
        raise InputError(words + " (a law on the funnel needs |e(0)| < rho(0), eq. 8)")
    arrays = res.record_arrays(0, b.controller.signal_names)
    K = int(res.stop_step[0])
    stop_time = None if words is None else float(res.stop_time[0])
    meta = run_meta(
        b.plant, b.controller, b.reference, b.disturbance, b.q0, b.dq0, b.z0, b.duration, b.period, K, wall, words,
        stop_time,
    )  # fmt: skip
    meta["integrator"]["engine"] = (
        (
            "kernels: the compiled loop on the planar closed form (checked against Pinocchio)"
            if structure.planar is not None
            else "kernels: the compiled loop on the compiled serial chain, ABA (checked against Pinocchio)"
        )
        if engine == "kernels"
        else "pinocchio: the compiled loop with Pinocchio's ABA as the rigid-body solve (the reference path)"
    )
    meta["integrator"]["refined_steps"] = int(res.refined_steps[0])
    for k, kind in (("substeps", int), ("refine", int), ("v_small", float), ("dv_rel", float)):
        meta["integrator"][k] = kind(res.params[k][0])  # what the loop ran with (the batch's own rule)
    meta["stop"] = {
        "code": code,
        "reason": res.stop_reason(0),
        "joint": None if res.stop_joint[0] < 0 else int(res.stop_joint[0]) + 1,
        "value": None if not np.isfinite(res.stop_value[0]) else float(res.stop_value[0]),
        "words": words,
    }
    meta["metrics"] = _metrics_meta(res)
    law_decl = b.scenario.law
    fs = res.traces.final_state if res.traces is not None else None
    if law_decl.unpack is not None and fs is not None and np.isfinite(fs[0]).all():
        est = law_decl.unpack(fs[0], b.q0.shape[0])  # the estimates at the end of the run
        meta["controller"]["final_estimates"] = {k: np.asarray(v).tolist() for k, v in est.items()}
    _attach_scenario(meta, b)
    return RunRecord(**arrays, meta=meta)


def _metrics_meta(res) -> dict:
    """The run's metrics (toolkit.metric_defs), per joint, with their definitions' settings."""
    from .metric_defs import HF_WINDOW, JUMP_THRESHOLD, WINDOW_START

    def num(x):
        x = float(x)
        return x if np.isfinite(x) else None

    p = res.params
    return {
        "values": {k: [num(x) for x in v[0]] for k, v in res.metrics.items()},
        "window": [float(x) for x in p["rms_window"][0]],
        "hf_window": float(p.get("hf_window", [HF_WINDOW])[0]),
        "jump_threshold": float(p.get("du_threshold", [JUMP_THRESHOLD])[0]),
        "definitions": f"toolkit.metric_defs (window [{WINDOW_START:g} T, T] unless given)",
    }


def _attach_scenario(meta: dict, b: Built) -> None:
    """meta["scenario"] (with the SHA-256 of the URDF the run loaded) and meta["funnel"]."""
    sc = b.scenario
    if sc.robot.urdf.value != BUNDLED and sc.robot.urdf.value != str(b.robot.urdf_path):
        sc = sc.set("robot.urdf", str(b.robot.urdf_path), sc.robot.urdf.source + "; resolved to an absolute path")
    if sc.robot.sha256 is None:
        sc = sc.set("robot.sha256", b.robot.urdf_sha256, "the SHA-256 of the URDF the run loaded")
    meta["scenario"] = sc.to_dict()
    meta["funnel"] = sc.funnel.as_dict()
