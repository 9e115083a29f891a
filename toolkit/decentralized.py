"""The decentralized split of eqs. 2-3 and the interconnection term R_i.

Each joint i is written as its own subsystem (paper: eq. 2)

    M_i(q_i) q_i'' + C_i(q_i, q_i') q_i' + G_i(q_i) + R_i + F_fi + F_di = u_i

with (paper: eq. 3, the second bracket corrected to (C_ii - C_i) q_i', see toolkit/PAPER.md §3)

    R_i = sum_{j != i} M_ij q_j''          inertial coupling
        + (M_ii - M_i) q_i''               inertia mismatch
        + sum_{j != i} C_ij q_j' + (C_ii - C_i) q_i'    velocity coupling
        + G_i(q) - G_i(q_i)                gravity coupling.

The paper does not say how the local parts are chosen; :class:`Split` makes it a parameter:

* ``"frozen"`` (default): the other joints frozen at a nominal configuration q̄, at rest:
  M_i(q_i) = M_ii(q)|q_j = q̄_j, C_i = C_ii(q, q')|q_j = q̄_j, q_j' = 0, G_i = G_i(q)|q_j = q̄_j.
* ``"constant"``: a constant nominal inertia M_ni (default M_ii(q̄)), C_i = 0, G_i = 0;
  everything else is coupling.

Either with Pinocchio's (Christoffel) C or, for two joints, with the printed C of eq. 40
(``coriolis``). Any number n of joints (the length of the nominal configuration).
Dynamics come from a *source* with ``mass_matrix(q)``, ``coriolis(q, dq)``, ``gravity(q)``
(vectorised, SI units): :class:`toolkit.dynamics.Dynamics` (Pinocchio) or a closed form.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError

__all__ = ["Split", "SplitResult", "decentralize", "PrintedCoriolis", "PARTS"]

PARTS = ("inertial", "mismatch", "velocity", "gravity")


@dataclass(frozen=True)
class Split:
    """kind: "frozen" or "constant"; nominal: q̄ [rad] (n,), its length the number of joints;
    coriolis: "christoffel" or "printed" (two joints only); M_nominal: the constant M_ni
    [kg m^2] (n,) of kind "constant" (default M_ii(q̄))."""

    kind: str = "frozen"
    nominal: tuple[float, ...] = (0.0, 0.0)
    coriolis: str = "christoffel"
    M_nominal: tuple[float, ...] | None = None

    def __post_init__(self):
        if self.kind not in ("frozen", "constant"):
            raise InputError(f"split kind must be 'frozen' or 'constant', got {self.kind!r}")
        if self.coriolis not in ("christoffel", "printed"):
            raise InputError(f"coriolis must be 'christoffel' or 'printed', got {self.coriolis!r}")
        nom = np.asarray(self.nominal, dtype=float)
        if nom.ndim != 1 or nom.size == 0 or not np.all(np.isfinite(nom)):
            raise InputError(f"nominal configuration must be finite angles [rad], one per joint, got {self.nominal!r}")
        if self.coriolis == "printed" and nom.size != 2:
            raise InputError(f"the printed C of eq. 40 is a 2-joint matrix; this split has {nom.size} joints")
        if self.M_nominal is not None:
            m = np.asarray(self.M_nominal, dtype=float)
            if m.shape != nom.shape or not np.all(np.isfinite(m)) or np.any(m <= 0):
                raise InputError(
                    f"M_nominal must be {nom.size} positive inertias [kg m^2], one per joint, got {self.M_nominal!r}"
                )

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.nominal)

    def as_dict(self) -> dict:
        return {
            "kind": self.kind,
            "nominal": list(self.nominal),
            "coriolis": self.coriolis,
            "M_nominal": None if self.M_nominal is None else list(self.M_nominal),
            "units": {"nominal": "rad", "M_nominal": "kg m^2"},
        }


class PrintedCoriolis:
    """A dynamics source with the source's own M and G and C in the pattern eq. 40 prints,
    C = [[-2 h q2', -h q2'], [h q1', 0]], with the source's own h(q) = C21(q, (1, 0)) (for a planar
    2R, h = -dM12/dq2; for eq. 40, h = m2 L1 L2 sin q2): so another arm gets its own printed C,
    not the Scorbot's. C q' equals the Christoffel C q' (tests/test_decentralized.py)."""

    def __init__(self, source):
        self.source = source

    def mass_matrix(self, q):
        return self.source.mass_matrix(q)

    def gravity(self, q):
        return self.source.gravity(q)

    def coriolis(self, q, dq):
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        unit = np.zeros_like(dq)
        unit[..., 0] = 1.0
        h = np.asarray(self.source.coriolis(q, unit))[..., 1, 0]
        C = np.zeros(q.shape[:-1] + (2, 2))
        C[..., 0, 0] = -2.0 * h * dq[..., 1]
        C[..., 0, 1] = -h * dq[..., 1]
        C[..., 1, 0] = h * dq[..., 0]
        return C


@dataclass(frozen=True)
class SplitResult:
    """Arrays (N, n) per joint unless noted, SI units.

    tau: u of eq. 1 [N m] (M q'' + C q' + G + F_f + F_d); M_local: M_i(q_i) [kg m^2];
    C_local: C_i(q_i, q_i') [kg m^2/s]; G_local: G_i(q_i) [N m]; parts: {"inertial",
    "mismatch", "velocity", "gravity"} -> (N, n) [N m]; R: their sum [N m]; friction,
    disturbance: F_f, F_d [N m] (zeros if not given)."""

    tau: np.ndarray
    M_local: np.ndarray
    C_local: np.ndarray
    G_local: np.ndarray
    parts: dict = field(repr=False)
    R: np.ndarray = field(repr=False)
    friction: np.ndarray = field(repr=False)
    disturbance: np.ndarray = field(repr=False)

    def lhs(self, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Left-hand side of eq. 2 per joint [N m]: M_i q_i'' + C_i q_i' + G_i + R_i + F_fi + F_di."""
        return self.M_local * ddq + self.C_local * dq + self.G_local + self.R + self.friction + self.disturbance


def _check_traj(q, dq, ddq, n: int = 2):
    arrays = []
    for name, x in (("q", q), ("dq", dq), ("ddq", ddq)):
        a = np.asarray(x, dtype=float)
        if a.ndim != 2 or a.shape[1] != n:
            raise InputError(f"trajectory {name} must have shape (N, {n}), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"trajectory {name} contains non-finite values")
        arrays.append(a)
    if not (arrays[0].shape == arrays[1].shape == arrays[2].shape):
        raise InputError(f"trajectory shapes differ: q {arrays[0].shape}, dq {arrays[1].shape}, ddq {arrays[2].shape}")
    return arrays


def decentralize(source, split: Split, q, dq, ddq, friction=None, disturbance=None) -> SplitResult:
    """Split the dynamics of ``source`` along a trajectory q, dq, ddq (N, n) [rad, rad/s,
    rad/s^2], n = ``split.n``; friction, disturbance: optional (N, n) [N m] torques F_f, F_d
    of eq. 1."""
    n = split.n
    q, dq, ddq = _check_traj(q, dq, ddq, n)
    N = len(q)
    if split.coriolis == "printed":
        source = PrintedCoriolis(source)
    F = np.zeros((N, n)) if friction is None else np.broadcast_to(np.asarray(friction, dtype=float), (N, n))
    D = np.zeros((N, n)) if disturbance is None else np.broadcast_to(np.asarray(disturbance, dtype=float), (N, n))
    M, C, G = source.mass_matrix(q), source.coriolis(q, dq), source.gravity(q)
    tau = np.einsum("nij,nj->ni", M, ddq) + np.einsum("nij,nj->ni", C, dq) + G + F + D
    nom = np.asarray(split.nominal, dtype=float)
    Ml, Cl, Gl = np.zeros((N, n)), np.zeros((N, n)), np.zeros((N, n))
    if split.kind == "frozen":
        for i in range(n):
            qi = np.tile(nom, (N, 1))
            qi[:, i] = q[:, i]
            dqi = np.zeros((N, n))
            dqi[:, i] = dq[:, i]
            Ml[:, i] = source.mass_matrix(qi)[:, i, i]
            Cl[:, i] = source.coriolis(qi, dqi)[:, i, i]
            Gl[:, i] = source.gravity(qi)[:, i]
    else:
        Mn = np.diagonal(source.mass_matrix(nom)) if split.M_nominal is None else np.asarray(split.M_nominal)
        Ml[:] = Mn
    Mdiag, Cdiag = np.diagonal(M, axis1=1, axis2=2), np.diagonal(C, axis1=1, axis2=2)
    parts = {
        "inertial": np.einsum("nij,nj->ni", M, ddq) - Mdiag * ddq,
        "mismatch": (Mdiag - Ml) * ddq,
        "velocity": np.einsum("nij,nj->ni", C, dq) - Cdiag * dq + (Cdiag - Cl) * dq,
        "gravity": G - Gl,
    }
    R = parts["inertial"] + parts["mismatch"] + parts["velocity"] + parts["gravity"]
    return SplitResult(tau=tau, M_local=Ml, C_local=Cl, G_local=Gl, parts=parts, R=R, friction=F, disturbance=D)
