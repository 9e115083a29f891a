"""Gaussian RBF networks (paper: eqs. 11-15), per joint: the design (:class:`RBFDesign`) and
:class:`RBFNetwork`, the Gaussians written out (the reference of the tests and of the network
residual of toolkit.theory; the laws' compiled form is toolkit.controllers._adaptive).

    phi_j(X) = exp(-||X - m_j||^2 / (2 sigma_j^2)),   y = W^T Phi(X)        (eqs. 11-12)
    W'       = Gamma (r_W Phi - eta' W)                                    (eq. 28 form)
    sigma^'  = eta_s (r_s - eta_s' sigma^)                                 (eq. 29 form)

The regressors r_W, r_s depend on the controller (and, for BSMC, on the reading of §7 of
toolkit/PAPER.md). The paper gives neither the input X_i, nor the units, centres or widths: see
:class:`RBFDesign` for the rule used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .params import Param
from .spec import leaf, to_dict

MAX_GRID = 30  # choice: 900 units per joint; a larger lattice costs minutes per run

__all__ = ["RBFDesign", "RBFNetwork"]


_RBF = "choice: not in the paper; "


@dataclass(frozen=True)
class RBFDesign:
    """Joint i's network takes its own X_i = (q_i / q_scale, dq_i / dq_scale) (decentralized:
    only joint i's signals). Centres: a ``grid`` x ``grid`` lattice on [-1, 1]^2; width sigma =
    the lattice spacing, so neighbouring units overlap at exp(-1/2).

    Choice (not in the paper): q_scale = 0.2 rad (twice the reference amplitude), dq_scale =
    0.5 rad/s (twice the reference's peak rate), grid = 5 (25 units per joint)."""

    q_scale: Param = leaf(
        Param(0.2, "rad", _RBF + "twice the reference amplitude"), "rad", "scalar", "positive", "input scale of q_i"
    )
    dq_scale: Param = leaf(
        Param(0.5, "rad/s", _RBF + "twice the reference's peak rate"),
        "rad/s",
        "scalar",
        "positive",
        "input scale of dq_i",
    )
    grid: Param = leaf(
        Param(5, "1", _RBF + "5 x 5 lattice on [-1, 1]^2"),
        "1",
        "int",
        lo=2,
        hi=MAX_GRID,
        doc=f"lattice points per input axis (grid^2 units per joint; at most {MAX_GRID})",
    )

    def __post_init__(self):
        if not (float(self.q_scale) > 0 and float(self.dq_scale) > 0):
            raise InputError(f"RBF scales must be positive, got {self.q_scale.value}, {self.dq_scale.value}")
        g = self.grid.value
        if not (isinstance(g, int) and 2 <= g <= MAX_GRID):
            raise InputError(f"RBF grid must be an integer in [2, {MAX_GRID}], got {g!r}")

    @property
    def width(self) -> float:
        return 2.0 / (self.grid.value - 1)

    def as_dict(self) -> dict:
        return to_dict(self) | {
            "input": "X_i = (q_i / q_scale, dq_i / dq_scale), joint i's own signals",
            "width": {"value": self.width, "unit": "1 (scaled input)", "source": "choice: the lattice spacing"},
        }


class RBFNetwork:
    """One Gaussian network per joint, all with the same design. phi(q, dq) -> (n, units)."""

    def __init__(self, design: RBFDesign, n: int = 2):
        g = np.linspace(-1.0, 1.0, design.grid.value)
        c1, c2 = np.meshgrid(g, g, indexing="ij")
        self.centres = np.stack([c1.ravel(), c2.ravel()], axis=1)  # (units, 2)
        self.units = len(self.centres)
        self.design = design
        self.n = n
        self._inv2s2 = 1.0 / (2.0 * design.width**2)
        self._scale = np.array([float(design.q_scale), float(design.dq_scale)])
        self._c_q, self._c_dq = self.centres[:, 0].copy(), self.centres[:, 1].copy()

    def phi(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Phi_i(X_i) for every joint i: (n, units), entries in (0, 1]; X_i = (q_i / q_scale,
        dq_i / dq_scale), |X_i - centre|^2 summed over its two coordinates."""
        a = np.asarray(q) / self._scale[0]
        b = np.asarray(dq) / self._scale[1]
        d2 = (a[:, None] - self._c_q) ** 2 + (b[:, None] - self._c_dq) ** 2
        return np.exp(-d2 * self._inv2s2)
