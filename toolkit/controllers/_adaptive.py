"""Shared pieces of the RBF-adaptive sliding-mode controllers (BSMC, SMC, FTSMC, log-BLF): the
adaptive gains of eqs. 28-29, the RBF design, the nominal inertia and the common base class.

Reading of the garbled gain list of Section 4 (toolkit/PAPER.md §9): first index = joint;
eta_f, eta_f' the W^ gains of eq. 28; eta_rho, eta_rho' (the paper's names) the sigma^ gains of eq. 29.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numba import njit

from ..errors import InputError
from ..model import RobotModel
from ..rbf import RBFDesign
from ..spec import extend_joints, joint, leaf, plain, to_dict

__all__ = [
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


def params_grid(params) -> int:
    """The lattice points per input axis of an RBF law's parameters."""
    return int(params.rbf.grid.value)


class RBFSlidingMode:
    """What the RBF-adaptive laws share for the record: the nominal inertia M_n (the paper's M^_i /
    M_ni, a choice unless given, from the controller's model) and ``describe``. A subclass sets
    ``name``, ``variant_key`` (None, "reading" or "form"), ``signal_names`` and ``law``."""

    name = "rbf-smc"
    law = ""
    variant_key: str | None = None

    def _setup(self, robot: RobotModel, params: RBFParams, variant=None, variants=()) -> None:
        self.params = params
        if self.variant_key is not None:
            self.variant = check_choice(f"{self.name} {self.variant_key}", variant, variants)
        if params.M_n is None:
            self.M_n, self._M_src = nominal_inertia(robot)
        else:
            self.M_n, self._M_src = np.array(plain(params.M_n), dtype=float), params.M_n[0].source
        n = robot.model.nv
        if self.M_n.shape == (2,) and n != 2 and params.M_n is not None:
            self.M_n = np.array(extend_joints(self.M_n.tolist(), n))
        if self.M_n.shape != (n,) or not np.all(np.isfinite(self.M_n)) or np.any(self.M_n <= 0):
            raise InputError(f"M_n must be {n} positive inertias [kg m^2], got {self.M_n}")

    def describe(self) -> dict:
        inertia = {"value": self.M_n.tolist(), "unit": "kg m^2", "source": self._M_src}
        out = {"name": self.name, "law": self.law, "parameters": to_dict(self.params) | {"M_n": inertia}}
        if self.variant_key is not None:
            out[self.variant_key] = self.variant
        units = int(params_grid(self.params)) ** 2
        out["adaptive"] = {"units_per_joint": units, "initial": "choice: W^(0) = 0, sigma^(0) = 0"}
        return out


# -- the compiled adaptive part (eqs. 11-12, 28-29), shared by the RBF laws' steps -------------------
# One flat state vector (float64; no views or tuples in the hot loop, which would cost reference
# counts per step), for n joints and a grid x grid lattice (U = grid^2 units):
#   [0] grid, [1] 1 / (2 width^2), [2 : 2+G] the lattice's axis values, then at b = 2 + G:
#   [b] pending (1: the previous sample's regressors wait), [b+1] t_prev [s], sigma^ (n),
#   r_W (n), r_s (n), W^ (n U), per-axis Gaussians of Phi (2 n G).


def rbf_state(params, n: int) -> np.ndarray:
    """The initial state of an RBF law: W^(0) = 0, sigma^(0) = 0 (choice, not in the paper)."""
    G = int(params.rbf.grid.value)
    U = G * G
    head = [float(G), 1.0 / (2.0 * params.rbf.width**2)] + np.linspace(-1.0, 1.0, G).tolist()
    return np.concatenate([np.array(head), np.zeros(2 + 3 * n + n * U + 2 * n * G)])


@njit(cache=False)
def rbf_init(st0, n):
    """The working state: a copy of the state vector."""
    return st0.copy()


@njit(cache=False, inline="always")
def rbf_advance(st, n, t, p, ef, efl, es, esl):
    """Explicit Euler of eqs. 28-29 over dt = t - t_prev [s] with the previous sample's regressors
    (in place; Phi_i of the previous sample from its per-axis Gaussians); ef, efl, es, esl: the leaf
    indices of Gamma_f, eta'_f, eta_sigma, eta'_sigma in p (es < 0: the law has no sigma^)."""
    G = int(st[0])
    U = G * G
    b = 2 + G
    if st[b] == 0.0:
        return
    dt = t - st[b + 1]
    sg, rW, rS = b + 2, b + 2 + n, b + 2 + 2 * n
    W = b + 2 + 3 * n
    ex = W + n * U
    for i in range(n):
        a = dt * p[ef * n + i]
        lk = p[efl * n + i]
        r = st[rW + i]
        e0, e1, w0 = ex + 2 * i * G, ex + (2 * i + 1) * G, W + i * U
        for ia in range(G):
            xa = st[e0 + ia]
            for ib in range(G):
                j = w0 + ia * G + ib
                w = st[j]
                st[j] = w + a * (r * (xa * st[e1 + ib]) - lk * w)
    if es >= 0:
        for i in range(n):
            st[sg + i] = st[sg + i] + dt * p[es * n + i] * (st[rS + i] - p[esl * n + i] * st[sg + i])


@njit(cache=False, inline="always")
def rbf_estimate(st, n, q, dq, qs, dqs, sig, row):
    """Phi_i(X_i) (eqs. 11-12, kept as its per-axis Gaussians) and F_i = W^_i^T Phi_i into
    sig[row, i]; X_i = (q_i / q_scale, dq_i / dq_scale). The Gaussian of the lattice unit (a, b) is
    exp(-da^2 k) exp(-db^2 k) (2 grid exponentials per joint instead of grid^2; a few ulp from
    exp(-(da^2 + db^2) k))."""
    G = int(st[0])
    U = G * G
    k = st[1]
    W = 2 + G + 2 + 3 * n
    ex = W + n * U
    for i in range(n):
        X0, X1 = q[i] / qs, dq[i] / dqs
        e0, e1, w0 = ex + 2 * i * G, ex + (2 * i + 1) * G, W + i * U
        for a in range(G):
            c = st[2 + a]
            d = X0 - c
            st[e0 + a] = math.exp(-(d * d) * k)
            d = X1 - c
            st[e1 + a] = math.exp(-(d * d) * k)
        acc = 0.0
        for a in range(G):
            xa = st[e0 + a]
            for b in range(G):
                acc += st[w0 + a * G + b] * (xa * st[e1 + b])
        sig[row, i] = acc


@njit(cache=False, inline="always")
def rbf_remember(st, n, t, i, r_W, r_s):
    """The regressors of joint i at this sample, applied at the next (eqs. 28-29)."""
    b = 2 + int(st[0])
    st[b] = 1.0
    st[b + 1] = t
    st[b + 2 + n + i] = r_W
    st[b + 2 + 2 * n + i] = r_s


@njit(cache=False, inline="always")
def rbf_sigma(st, n, i):
    """sigma^_i [as the law's sigma^]."""
    return st[2 + int(st[0]) + 2 + i]


@njit(cache=False)
def rbf_wnorm(st, n, i):
    """||W^_i|| [1]."""
    G = int(st[0])
    U = G * G
    W = 2 + G + 2 + 3 * n
    acc = 0.0
    for u in range(U):
        w = st[W + i * U + u]
        acc += w * w
    return math.sqrt(acc)


@njit(cache=False)
def rbf_final(st, n, sig):
    """||W^_i|| [1] into sig[0] and sigma^_i into sig[1] (the laws' first two signals)."""
    for i in range(n):
        sig[0, i], sig[1, i] = rbf_wnorm(st, n, i), rbf_sigma(st, n, i)


@njit(cache=False)
def rbf_final_w(st, n, sig):
    """||W^_i|| [1] into sig[0] (a law without sigma^)."""
    for i in range(n):
        sig[0, i] = rbf_wnorm(st, n, i)


def rbf_unpack(st, n: int) -> dict:
    """The estimates of a final working state: {"W_hat": (n, U) [1], "sigma_hat": (n,)}."""
    st = np.asarray(st, dtype=float)
    G = int(st[0])
    U = G * G
    b = 2 + G
    W = b + 2 + 3 * n
    return {"W_hat": st[W : W + n * U].reshape(n, U).copy(), "sigma_hat": st[b + 2 : b + 2 + n].copy()}


def nominal_M_n(params, M0):
    """M_n's derived default: M_ii(q = 0) of the controller's model (eqs. 27, 35, 39's M^_i / M_ni)."""
    return {} if params.M_n is not None else {"M_n": np.asarray(M0, dtype=float)}


RBF_LAW = dict(state=rbf_state, init=rbf_init, unpack=rbf_unpack, final=rbf_final, derive=nominal_M_n)
"""What every RBF law with sigma^ declares besides its step (``Law(..., **RBF_LAW)``): its state, its
final estimates and the M_n rule; a law without sigma^ replaces ``final`` with :func:`rbf_final_w`."""
