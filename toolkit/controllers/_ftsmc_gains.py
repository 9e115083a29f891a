"""The FTSMC gain rule shared by eq. 39's law (``ftsmc``) and eq. 38's (``ftsmc_model``): the paper
gives no FTSMC gain (toolkit/PAPER.md §8). Pure Python, no compiled code (so it is not part of a
compiled loop's sources)."""

from __future__ import annotations

import numpy as np

from ..spec import joint

__all__ = ["FTSMC_GAINS"]


def _defaults():
    """The gain rule (choice: the paper gives no FTSMC gain): from BSMC's slopes c = (70, 50) 1/s
    and reaching gains k = 2 1/s, at the funnel's rho_ss = 5 mrad."""
    c = np.array([70.0, 50.0])
    k = np.array([2.0, 2.0])
    e_star, gamma, zeta = 0.005, 1.5, 0.5
    rule = "choice: not in the paper; "
    return dict(
        beta=joint(
            e_star ** (1 - gamma) / c**gamma,
            "s^gamma rad^(1-gamma)",
            rule + "S = 0 gives e' = -c e (BSMC's c_i1) at |e| = rho_ss = 5 mrad: beta = rho_ss^(1-gamma) / c^gamma",
        ),
        gamma=joint(gamma, "1", rule + "the middle of 1 < gamma < 2"),
        K1=joint(k * c, "1/s^2", rule + "K1 = k c, the stiffness -k s - c e' gives SMC (k = c_i2, c = c_i1)"),
        K2=joint(
            k * c * e_star ** (1 - zeta),
            "rad^(1-zeta)/s^2",
            rule + "K2 sig(S)^zeta = K1 S at |S| = rho_ss: K2 = K1 rho_ss^(1-zeta)",
        ),
        zeta=joint(zeta, "1", rule + "the middle of 0 < zeta < 1"),
    )


FTSMC_GAINS = _defaults()
"""{leaf: joint values with provenance} of beta, gamma, K1, K2, zeta (the rule in :func:`_defaults`)."""
