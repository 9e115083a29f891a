"""Shared pieces of the RBF-adaptive sliding-mode controllers (BSMC, SMC, FTSMC, log-BLF): the
adaptive gains of eqs. 28-29, the RBF design, the nominal inertia and the common base class.

Reading of the garbled gain list of Section 4 (toolkit/PAPER.md §9): first index = joint;
eta_f, eta_f' the W^ gains of eq. 28; eta_rho, eta_rho' (the paper's names) the sigma^ gains of eq. 29.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..errors import InputError
from ..model import RobotModel
from ..rbf import AdaptiveState, RBFDesign, RBFNetwork
from ..spec import joint, leaf, plain, to_dict

__all__ = [
    "AdaptiveRBF",
    "RBFParams",
    "SigmaParams",
    "RBFSlidingMode",
    "nominal_inertia",
    "S4",
    "check_choice",
]

S4 = "reading: gains of Section 4 (toolkit/PAPER.md §9)"


def check_choice(what: str, value: str, options: tuple[str, ...]) -> str:
    """Return value if it is one of options, else raise InputError."""
    if value not in options:
        raise InputError(f"{what} must be one of {', '.join(repr(o) for o in options)}, got {value!r}")
    return value


def nominal_inertia(robot: RobotModel) -> tuple[np.ndarray, str]:
    """(M_ii at q = 0 [kg m^2], provenance): the M^_i / M_ni of eqs. 27, 37, 39, which the paper
    does not give; the frozen split's local inertia at q̄ = 0 (toolkit.decentralized), computed
    from the model actually loaded."""
    m = robot.model
    M = pin.crba(m, m.createData(), pin.neutral(m))
    return (
        np.diag(M).copy(),
        f"choice: not in the paper; M_ii(q = 0) of the loaded model {robot.urdf_path.name} "
        f"(sha256 {robot.urdf_sha256[:12]}), the frozen split at q̄ = 0",
    )


@dataclass(frozen=True)
class RBFParams:
    """What every RBF-adaptive law takes: the W^ law of eq. 28 and the network, and the nominal
    inertia. eta_f: Gamma_f = diag(eta_f) [1]; eta_f_leak: eta'_f [1]; rbf: the networks;
    M_n: nominal inertia M^_i / M_ni [kg m^2] (None: M_ii(q = 0) of the loaded model)."""

    eta_f: tuple = leaf(joint(1.0, "1", f"{S4}: eta_f12 = eta_f22 = 1"), "1", check="positive", doc="Gamma_f of eq. 28")
    eta_f_leak: tuple = leaf(
        joint((0.01, 0.1), "1", f"{S4}: eta'_f12 = 0.01, eta'_f22 = 0.1"),
        "1",
        check="nonnegative",
        doc="leakage eta'_f of eq. 28",
    )
    rbf: RBFDesign = field(default_factory=RBFDesign)
    M_n: tuple | None = leaf(
        None,
        "kg m^2",
        check="positive",
        optional=True,
        doc="nominal inertia M^_i (eq. 27) / M_ni (eqs. 35, 39); unset: M_ii(q = 0) of the loaded model",
    )


@dataclass(frozen=True)
class SigmaParams(RBFParams):
    """RBFParams plus the sigma^ law of eq. 29: eta_s = eta_sigma [1], eta_s_leak = eta'_sigma [1]."""

    eta_s: tuple = leaf(
        joint(0.1, "1", f"{S4}: eta_rho12 = eta_rho22 = 0.1"), "1", check="positive", doc="eta_sigma of eq. 29"
    )
    eta_s_leak: tuple = leaf(
        joint(0.001, "1", f"{S4}: eta'_rho12 = eta'_rho22 = 0.001"),
        "1",
        check="nonnegative",
        doc="leakage eta'_sigma of eq. 29",
    )


class AdaptiveRBF:
    """Per-joint RBF networks plus the W^, sigma^ estimates, advanced by explicit Euler between
    samples: the regressors computed at sample k move the estimates to sample k+1."""

    def __init__(self, params: RBFParams, n: int = 2):
        self.net = RBFNetwork(params.rbf, n)
        self.has_sigma = isinstance(params, SigmaParams)
        zero = [0.0] * n
        self.state = AdaptiveState(
            n,
            self.net.units,
            plain(params.eta_f),
            plain(params.eta_f_leak),
            plain(params.eta_s) if self.has_sigma else zero,
            plain(params.eta_s_leak) if self.has_sigma else zero,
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
        W = self.state.W
        out = {"W_norm": np.sqrt(np.add.reduce(W * W, axis=1))}  # what np.linalg.norm(W, axis=1) computes
        if self.has_sigma:
            out["sigma_hat"] = self.state.sigma.copy()
        return out


class RBFSlidingMode:
    """What the RBF-adaptive laws share: the adaptive RBF part, the nominal inertia M_n (the
    paper's M^_i / M_ni, a choice unless given), ``reset`` and ``describe``. A subclass sets
    ``name``, ``variant_key`` (None, "reading" or "form"), ``signal_names`` and ``law``."""

    name = "rbf-smc"
    law = ""
    variant_key: str | None = None

    def _setup(self, robot: RobotModel, params: RBFParams, variant=None, variants=()) -> None:
        self.params = params
        if self.variant_key is not None:
            self.variant = check_choice(f"{self.name} {self.variant_key}", variant, variants)
        self.adaptive = AdaptiveRBF(params)
        if params.M_n is None:
            self.M_n, self._M_src = nominal_inertia(robot)
        else:
            self.M_n, self._M_src = np.array(plain(params.M_n), dtype=float), params.M_n[0].source
        if self.M_n.shape != (2,) or not np.all(np.isfinite(self.M_n)) or np.any(self.M_n <= 0):
            raise InputError(f"M_n must be 2 positive inertias [kg m^2], got {self.M_n}")

    def reset(self) -> None:
        self.adaptive.reset()

    def describe(self) -> dict:
        inertia = {"value": self.M_n.tolist(), "unit": "kg m^2", "source": self._M_src}
        out = {"name": self.name, "law": self.law, "parameters": to_dict(self.params) | {"M_n": inertia}}
        if self.variant_key is not None:
            out[self.variant_key] = self.variant
        out["adaptive"] = {"units_per_joint": self.adaptive.net.units, "initial": "choice: W^(0) = 0, sigma^(0) = 0"}
        return out
