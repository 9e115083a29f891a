"""The known-model law (paper: eq. 20), used as a test oracle.

With the model known exactly, eq. 20 is u_i = M_i [-F_Lambda_i - k_i rho_i s_i - Theta_i + q_di''
- g_i rho_i sgn(s_i)] and gives s_i' = -k_i s_i - g_i sgn(s_i) (eq. 21). Since F_Lambda contains
the coupling R_i (and so the other joints' accelerations), the exact law is computed centrally:
the joint accelerations that eq. 16 needs for eq. 21,

    q_i'' = q_di'' - Theta_i - Lambda_i + rho_i (-k_i s_i - g_i sgn(s_i)),

are turned into torques by Pinocchio's inverse dynamics (RNEA) of the plant's model. Exact
for a frictionless, undisturbed plant at the sample instants (the torque is then held).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..funnel import PAPER_FUNNEL, Funnel, transform
from ..model import RobotModel

__all__ = ["KnownModel"]


class KnownModel:
    name = "known_model"
    signal_names = ("e", "xi", "s", "rho", "ds_target")

    def __init__(self, robot: RobotModel, c=(70.0, 50.0), k=(70.0, 50.0), g=(1.0, 1.0), funnel: Funnel = PAPER_FUNNEL):
        self.model = robot.model
        self.data = self.model.createData()
        self.c, self.k, self.g = (np.asarray(x, dtype=float) for x in (c, k, g))
        self.funnel = funnel

    def reset(self):
        pass

    def control(self, t, q, dq, q_des, dq_des, ddq_des):
        rho, drho, ddrho = self.funnel(t)
        e, de = q - q_des, dq - dq_des
        xi, dxi, s, theta, lam = transform(e, de, rho, drho, ddrho, self.c)
        ds = -self.k * s - self.g * np.sign(s)
        ddq = ddq_des - theta - lam + rho * ds
        u = pin.rnea(self.model, self.data, q, dq, ddq)
        return u, {"e": e, "xi": xi, "s": s, "rho": rho, "ds_target": ds}

    def describe(self) -> dict:
        return {
            "name": self.name,
            "law": "eq. 20 with the exact model (computed-torque form)",
            "parameters": {
                "c": {"value": self.c.tolist(), "unit": "1/s", "source": "test oracle"},
                "k": {"value": self.k.tolist(), "unit": "1/s", "source": "test oracle"},
                "g": {"value": self.g.tolist(), "unit": "1/s^2", "source": "test oracle"},
            },
        }
