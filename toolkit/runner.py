"""``run(scenario) -> RunRecord``: the one way a run is made.

The scenario (:mod:`toolkit.scenario`) is turned into a robot (the URDF, its link masses and
gravity), a plant (friction, integrator), a controller (the registered law with its
parameters), a reference, an initial state and a disturbance; :func:`toolkit.simulate.simulate`
runs them, and the record's ``meta["scenario"]`` holds the scenario (with the URDF's SHA-256),
so that ``scorbot simulate --scenario`` rebuilds the same run, array for array.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import InputError
from .friction import LuGre, LuGreParams
from .model import RobotModel, load_model, require_revolute_2dof
from .params import Param
from .plant import IntegratorSettings, Plant
from .reference import SineReference
from .scenario import BUNDLED, Scenario
from .spec import plain

__all__ = ["run", "run_built", "build", "Built", "load_robot", "auto_substeps", "SineDisturbance", "STABLE_STAGE"]

MAX_AUTO_SUBSTEPS = 1000
"""choice: the most substeps the stability rule may choose (as plant.integrator.substeps' own cap)."""

STABLE_STAGE = 0.5
"""choice: the largest h * (rate of the stiffest explicit term) a substep may take: well inside
RK4's real stability bound (2.79), and accurate (analyses/bench_simulate.py)."""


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
    reference, initial state (q0, dq0, z0), disturbance (None when zero), period, duration [s]."""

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


def load_robot(scenario: Scenario, geometry: bool = False) -> RobotModel:
    """The scenario's robot: its URDF (checked against the recorded SHA-256), link masses and gravity."""
    urdf = scenario.robot.urdf.value
    robot = _load_cached(None if urdf == BUNDLED else Path(urdf), geometry)
    sha = scenario.robot.sha256
    if sha is not None and sha.value != robot.urdf_sha256:
        raise InputError(
            f"the URDF {robot.urdf_path} (sha256 {robot.urdf_sha256[:12]}...) is not the scenario's "
            f"(sha256 {str(sha.value)[:12]}...): the file changed since the run was recorded"
        )
    model = pin.Model(robot.model)
    model.gravity = pin.Motion(np.array([0.0, 0.0, -float(scenario.plant.gravity), 0.0, 0.0, 0.0]))
    if scenario.robot.link_mass:
        _set_link_masses(model, robot, dict(scenario.robot.link_mass))
    return dataclasses.replace(robot, model=model)


_LOADED: dict = {}


def _load_cached(path: Path | None, geometry: bool) -> RobotModel:
    """load_model of a 2-DoF revolute chain, reused while the file's bytes are the same (keyed by the
    resolved path and the SHA-256 of its bytes: an edited file is loaded and checked again)."""
    import hashlib

    from .model import bundled_urdf

    p = bundled_urdf() if path is None else path
    try:
        if p.is_file() and p.stat().st_size <= 8 * 2**20:
            key = (str(p.resolve()), hashlib.sha256(p.read_bytes()).hexdigest(), geometry)
        else:
            key = None
    except OSError:
        key = None  # load_model reports the problem
    if key is not None and key in _LOADED:
        return _LOADED[key]
    robot = load_model(path, geometry=geometry, dof=2)
    require_revolute_2dof(robot)  # a prismatic joint would be written in rad and N m
    if key is not None and key[1] == robot.urdf_sha256:
        if len(_LOADED) > 16:
            _LOADED.clear()
        _LOADED[key] = robot
    return robot


def _set_link_masses(model: pin.Model, robot: RobotModel, masses: dict) -> None:
    """Give each named link a new mass [kg], its inertia (about its own centre of mass) scaled by
    the same ratio and its centre of mass kept: the link's old inertia is taken out of the joint
    body it was merged into and the new one put in (dynamic parameters are linear)."""
    from lxml import etree

    root = etree.fromstring(robot.xml.encode("utf-8"))
    links = {el.get("name"): el for el in root.iter("link")}
    for name, p in masses.items():
        m_new = float(p)
        if name not in links:
            raise InputError(
                f"robot.link_mass.{name}: no link '{name}' in {robot.urdf_path.name} (links: {', '.join(links)})"
            )
        if not model.existFrame(name):
            raise InputError(f"robot.link_mass.{name}: link '{name}' is not in the Pinocchio model")
        frame = model.frames[model.getFrameId(name)]
        inertial = links[name].find("inertial")
        if inertial is None or inertial.find("mass") is None:
            raise InputError(f"robot.link_mass.{name}: link '{name}' has no <inertial>; there is no mass to change")
        m_old = float(inertial.find("mass").get("value"))
        if m_old <= 0:
            raise InputError(f"robot.link_mass.{name}: link '{name}' is massless; its inertia cannot be scaled")
        old = _urdf_inertia(inertial)
        new = pin.Inertia(m_new, old.lever, old.inertia * (m_new / m_old))
        j = frame.parentJoint
        X = frame.placement
        dp = (
            model.inertias[j].toDynamicParameters()
            - X.act(old).toDynamicParameters()
            + X.act(new).toDynamicParameters()
        )
        model.inertias[j] = pin.Inertia.FromDynamicParameters(dp)


def _urdf_inertia(inertial) -> pin.Inertia:
    def vec(el, attr, n=3):
        return (
            np.array([float(x) for x in (el.get(attr) or " ".join(["0"] * n)).split()])
            if el is not None
            else np.zeros(n)
        )

    origin = inertial.find("origin")
    xyz, rpy = vec(origin, "xyz"), vec(origin, "rpy")
    m = float(inertial.find("mass").get("value"))
    I_el = inertial.find("inertia")
    g = (lambda a: float(I_el.get(a, 0.0))) if I_el is not None else (lambda a: 0.0)
    Ic = np.array([[g("ixx"), g("ixy"), g("ixz")], [g("ixy"), g("iyy"), g("iyz")], [g("ixz"), g("iyz"), g("izz")]])
    R = pin.rpy.rpyToMatrix(*rpy)
    return pin.Inertia(m, xyz, R @ Ic @ R.T)


def lugre_params(fr) -> LuGreParams:
    """The LuGre parameters of a scenario's ``plant.friction`` with ``plant.friction.scale`` applied:
    every torque parameter (Fs, Fc, sigma0, sigma1, sigma2) times the scale, the Stribeck velocity
    kept; one place for both the reference path and the batch kernels (toolkit.study_engine)."""
    f = float(fr.scale)
    params = {k: getattr(fr, k) for k in ("Fs", "Fc", "vs", "sigma0", "sigma1", "sigma2")}
    if f != 1.0:
        params = {
            k: v
            if k == "vs"
            else tuple(Param(p.value * f, p.unit, f"{p.source}; x {f:g} (plant.friction.scale)") for p in v)
            for k, v in params.items()
        }
    return LuGreParams(**params)


def rule_grid(robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """The configurations [rad] over which :func:`auto_substeps` looks for the lightest inertia:
    37 points of q2 over its range (a full turn for a joint with no range given), at one q1 (the
    middle of its range). M(q) of a fixed-base chain does not depend on the first joint's angle:
    turning joint 1 moves everything after it rigidly about a fixed axis, which leaves the kinetic
    energy unchanged (tests/test_runner_rule.py checks it against Pinocchio on a 7-point q1 grid)."""
    ranged = np.isfinite(robot.lower) & np.isfinite(robot.upper) & (robot.upper > robot.lower)
    lo = np.where(ranged, robot.lower, -np.pi)
    hi = np.where(ranged, robot.upper, np.pi)
    return np.array([0.5 * (lo[0] + hi[0])]), np.linspace(lo[1], hi[1], 37)


def substeps_for(lam: float, s0, s1, s2, period: float) -> tuple[int, float]:
    """(substeps, rate [1/s]) of the rule of :func:`auto_substeps` for the lightest inertia lam [kg m^2]
    and the LuGre sigma0 [N m/rad], sigma1, sigma2 [N m s/rad] per joint."""
    s0, s1, s2 = (np.asarray(x, dtype=float) for x in (s0, s1, s2))
    rate = max(float(np.max(s1 + s2)) / lam, math.sqrt(float(np.max(s0)) / lam))
    need = period * rate / STABLE_STAGE
    if not need <= MAX_AUTO_SUBSTEPS:  # also NaN
        raise InputError(
            f"the friction against the lightest inertia ({lam:.3g} kg m^2) needs {need:.3g} RK4 substeps per "
            f"period of {period:g} s, above the cap of {MAX_AUTO_SUBSTEPS}: the plant is too stiff for this period"
        )
    return max(1, math.ceil(need)), rate


def auto_substeps(robot: RobotModel, friction: LuGre | None, period: float) -> tuple[int, str]:
    """Substeps per period so that every explicit stage is stable: h * r <= STABLE_STAGE for the
    stiffest rate r against the lightest inertia lambda_min of M(q) over the joint range (sampled):
    the damping rate (sigma1 + sigma2) / lambda_min and the bristle frequency sqrt(sigma0 / lambda_min).
    Returns (substeps, the rule with its numbers)."""
    if friction is None:
        return 1, "choice: 1 substep (no friction: no stiff term)"
    m = robot.model
    d = m.createData()
    g1, g2 = rule_grid(robot)
    Ms = np.array([pin.crba(m, d, np.array([a, b])) for a in g1 for b in g2])
    lam = float(np.linalg.eigvalsh(Ms)[:, 0].min())
    if not lam > 0:
        raise InputError(
            f"the mass matrix of {robot.urdf_path.name} is singular in the joint range (lambda_min {lam:.3g})"
        )
    n, rate = substeps_for(lam, friction.s0, friction.s1, friction.s2, period)
    rule = (
        f"choice: h * max((sigma1 + sigma2) / lambda_min, sqrt(sigma0 / lambda_min)) <= {STABLE_STAGE}, "
        f"lambda_min = {lam:.4g} kg m^2, rate {rate:.4g} 1/s"
    )
    return n, rule


def build(scenario: Scenario, robot: RobotModel | None = None) -> Built:
    """Everything a run needs, from the scenario. robot: an already loaded robot of the scenario
    (as :func:`load_robot` returns it), to skip loading."""
    robot = robot or load_robot(scenario)
    if robot.model.nq != 2 or robot.model.nv != 2:
        raise InputError(
            f"{robot.urdf_path.name}: a run needs a 2-DoF arm (nq = {robot.model.nq}, nv = {robot.model.nv})"
        )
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
    nominal = load_robot(dataclasses.replace(scenario, robot=dataclasses.replace(scenario.robot, link_mass=())))
    controller = law.build(  # the controller's model is the nominal robot, never the perturbed plant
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
    return Built(robot, plant, controller, reference, q0, dq0, z0, disturbance, period, duration, scenario)


ENGINES = ("pinocchio", "kernels")


def run(scenario: Scenario, *, robot: RobotModel | None = None, engine: str = "pinocchio"):
    """Run the scenario; the record's meta holds it (URDF SHA-256 filled in). A run that stops
    (the error leaves the funnel, a numerical failure, Ctrl-C or SIGTERM) keeps what it computed.

    engine: "pinocchio" (the reference path: Pinocchio's ABA as the plant's rigid-body solve) or
    "kernels" (the planar closed form read off the model, checked against Pinocchio). Both run the
    same compiled loop, law and physics (toolkit.batch); they agree to 1e-12 rad (FTSMC to 1e-9,
    its non-Lipschitz |e'|^(gamma - 1) term), tests/test_engines.py."""
    if engine not in ENGINES:
        raise InputError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    return run_built(build(scenario, robot), engine=engine)


POLL_STEPS = 200
"""choice: a single run checks for Ctrl-C / SIGTERM every 200 control steps (0.2 s at 1 kHz)."""


def run_built(b: Built, *, engine: str = "pinocchio"):
    """Run what :func:`build` made, its scenario in the record's meta (toolkit.batch's compiled loop,
    one run, every sample traced)."""
    import time

    from .batch import simulate_batch
    from .physics import STOP_INITIAL
    from .record import RunRecord
    from .simulate import run_meta, steps_for
    from .study_engine import batch_inputs

    steps_for(b.duration, b.period)  # a bad duration or period in the words of every run
    structure, law, variant, params = batch_inputs([b.scenario])
    if engine == "kernels" and structure.planar is None:
        raise InputError(f"engine 'kernels' needs a planar 2R model ({structure.reason}); use engine 'pinocchio'")
    t0 = time.perf_counter()
    res = simulate_batch(
        structure, params, law, variant, traces=1, trace_runs=[0], threads=1, check_runs=0,
        engine="numba" if engine == "kernels" else "pinocchio", poll=POLL_STEPS,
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
        "kernels: the compiled loop on the planar closed form (checked against Pinocchio)"
        if engine == "kernels"
        else "pinocchio: the compiled loop with Pinocchio's ABA as the rigid-body solve (the reference path)"
    )
    meta["integrator"]["refined_steps"] = int(res.refined_steps[0])
    meta["stop"] = {
        "code": code,
        "reason": res.stop_reason(0),
        "joint": None if res.stop_joint[0] < 0 else int(res.stop_joint[0]) + 1,
        "value": None if not np.isfinite(res.stop_value[0]) else float(res.stop_value[0]),
        "words": words,
    }
    meta["metrics"] = _metrics_meta(res)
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
