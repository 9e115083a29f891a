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

__all__ = ["Funnel", "PAPER_FUNNEL", "eq8", "rho_of"]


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
        object.__setattr__(self, "_arrays", arrays)  # read once
        r0, rs, a = arrays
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
        r0, rs, a = self._arrays
        return eq8(r0, rs, a, np.asarray(t, dtype=float)[..., None])

    def as_dict(self) -> dict:
        return to_dict(self)


PAPER_FUNNEL = Funnel()


def eq8(r0, rs, a, t):
    """(rho, rho', rho'') of eq. 8, rho(t) = (rho_0 - rho_ss) exp(-alpha t) + rho_ss [rad, rad/s,
    rad/s^2], for per-joint (n,) r0, rs [rad], a [1/s] and t [s] broadcast against them (numpy; the
    compiled loop's is toolkit.physics.funnel, the same expression)."""
    d = np.asarray(r0) - rs
    ex = np.exp(-np.asarray(a) * t)
    return d * ex + rs, (-a * d) * ex, (a * a * d) * ex


# -- the funnel of a run record's meta (plots, replay, summaries; records of any toolkit version) ------
def _values(x, n: int):
    """A per-joint (n,) array from a number, a list of numbers, {"value": ...} or a list of those."""
    if isinstance(x, dict):
        x = x.get("value")
    if isinstance(x, list):
        x = [v.get("value") if isinstance(v, dict) else v for v in x]
    try:
        a = np.asarray(x, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return None
    if a.shape == (1,):
        a = np.full(n, a[0])
    return a if a.shape == (n,) and np.all(np.isfinite(a)) else None


_FUNNEL_KEYS = {"rho_0": ("rho_0", "rho0"), "rho_ss": ("rho_ss", "rho_inf", "rho_infinity"), "alpha": ("alpha",)}


def _funnel_in_meta(meta: dict, n: int):
    """(rho_0, rho_ss, alpha) per joint from the record's meta: the scenario's funnel, else the
    controller's parameters; None when neither gives all three."""
    for path in (("scenario", "funnel"), ("controller", "parameters", "funnel"), ("funnel",)):
        d = meta
        for key in path:
            d = d.get(key) if isinstance(d, dict) else None
        if not isinstance(d, dict):
            continue
        found = {}
        for name, keys in _FUNNEL_KEYS.items():
            hit = next((d[k] for k in keys if k in d), None)
            found[name] = None if hit is None else _values(hit, n)
        if all(v is not None for v in found.values()) and np.all(found["rho_ss"] > 0):
            return found["rho_0"], found["rho_ss"], found["alpha"]
    return None


def rho_of(rec) -> np.ndarray | None:
    """rho_i(t) [rad] at the record's samples, (K+1, n): from the funnel in the record's meta
    (eq. 8), else from a recorded signal ``rho`` (held over the last step if it has K rows);
    None when the record says nothing about a funnel."""
    n = rec.q.shape[1]
    f = _funnel_in_meta(rec.meta, n)
    if f is not None:
        r0, rs, a = f  # eq. 8 at t - t_0, by the one vectorised form (Funnel.__call__'s)
        return eq8(r0, rs, a, (np.asarray(rec.t, dtype=float) - rec.t[0])[:, None])[0]
    sig = rec.signals.get("rho")
    if sig is None or np.ndim(sig) != 2 or sig.shape[1] != n or len(sig) < len(rec.t) - 1 or len(sig) == 0:
        return None
    return np.asarray(sig if len(sig) == len(rec.t) else np.vstack([sig, sig[-1:]]), dtype=float)
