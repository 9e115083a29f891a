"""The plant of eq. 1: Pinocchio forward dynamics of a loaded URDF, LuGre friction and an
optional disturbance torque,

    M(q) q'' + C(q, q') q' + G(q) + F_f(q', z) + F_d(t) = u,     z' = LuGre bristle dynamics.

State (q [rad], dq [rad/s], z [rad]). This class describes the plant (robot, friction,
integrator settings); the one implementation of its step is compiled (the run loop of
toolkit/batch/_loop.py, also called alone by :func:`toolkit.simulate.step_plant`). It advances the
state over one control period with u and F_d held (zero-order hold). The scheme of one (sub)step
of length h:

1. **bristles**: z over the step solved exactly for a frozen rate v (z' = v - a z,
   a = sigma0 |v| / g(v)): z(h) = z_ss + (z0 - z_ss) e^(-a h), z_ss = v / a. The bristle
   torque sigma0 z + sigma1 z' is replaced by its exact average over the step,
   sigma0 z_mean + sigma1 (z(h) - z0) / h. Stable at any h, however stiff z is.
2. **rigid body**: classical RK4 of (q, dq) with that bristle torque held and the viscous
   term sigma2 dq evaluated at each stage; accelerations by Pinocchio's ABA.
3. **refinement**: the frozen rate is taken at the step's start (predictor). Where the rate is
   small or changes sign in the step (start from rest, velocity reversals, stick-slip), or the
   rate changes by more than a fraction of itself, the step is redone as ``refine`` substeps,
   each with the frozen rate at the substep's midpoint from the predictor (corrector).

:meth:`Plant.rhs` is the full ODE (z included) for a stiff reference integrator.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pinocchio as pin

from .errors import ModelStructureError
from .friction import LuGre
from .model import RobotModel

__all__ = ["Plant", "IntegratorSettings"]


@dataclass(frozen=True)
class IntegratorSettings:
    """substeps: plain substeps per sample period; refine: substeps of a refined step;
    v_small [rad/s]: a rate below which a step is refined; dv_rel: a relative change of rate
    in one step above which it is refined. Defaults (choice): measured against the Radau
    reference by ``analyses/bench_simulate.py``."""

    substeps: int = 1
    refine: int = 2
    v_small: float = 0.02
    dv_rel: float = 0.25

    def as_dict(self) -> dict:
        d = asdict(self)
        d["units"] = {"v_small": "rad/s"}
        return d


class Plant:
    """robot: the model; friction: :class:`LuGre` or None; gravity: False zeroes the model's
    gravity (for energy tests); settings: :class:`IntegratorSettings`; gravity_compensation: True
    adds G(q_k) of the plant's model, at the state of the step's start, to the held torque u
    (compensation outside the controller; the caller records u without it)."""

    def __init__(
        self,
        robot: RobotModel,
        friction: LuGre | None = None,
        gravity: bool = True,
        settings: IntegratorSettings | None = None,
        substeps_rule: str = "choice: default IntegratorSettings",
        gravity_compensation: bool = False,
    ):
        self.gravity_compensation = bool(gravity_compensation)
        self.robot = robot
        self.model = pin.Model(robot.model)
        if not gravity:
            self.model.gravity = pin.Motion.Zero()
        self.data = self.model.createData()
        self.friction = friction
        self.settings = settings or IntegratorSettings()
        self.substeps_rule = substeps_rule
        self.n = self.model.nv
        if self.model.nq != self.n or not 1 <= self.n <= 12:
            raise ModelStructureError(
                f"the plant integrates 1-12 revolute joints; {robot.urdf_path.name} has nq = {self.model.nq}, "
                f"nv = {self.n}"
            )
        self.refined_steps = 0  # counted by toolkit.simulate.step_plant

    # -- full ODE (reference integrators, tests) -------------------------------------------------
    def friction_torque(self, dq: np.ndarray, z: np.ndarray) -> np.ndarray:
        """F_f(dq, z) [N m] (zero without friction)."""
        if self.friction is None:
            return np.zeros(self.n)
        return self.friction.force(dq, z)

    def acceleration(self, q, dq, z, u, d) -> np.ndarray:
        """q'' = ABA(q, dq, u - F_f - F_d) [rad/s^2]."""
        return pin.aba(self.model, self.data, q, dq, u - self.friction_torque(dq, z) - d)

    def rhs(self, x: np.ndarray, u: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Full ODE x' for x = (q, dq, z) (3n,), torque u and disturbance d [N m] held."""
        n = self.n
        q, dq, z = x[:n], x[n : 2 * n], x[2 * n :]
        zd = self.friction.z_dot(dq, z) if self.friction is not None else np.zeros(n)
        return np.concatenate([dq, self.acceleration(q, dq, z, u, d), zd])

    def describe(self) -> dict:
        return {
            "urdf": str(self.robot.urdf_path),
            "urdf_sha256": self.robot.urdf_sha256,
            "gravity": [float(x) for x in self.model.gravity.linear],
            "gravity_unit": "m/s^2",
            "friction": self.friction.params.as_dict() if self.friction is not None else None,
            "substeps_rule": self.substeps_rule,
            "gravity_compensation": "G(q_k) added to the held u outside the controller; recorded u excludes it"
            if self.gravity_compensation
            else None,
            "equation": "M q'' + C q' + G + F_f + F_d = u (paper: eq. 1)",
        }
