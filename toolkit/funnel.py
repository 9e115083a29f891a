"""The prescribed performance bound of eq. 8 and the error transformation of eqs. 7, 9, 16-18.

    rho(t) = (rho_0 - rho_ss) exp(-alpha t) + rho_ss        (paper: eq. 8; eq. 41 for the scenario)
    xi = e / rho                                            (eq. 7)
    s  = c xi + xi',  xi' = (e' - xi rho') / rho            (eq. 9)
    s' = (1/rho) [e'' + Theta + Lambda]                     (eq. 16)
    Theta  = c (e' - xi rho')                               (eq. 17)
    Lambda = -(xi' rho' + xi rho'') - (e' rho' - xi rho'^2) / rho   (eq. 18)

e = q - q_d [rad]; rho [rad]; xi [-]; s [1/s]; Theta [rad/s^2]; Lambda [rad/s^2].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .params import Param
from .spec import leaf, to_dict

__all__ = ["Funnel", "PAPER_FUNNEL"]


_EQ41 = "paper: eq. 41, rho(t) = (0.2 - 0.005) exp(-4 t) + 0.005 on both joints"


@dataclass(frozen=True)
class Funnel:
    """rho_0, rho_ss [rad] and alpha [1/s] (per joint tuples of Param); defaults: eq. 41."""

    rho_0: tuple = leaf((Param(0.2, "rad", _EQ41),) * 2, "rad", check="positive", doc="rho(0) of eq. 8")
    rho_ss: tuple = leaf((Param(0.005, "rad", _EQ41),) * 2, "rad", check="positive", doc="rho(inf) of eq. 8")
    alpha: tuple = leaf((Param(4.0, "1/s", _EQ41),) * 2, "1/s", check="positive", doc="decay rate of eq. 8")

    def __post_init__(self):
        arrays = tuple(np.array([float(p) for p in x]) for x in (self.rho_0, self.rho_ss, self.alpha))
        for x in arrays:
            x.setflags(write=False)
        object.__setattr__(self, "_arrays", arrays)  # read once: __call__ runs at every control step
        r0, rs, a = arrays
        d = r0 - rs  # the factors of rho, rho', rho'' (evaluated left to right as written in __call__)
        object.__setattr__(self, "_factors", (d, -a * d, a * a * d))
        if not (np.all(np.isfinite(r0)) and np.all(np.isfinite(rs)) and np.all(np.isfinite(a))):
            raise InputError("funnel parameters must be finite")
        if np.any(rs <= 0) or np.any(r0 < rs) or np.any(a <= 0):
            raise InputError(
                f"funnel needs rho_0 >= rho_ss > 0 and alpha > 0 (eq. 8), got rho_0 {r0.tolist()}, "
                f"rho_ss {rs.tolist()}, alpha {a.tolist()}"
            )

    def __reduce__(self):
        """Pickled (Dask sends scenarios to workers) and copied by its fields; the caches of
        __post_init__ are rebuilt, read-only, on the other side."""
        return (type(self), (self.rho_0, self.rho_ss, self.alpha))

    def arrays(self):
        """(rho_0 [rad], rho_ss [rad], alpha [1/s]) as read-only arrays (n,)."""
        return self._arrays

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rho, rho', rho'') at t [s] (scalar -> (n,), array (K,) -> (K, n)) [rad, rad/s, rad/s^2]."""
        _, rs, a = self._arrays
        d, d1, d2 = self._factors  # r0 - rs, -a (r0 - rs), a^2 (r0 - rs)
        t = np.asarray(t, dtype=float)[..., None]
        ex = np.exp(-a * t)
        return d * ex + rs, d1 * ex, d2 * ex

    def as_dict(self) -> dict:
        return to_dict(self)


PAPER_FUNNEL = Funnel()
