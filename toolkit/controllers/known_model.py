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

from dataclasses import dataclass

import numpy as np

from ..funnel import PAPER_FUNNEL, Funnel
from ..model import RobotModel
from ..physics import sgn
from ..spec import joint, leaf, plain
from .base import Law, col, step

__all__ = ["KnownModel", "KnownModelParams", "LAW"]

_ORACLE = "choice: test oracle (not the paper's experiment)"


@dataclass(frozen=True)
class KnownModelParams:
    """c: surface slope of eq. 9 [1/s]; k: gain of -k s in eq. 21 [1/s]; g: gain of -g sgn(s) in
    eq. 21 [1/s^2]."""

    c: tuple = leaf(joint((70.0, 50.0), "1/s", _ORACLE), "1/s", check="positive", doc="surface slope c_i of eq. 9")
    k: tuple = leaf(joint((70.0, 50.0), "1/s", _ORACLE), "1/s", check="positive", doc="gain of -k s (eq. 21)")
    g: tuple = leaf(joint(1.0, "1/s^2", _ORACLE), "1/s^2", check="nonnegative", doc="gain of -g sgn(s) (eq. 21)")


class KnownModel:
    name = "known_model"
    signal_names = ("e", "xi", "s", "rho", "ds_target")

    def __init__(self, robot: RobotModel, params: KnownModelParams = KnownModelParams(), funnel: Funnel = PAPER_FUNNEL):
        self.model = robot.model
        self.data = self.model.createData()
        self.params = params
        self.c, self.k, self.g = (np.array(plain(x), dtype=float) for x in (params.c, params.k, params.g))
        self.funnel = funnel

    def reset(self):
        pass

    def describe(self) -> dict:
        from ..spec import to_dict

        return {
            "name": self.name,
            "law": "eq. 20 with the exact model (computed-torque form)",
            "parameters": to_dict(self.params),
        }


_C, _K, _G = (col(KnownModelParams, k) for k in ("c", "k", "g"))


@step
def known_model_step(p, variant, t, q, dq, e, de, qd, dqd, ddqd, rho, drho, ddrho, st, u, sig, want, stop):
    """Eq. 20 in computed-torque form: the accelerations of eq. 21 through the controller's
    inverse model (RNEA)."""
    n = q.shape[0]
    for i in range(n):
        c = p[_C * n + i]
        xi = e[i] / rho[i]
        dxi = (de[i] - xi * drho[i]) / rho[i]
        s = c * xi + dxi
        theta = c * (de[i] - xi * drho[i])
        lam = -(dxi * drho[i] + xi * ddrho[i]) - (de[i] * drho[i] - xi * drho[i] * drho[i]) / rho[i]
        ds = -p[_K * n + i] * s - p[_G * n + i] * sgn(s)
        u[i] = ddqd[i] - theta - lam + rho[i] * ds
        sig[0, i], sig[1, i], sig[2, i], sig[3, i], sig[4, i] = e[i], xi, s, rho[i], ds
    return 2  # STEP_ACCEL


LAW = Law(
    name="known_model",
    params=KnownModelParams,
    build=lambda robot, params, variant, funnel: KnownModel(robot, params, funnel),
    signals=KnownModel.signal_names,
    signal_units=("rad", "1", "1/s", "rad", "1/s^2"),
    step=known_model_step,
    summary="eq. 20 with the exact model (an oracle: exact for a frictionless plant)",
    uses_funnel=True,
)
