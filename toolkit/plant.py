"""The plant of eq. 1: Pinocchio forward dynamics of a loaded URDF, LuGre friction and an
optional disturbance torque,

    M(q) q'' + C(q, q') q' + G(q) + F_f(q', z) + F_d(t) = u,     z' = LuGre bristle dynamics.

State (q [rad], dq [rad/s], z [rad]). :meth:`Plant.step` advances it over one control period
with u and F_d held (zero-order hold). The scheme of one (sub)step of length h:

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
from .friction import LuGre, bristle_step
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
        if self.n != 2:
            raise ModelStructureError(f"the plant integrates 2-DoF arms; {robot.urdf_path.name} has {self.n} DoF")
        self._qb, self._vb, self._tb = np.zeros(self.n), np.zeros(self.n), np.zeros(self.n)
        self._fp = friction.joint_params if friction is not None else None
        self._s2 = [p[5] for p in self._fp] if friction is not None else [0.0] * self.n
        self.refined_steps = 0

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

    # -- the stepper (hot path: 2 joints unrolled in Python floats, ABA through reused buffers) ----
    def _aba(self, q0, q1, v0, v1, t0, t1):
        qb, vb, tb = self._qb, self._vb, self._tb
        qb[0] = q0
        qb[1] = q1
        vb[0] = v0
        vb[1] = v1
        tb[0] = t0
        tb[1] = t1
        return pin.aba(self.model, self.data, qb, vb, tb).tolist()

    def _substep(self, q, v, z, ud, h, vf):
        """One substep of length h [s] with bristle rates frozen at vf; lists in, lists out."""
        q0, q1 = q
        v0, v1 = v
        if self._fp is not None:
            F0, z0 = bristle_step(self._fp[0], vf[0], z[0], h)
            F1, z1 = bristle_step(self._fp[1], vf[1], z[1], h)
        else:
            F0 = F1 = 0.0
            z0, z1 = z
        c0, c1 = self._s2
        t0, t1 = ud[0] - F0, ud[1] - F1
        hh = 0.5 * h
        a0, a1 = self._aba(q0, q1, v0, v1, t0 - c0 * v0, t1 - c1 * v1)
        w0, w1 = v0 + hh * a0, v1 + hh * a1
        b0, b1 = self._aba(q0 + hh * v0, q1 + hh * v1, w0, w1, t0 - c0 * w0, t1 - c1 * w1)
        x0, x1 = v0 + hh * b0, v1 + hh * b1
        c_0, c_1 = self._aba(q0 + hh * w0, q1 + hh * w1, x0, x1, t0 - c0 * x0, t1 - c1 * x1)
        y0, y1 = v0 + h * c_0, v1 + h * c_1
        d0, d1 = self._aba(q0 + h * x0, q1 + h * x1, y0, y1, t0 - c0 * y0, t1 - c1 * y1)
        h6 = h / 6.0
        return (
            [q0 + h6 * (v0 + 2.0 * (w0 + x0) + y0), q1 + h6 * (v1 + 2.0 * (w1 + x1) + y1)],
            [v0 + h6 * (a0 + 2.0 * (b0 + c_0) + d0), v1 + h6 * (a1 + 2.0 * (b1 + c_1) + d1)],
            [z0, z1],
        )

    def _needs_refine(self, v0, v1) -> bool:
        st = self.settings
        for a, b in zip(v0, v1, strict=True):
            if a * b <= 0.0 or min(abs(a), abs(b)) < st.v_small or abs(b - a) > st.dv_rel * abs(a):
                return True
        return False

    def step(self, q, dq, z, u, d, period: float):
        """Advance (q, dq, z) (sequences of 2 floats) by ``period`` [s] with u, d [N m] held.
        Returns lists (q, dq, z)."""
        st = self.settings
        ud = (float(u[0]) - float(d[0]), float(u[1]) - float(d[1]))
        if self.gravity_compensation:  # G(q_k) held over the step, outside the controller
            G = pin.computeGeneralizedGravity(self.model, self.data, np.array([float(q[0]), float(q[1])]))
            ud = (ud[0] + float(G[0]), ud[1] + float(G[1]))
        q, dq, z = [float(q[0]), float(q[1])], [float(dq[0]), float(dq[1])], [float(z[0]), float(z[1])]
        h = period / st.substeps
        for _ in range(st.substeps):
            q1, v1, z1 = self._substep(q, dq, z, ud, h, dq)
            if self._fp is not None and st.refine > 1 and self._needs_refine(dq, v1):
                self.refined_steps += 1
                hr = h / st.refine
                qr, vr, zr = q, dq, z
                for j in range(st.refine):
                    s = (j + 0.5) / st.refine  # predictor rate at the substep's midpoint
                    vmid = (dq[0] + s * (v1[0] - dq[0]), dq[1] + s * (v1[1] - dq[1]))
                    qr, vr, zr = self._substep(qr, vr, zr, ud, hr, vmid)
                q1, v1, z1 = qr, vr, zr
            q, dq, z = q1, v1, z1
        return q, dq, z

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
