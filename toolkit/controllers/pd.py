"""PD plus gravity compensation: u = G(q) - Kp (q - q_d) - Kd (dq - dq_d).

Not in the paper: a baseline to exercise the simulator. Default gains by a rule (choice):
per joint a critically damped second-order loop of natural frequency omega_n = 20 rad/s on
the inertia M_ii(0) of the bundled model: Kp = M_ii omega_n^2, Kd = 2 M_ii omega_n.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import InputError
from ..model import RobotModel

__all__ = ["PDGravity"]


class PDGravity:
    name = "pd"
    signal_names = ("e",)

    def __init__(self, robot: RobotModel, kp=None, kd=None, omega_n: float = 20.0):
        self.model = robot.model
        self.data = self.model.createData()
        if not (np.isfinite(omega_n) and omega_n > 0):
            raise InputError(f"PD omega_n must be positive, got {omega_n}")
        M0 = np.diag(pin.crba(self.model, self.data, pin.neutral(self.model)))
        rule = f"choice: critically damped, omega_n = {omega_n} rad/s on M_ii(0)"
        self.kp = np.asarray(kp if kp is not None else M0 * omega_n**2, dtype=float)
        self.kd = np.asarray(kd if kd is not None else 2 * M0 * omega_n, dtype=float)
        self._src = ("choice: user" if kp is not None else rule, "choice: user" if kd is not None else rule)
        for name, g in (("kp", self.kp), ("kd", self.kd)):
            if g.shape != (self.model.nv,) or not np.all(np.isfinite(g)) or np.any(g <= 0):
                raise InputError(f"PD gain {name} must be {self.model.nv} positive numbers, got {g.tolist()}")

    def reset(self) -> None:
        pass

    def control(self, t, q, dq, q_des, dq_des, ddq_des):
        e = q - q_des
        u = pin.computeGeneralizedGravity(self.model, self.data, q) - self.kp * e - self.kd * (dq - dq_des)
        return u, {"e": e}

    def describe(self) -> dict:
        return {
            "name": self.name,
            "law": "u = G(q) - Kp (q - q_d) - Kd (dq - dq_d)",
            "parameters": {
                "kp": {"value": self.kp.tolist(), "unit": "N m/rad", "source": self._src[0]},
                "kd": {"value": self.kd.tolist(), "unit": "N m s/rad", "source": self._src[1]},
            },
        }
