"""Shared pieces of the RBF-adaptive sliding-mode controllers (BSMC, SMC, FTSMC)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import InputError
from ..model import RobotModel
from ..rbf import AdaptiveState, RBFNetwork
from ..scenario import AdaptiveGains, describe_params, plain

__all__ = ["AdaptiveRBF", "RBFSlidingMode", "nominal_inertia", "check_positive", "check_choice"]


def check_positive(law: str, **gains) -> None:
    """Raise InputError unless every gain array is finite and positive."""
    for name, v in gains.items():
        if not np.all(np.isfinite(v)) or np.any(np.asarray(v) <= 0):
            raise InputError(f"{law} gain {name} must be positive, got {np.asarray(v).tolist()}")


def check_choice(what: str, value: str, options: tuple[str, ...]) -> str:
    """Return value if it is one of options, else raise InputError."""
    if value not in options:
        raise InputError(f"{what} must be one of {', '.join(repr(o) for o in options)}, got {value!r}")
    return value


def nominal_inertia(robot: RobotModel) -> tuple[np.ndarray, str]:
    """(M_ii at q = 0 [kg m^2], provenance): the M^_i / M_ni of eqs. 27, 37, 39, which the paper
    does not give; the frozen split's local inertia at q̄ = 0 (toolkit.decentralized)."""
    m = robot.model
    M = pin.crba(m, m.createData(), pin.neutral(m))
    return np.diag(M).copy(), "choice: not in the paper; M_ii(q = 0) of the bundled model (frozen split at q̄ = 0)"


class AdaptiveRBF:
    """Per-joint RBF networks plus the W^, sigma^ estimates, advanced by explicit Euler between
    samples: the regressors computed at sample k move the estimates to sample k+1."""

    def __init__(self, gains: AdaptiveGains, n: int = 2):
        self.gains = gains
        self.net = RBFNetwork(gains.design, n)
        self.state = AdaptiveState(
            n, self.net.units, plain(gains.eta_f), plain(gains.eta_f_leak), plain(gains.eta_s), plain(gains.eta_s_leak)
        )
        self._pending = None

    def reset(self):
        self.state.reset()
        self._pending = None

    def advance(self, t: float) -> None:
        """Apply the laws with the regressors of the previous sample over dt = t - t_prev."""
        if self._pending is not None:
            t_prev, phi, r_W, r_s = self._pending
            self.state.step(phi, r_W, r_s, t - t_prev)

    def estimate(self, q, dq) -> tuple[np.ndarray, np.ndarray]:
        """(Phi (n, units), W^T Phi (n,)) at the current sample."""
        phi = self.net.phi(q, dq)
        return phi, self.state.output(phi)

    def remember(self, t, phi, r_W, r_s) -> None:
        self._pending = (t, phi, r_W, r_s)

    def signals(self) -> dict:
        return {"W_norm": np.linalg.norm(self.state.W, axis=1), "sigma_hat": self.state.sigma.copy()}

    def describe(self) -> dict:
        return describe_params(self.gains) | {
            "units_per_joint": self.net.units,
            "initial": "choice: W^(0) = 0, sigma^(0) = 0",
        }


class RBFSlidingMode:
    """What BSMC, SMC and FTSMC share: the adaptive RBF part, the nominal inertia M_n (the paper's
    M^_i / M_ni, a choice), ``reset`` and the ``describe`` layout. ``inertia_key`` names M_n in the
    record's parameters ("M_hat" for BSMC, as in eq. 27)."""

    name = "rbf-smc"
    inertia_key = "M_n"

    def _setup(self, robot: RobotModel, gains, adaptive: AdaptiveGains, M=None) -> None:
        self.gains, self.adaptive = gains, AdaptiveRBF(adaptive)
        if M is None:
            self.M_n, self._M_src = nominal_inertia(robot)
        else:
            self.M_n, self._M_src = np.asarray(M, dtype=float), "choice: user"
        if self.M_n.shape != (2,) or not np.all(np.isfinite(self.M_n)) or np.any(self.M_n <= 0):
            raise InputError(f"{self.inertia_key} must be 2 positive inertias [kg m^2], got {self.M_n}")

    def reset(self) -> None:
        self.adaptive.reset()

    def _describe(self, law: str, **extra) -> dict:
        inertia = {"value": self.M_n.tolist(), "unit": "kg m^2", "source": self._M_src}
        return {
            "name": self.name,
            **extra,
            "law": law,
            "parameters": describe_params(self.gains) | {self.inertia_key: inertia},
            "adaptive": self.adaptive.describe(),
        }
