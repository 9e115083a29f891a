"""PD plus gravity compensation: u = G(q) - Kp (q - q_d) - Kd (dq - dq_d).

Not in the paper: a baseline to exercise the simulator. Default gains by a rule (choice):
per joint a critically damped second-order loop of natural frequency omega_n = 20 rad/s on
the inertia M_ii(0) of the loaded model: Kp = M_ii omega_n^2, Kd = 2 M_ii omega_n.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..model import RobotModel
from ..params import Param
from ..spec import leaf, plain
from .base import Law, col, step

__all__ = ["PDGravity", "PDParams", "LAW"]


@dataclass(frozen=True)
class PDParams:
    """omega_n: natural frequency of the gain rule [rad/s]; kp [N m/rad], kd [N m s/rad]: the
    gains (unset: the critically damped rule on M_ii(q = 0) of the loaded model)."""

    omega_n: Param = leaf(
        Param(20.0, "rad/s", "choice: not in the paper; a baseline loop well inside 1 kHz sampling"),
        "rad/s",
        "scalar",
        "positive",
        "natural frequency of the gain rule",
    )
    kp: tuple | None = leaf(None, "N m/rad", check="positive", optional=True, doc="unset: M_ii(0) omega_n^2")
    kd: tuple | None = leaf(None, "N m s/rad", check="positive", optional=True, doc="unset: 2 M_ii(0) omega_n")


class PDGravity:
    name = "pd"
    signal_names = ("e",)

    def __init__(self, robot: RobotModel, params: PDParams = PDParams()):
        self.model = robot.model
        self.data = self.model.createData()
        omega_n = float(params.omega_n)
        M0 = np.diag(pin.crba(self.model, self.data, pin.neutral(self.model)))
        rule = f"choice: critically damped, omega_n = {omega_n} rad/s on M_ii(0) of {robot.urdf_path.name}"
        self.kp = np.array(plain(params.kp), dtype=float) if params.kp is not None else M0 * omega_n**2
        self.kd = np.array(plain(params.kd), dtype=float) if params.kd is not None else 2 * M0 * omega_n
        self._src = (
            params.kp[0].source if params.kp is not None else rule,
            params.kd[0].source if params.kd is not None else rule,
        )
        self.omega_n = omega_n

    def reset(self) -> None:
        pass

    def describe(self) -> dict:
        return {
            "name": self.name,
            "law": "u = G(q) - Kp (q - q_d) - Kd (dq - dq_d)",
            "parameters": {
                "omega_n": {"value": self.omega_n, "unit": "rad/s", "source": "see kp, kd"},
                "kp": {"value": self.kp.tolist(), "unit": "N m/rad", "source": self._src[0]},
                "kd": {"value": self.kd.tolist(), "unit": "N m s/rad", "source": self._src[1]},
            },
        }


_KP, _KD = col(PDParams, "kp"), col(PDParams, "kd")


def _pd_derive(params, M0):
    """kp = M_ii(0) omega_n^2, kd = 2 M_ii(0) omega_n where unset (the critically damped rule)."""
    w = float(params.omega_n)
    out = {}
    if params.kp is None:
        out["kp"] = M0 * w**2
    if params.kd is None:
        out["kd"] = 2 * M0 * w
    return out


@step
def pd_step(p, variant, t, q, dq, e, de, qd, dqd, ddqd, rho, drho, ddrho, st, u, sig, want, stop):
    """u = G(q) - Kp e - Kd e' (G of the controller's model, added by the run loop)."""
    n = q.shape[0]
    for i in range(n):
        u[i] = -p[_KP * n + i] * e[i] - p[_KD * n + i] * de[i]
        sig[0, i] = e[i]
    return 3  # STEP_PLUS_GRAVITY


LAW = Law(
    name="pd",
    params=PDParams,
    build=lambda robot, params, variant, funnel: PDGravity(robot, params),
    signals=PDGravity.signal_names,
    signal_units=("rad",),
    summary="PD plus gravity compensation (a baseline, not in the paper)",
    step=pd_step,
    derive=_pd_derive,
)
