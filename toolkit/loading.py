"""What a scenario's robot and plant are: the URDF loaded (cached while its bytes are the same),
its link masses and gravity set, Table 1's friction scaled, and the substep rule of the plant's
integrator. Shared by the single run (toolkit.runner) and the batch inputs (toolkit.study_engine).
Units: SI (kg, m, kg m^2, N m, s)."""

from __future__ import annotations

import dataclasses
import math
import stat
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import InputError
from .friction import LuGre, LuGreParams
from .model import RobotModel, load_model, require_serial_chain
from .params import Param
from .scenario import BUNDLED, Scenario

__all__ = [
    "load_robot",
    "fit_to_robot",
    "reference_offset",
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


def lock_pairs(scenario) -> tuple:
    """The scenario's robot.lock as ((joint, position [rad]), ...): another lock is another arm."""
    return tuple((k, float(p.value)) for k, p in scenario.robot.lock)


def urdf_file(scenario) -> Path | None:
    """The scenario's URDF file (None: the bundled Scorbot's)."""
    urdf = scenario.robot.urdf.value
    return None if urdf == BUNDLED else Path(urdf)


def robot_identity(scenario) -> tuple:
    """What the scenario's arm depends on besides its masses and gravity: the URDF (its path and
    the digest of its bytes, :func:`file_digest`: an edited file is another arm) and the locks."""
    from .model import bundled_urdf

    path = urdf_file(scenario)
    return (scenario.robot.urdf.value, file_digest(bundled_urdf() if path is None else path), lock_pairs(scenario))


def load_robot(scenario: Scenario, geometry: bool = False) -> RobotModel:
    """The scenario's robot: its URDF (checked against the recorded SHA-256) with the joints of
    ``robot.lock`` held fixed, its link masses and gravity."""
    robot = _load_cached(urdf_file(scenario), geometry, lock_pairs(scenario))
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
_DIGESTS: dict = {}  # (path, device, inode, size, mtime, ctime) -> (resolved path, SHA-256 of the bytes)


def file_digest(p: Path) -> tuple[str, str] | None:
    """(resolved path, SHA-256 of the bytes) of a regular file of at most 8 MiB, else None. The
    file's identity and times stand for its bytes (a write changes st_mtime_ns and st_ctime_ns)
    once they are older than the clock's granularity can hide: a file changed in the last 2 s is
    read and hashed again."""
    import hashlib

    try:
        st = p.stat()
        if not (stat.S_ISREG(st.st_mode) and st.st_size <= 8 * 2**20):
            return None
        ident = (str(p), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
        digest = _DIGESTS.get(ident)
        if digest is None:
            digest = (str(p.resolve()), hashlib.sha256(p.read_bytes()).hexdigest())
            if max(st.st_mtime_ns, st.st_ctime_ns) < time.time_ns() - 2_000_000_000:
                if len(_DIGESTS) > 64:
                    _DIGESTS.clear()
                _DIGESTS[ident] = digest
        return digest
    except OSError:
        return None  # load_model reports the problem


def _load_cached(path: Path | None, geometry: bool, lock: tuple = ()) -> RobotModel:
    """load_model of a serial chain of 1-12 revolute joints (after ``lock``: (joint, position)
    pairs), reused while the file's bytes are the same (keyed by the resolved path, the SHA-256 of
    its bytes and the locks: an edited file is loaded and checked again)."""
    from .model import bundled_urdf

    p = bundled_urdf() if path is None else path
    digest = file_digest(p)
    key = None if digest is None else (*digest, geometry, lock)
    if key is not None and key in _LOADED:
        return _LOADED[key]
    robot = load_model(path, geometry=geometry, lock=dict(lock) or None, chain=True)
    require_serial_chain(robot)  # a prismatic joint would be written in rad and N m
    if key is not None and key[1] == robot.urdf_sha256:
        if len(_LOADED) > 16:
            _LOADED.clear()
        _LOADED[key] = robot
    return robot


def reference_offset(robot: RobotModel, amplitude, margin) -> np.ndarray:
    """The default offset of q_d per joint [rad] on an arm other than the Scorbot: 0 where the sine
    and the funnel around it stay inside the joint's limits (0 within [lower + m, upper - m],
    m = amplitude + margin [rad]), else the middle of the limits (choice)."""
    lo, hi = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
    m = np.asarray(amplitude, dtype=float) + np.asarray(margin, dtype=float)
    inside = ~(np.isfinite(lo) & (lo + m > 0.0)) & ~(np.isfinite(hi) & (hi - m < 0.0))
    mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
    return np.where(inside, 0.0, mid)


OFFSET_RULE = (
    "choice: 0 where q_d and the funnel stay inside the joint's limits, else their middle "
    "(toolkit.loading.reference_offset)"
)
NO_FRICTION = "choice: no friction on an arm the paper's Table 1 is not for (set plant.friction.model to use it)"


def _joint_leaves(obj, prefix: str):
    from .spec import keys

    for key, info, v in keys(obj, prefix):
        if info.kind == "joint" and isinstance(v, tuple):
            yield key, v


def fit_to_robot(scenario: Scenario, robot: RobotModel) -> Scenario:
    """The scenario with every per-joint value for the n joints of ``robot``: n values are kept; one
    value is every joint's; on n != 2 joints, two values left at the default (or equal) follow
    :data:`toolkit.spec.EXTEND_RULE`, the default reference offset :data:`OFFSET_RULE` (the initial
    angles keep their offset from it), and the default LuGre friction is off (:data:`NO_FRICTION`);
    the provenance says so. Any other count is refused with one line."""
    from .controllers import LAWS
    from .funnel import Funnel
    from .scenario import InitialSpec, PlantSpec, ReferenceSpec
    from .spec import EXTEND_RULE, extend_joints, get_leaf, put_leaf

    n = robot.model.nv
    where = robot.urdf_path.name if robot.urdf_path else "the model"
    law = LAWS[scenario.controller_name.value]
    defaults = {
        "reference": ReferenceSpec(),
        "initial": InitialSpec(),
        "funnel": Funnel(),
        "plant": PlantSpec(),
        "controller": law.params(),
    }
    changed: dict[str, dict] = {h: {} for h in defaults}
    for head, default in defaults.items():
        obj = getattr(scenario, head)
        if obj is None:
            continue
        for key, v in _joint_leaves(obj, ""):
            if len(v) == n:
                continue
            try:
                d = get_leaf(default, key)
            except KeyError:
                d = None
            same = isinstance(d, tuple) and [float(p) for p in d] == [float(p) for p in v]
            if len(v) == 1 or (n != 2 and len(v) == 2 and (same or float(v[0]) == float(v[1]))):
                vals = extend_joints([float(p) for p in v], n)
                srcs = extend_joints([p.source for p in v], n)
                note = "" if len(v) == 1 else f"; for {n} joints: {EXTEND_RULE}"
                changed[head][key] = tuple(Param(x, v[0].unit, src + note) for x, src in zip(vals, srcs, strict=True))
            else:
                raise InputError(f"{head}.{key}: {len(v)} values for an arm of {n} joints ({where})")
    sc = scenario
    if n != 2:
        ref, init = sc.reference, sc.initial
        if [float(p) for p in ref.offset] == [float(p) for p in ReferenceSpec().offset]:
            amp = [float(p) for p in changed["reference"].get("amplitude", ref.amplitude)]
            r0 = [float(p) for p in changed["funnel"].get("rho_0", sc.funnel.rho_0)]
            off = reference_offset(robot, extend_joints(amp, n), extend_joints(r0, n))
            changed["reference"]["offset"] = tuple(Param(float(x), "rad", OFFSET_RULE) for x in off)
            q = changed["initial"].get("q", init.q)
            if [float(p) for p in init.q] == [float(p) for p in InitialSpec().q] and len(q) == n:
                changed["initial"]["q"] = tuple(
                    Param(float(p) + float(o), "rad", f"{p.source}; plus the offset of q_d ({OFFSET_RULE})")
                    for p, o in zip(q, off, strict=True)
                )
        fm = sc.plant.friction.model
        if fm.value == PlantSpec().friction.model.value and fm.source == PlantSpec().friction.model.source:
            changed["plant"]["friction.model"] = Param("none", fm.unit, NO_FRICTION)
    for head, keys_ in changed.items():
        if not keys_:
            continue
        obj = getattr(sc, head)
        if head == "funnel":  # one replace: the funnel checks its three leaves together
            obj = dataclasses.replace(obj, **keys_)
        else:
            for key, val in keys_.items():
                obj = put_leaf(obj, key, val)
        sc = dataclasses.replace(sc, **{head: obj})
    return sc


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
    lam = _lambda_min(robot)
    n, rate = substeps_for(lam, friction.s0, friction.s1, friction.s2, period)
    rule = (
        f"choice: h * max((sigma1 + sigma2) / lambda_min, sqrt(sigma0 / lambda_min)) <= {STABLE_STAGE}, "
        f"lambda_min = {lam:.4g} kg m^2, rate {rate:.4g} 1/s"
    )
    return n, rule


_LAMBDAS: dict = {}


def _lambda_min(robot: RobotModel) -> float:
    """The lightest inertia [kg m^2] of M(q) over the substep rule's configurations (see
    :func:`auto_substeps`), reused for a model with the same file, joint placements, inertias
    and limits."""
    m = robot.model
    key = (
        robot.urdf_sha256,
        m.nv,
        b"".join(np.asarray(m.jointPlacements[j].homogeneous).tobytes() for j in range(1, m.njoints)),
        b"".join(np.asarray(m.inertias[j].toDynamicParameters()).tobytes() for j in range(1, m.njoints)),
        np.asarray(robot.lower, dtype=float).tobytes(),
        np.asarray(robot.upper, dtype=float).tobytes(),
    )
    if key in _LAMBDAS:
        return _LAMBDAS[key]
    d = m.createData()
    if m.nv == 2:
        g1, g2 = rule_grid(robot)
        Qs = [np.array([a, b]) for a in g1 for b in g2]
    else:  # choice: 256 seeded configurations inside the limits, joint 1 at its middle (M does not depend on it)
        ranged = np.isfinite(robot.lower) & np.isfinite(robot.upper) & (robot.upper > robot.lower)
        lo, hi = np.where(ranged, robot.lower, -np.pi), np.where(ranged, robot.upper, np.pi)
        Qs = np.random.default_rng(0).uniform(lo, hi, size=(256, m.nv))
        Qs[:, 0] = 0.5 * (lo[0] + hi[0])
    Ms = np.array([pin.crba(m, d, np.asarray(qq)) for qq in Qs])
    Ms = np.triu(Ms) + np.swapaxes(np.triu(Ms, 1), 1, 2)
    lam = float(np.linalg.eigvalsh(Ms)[:, 0].min())
    if not lam > 0:
        raise InputError(
            f"the mass matrix of {robot.urdf_path.name} is singular in the joint range (lambda_min {lam:.3g})"
        )
    if len(_LAMBDAS) > 256:
        _LAMBDAS.clear()
    _LAMBDAS[key] = lam
    return lam
