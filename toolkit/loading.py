"""What a scenario's robot and plant are: the URDF loaded (cached while its bytes are the same),
its link masses and gravity set, Table 1's friction scaled, and the substep rule of the plant's
integrator. Shared by the single run (toolkit.runner) and the batch inputs (toolkit.study_engine).
Units: SI (kg, m, kg m^2, N m, s)."""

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
from .scenario import BUNDLED, Scenario

__all__ = [
    "load_robot",
    "set_link_masses",
    "lugre_params",
    "rule_grid",
    "substeps_for",
    "auto_substeps",
    "STABLE_STAGE",
    "MAX_AUTO_SUBSTEPS",
]

MAX_AUTO_SUBSTEPS = 1000
"""choice: the most substeps the stability rule may choose (as plant.integrator.substeps' own cap)."""

STABLE_STAGE = 0.5
"""choice: the largest h * (rate of the stiffest explicit term) a substep may take: well inside
RK4's real stability bound (2.79), and accurate (analyses/bench_simulate.py)."""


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
        set_link_masses(model, robot, dict(scenario.robot.link_mass))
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


def set_link_masses(model: pin.Model, robot: RobotModel, masses: dict) -> None:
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
