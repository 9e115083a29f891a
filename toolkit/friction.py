"""LuGre joint friction (Canudas de Wit, Olsson, Astrom, Lischinsky 1995), per joint.

    dz/dt = v - sigma0 |v| z / g(v),     g(v) = Fc + (Fs - Fc) exp(-(v / vs)^2)
    F     = sigma0 z + sigma1 dz/dt + sigma2 v

z: bristle deflection [rad]; v: joint rate [rad/s]; F: friction torque [N m], opposing v
(it enters eq. 1 on the left-hand side). With Table 1's values the z equation is stiff
(rate sigma0 |v| / g(v) ~ 2e4 1/s at 0.25 rad/s), so :meth:`LuGre.step_z` integrates it
exactly for a frozen v (exponential update), which is stable at any step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .params import Param

__all__ = ["LuGreParams", "LuGre", "PAPER_LUGRE", "bristle_step"]


@dataclass(frozen=True)
class LuGreParams:
    """Per-joint LuGre parameters, each a tuple of :class:`Param` (one per joint).

    Fs: stiction level [N m]; Fc: Coulomb level [N m]; vs: Stribeck velocity [rad/s];
    sigma0: bristle stiffness [N m/rad]; sigma1: bristle damping [N m s/rad];
    sigma2: viscous damping [N m s/rad].
    """

    Fs: tuple[Param, ...]
    Fc: tuple[Param, ...]
    vs: tuple[Param, ...]
    sigma0: tuple[Param, ...]
    sigma1: tuple[Param, ...]
    sigma2: tuple[Param, ...]

    def array(self, name: str) -> np.ndarray:
        return np.array([float(p) for p in getattr(self, name)])

    def as_dict(self) -> dict:
        return {
            name: [{"value": p.value, "unit": p.unit, "source": p.source} for p in getattr(self, name)]
            for name in ("Fs", "Fc", "vs", "sigma0", "sigma1", "sigma2")
        }


def _pair(v1, v2, unit, source):
    return (Param(v1, unit, source), Param(v2, unit, source))


PAPER_LUGRE = LuGreParams(
    Fs=_pair(0.063, 0.0648, "N m", "paper: Table 1 (Fs)"),
    Fc=_pair(0.061, 0.06, "N m", "paper: Table 1 (Fc; the table prints N m s/rad, a level is N m)"),
    vs=_pair(0.00075, 0.00063, "rad/s", "paper: Table 1 (vs)"),
    sigma0=_pair(5400.0, 8700.0, "N m/rad", "paper: Table 1 (sigma0)"),
    sigma1=_pair(5.4, 6.2, "N m s/rad", "paper: Table 1 (sigma1)"),
    sigma2=_pair(10.2, 10.8, "N m s/rad", "paper: Table 1 (sigma2)"),
)


class LuGre:
    """LuGre friction of n joints. All methods take per-joint arrays (n,)."""

    def __init__(self, params: LuGreParams = PAPER_LUGRE):
        self.params = params
        self.Fs, self.Fc, self.vs = params.array("Fs"), params.array("Fc"), params.array("vs")
        self.s0, self.s1, self.s2 = params.array("sigma0"), params.array("sigma1"), params.array("sigma2")
        for name, a in (("Fs", self.Fs), ("Fc", self.Fc), ("vs", self.vs), ("sigma0", self.s0)):
            if not np.all(np.isfinite(a)) or np.any(a <= 0):
                raise InputError(f"LuGre {name} must be positive and finite, got {a.tolist()}")
        for name, a in (("sigma1", self.s1), ("sigma2", self.s2)):
            if not np.all(np.isfinite(a)) or np.any(a < 0):
                raise InputError(f"LuGre {name} must be non-negative and finite, got {a.tolist()}")
        self.n = len(self.Fs)
        # joint_params[i] = (Fs, Fc, vs, sigma0, sigma1, sigma2) of joint i, plain floats (hot path of the plant)
        arrays = (self.Fs, self.Fc, self.vs, self.s0, self.s1, self.s2)
        self.joint_params = list(zip(*(x.tolist() for x in arrays), strict=True))

    def g(self, v) -> np.ndarray:
        """Stribeck curve g(v) [N m]."""
        v = np.asarray(v, dtype=float)
        return self.Fc + (self.Fs - self.Fc) * np.exp(-((v / self.vs) ** 2))

    def z_dot(self, v, z) -> np.ndarray:
        """dz/dt [rad/s]."""
        v = np.asarray(v, dtype=float)
        return v - self.s0 * np.abs(v) * np.asarray(z) / self.g(v)

    def force(self, v, z) -> np.ndarray:
        """Friction torque F(v, z) [N m]."""
        v = np.asarray(v, dtype=float)
        return self.s0 * np.asarray(z) + self.s1 * self.z_dot(v, z) + self.s2 * v

    def steady_state_force(self, v) -> np.ndarray:
        """Steady sliding friction g(v) sign(v) + sigma2 v [N m]."""
        v = np.asarray(v, dtype=float)
        return self.g(v) * np.sign(v) + self.s2 * v

    def step_z(self, v, z, h: float) -> np.ndarray:
        """z after a step h [s] at frozen v: exact solution of dz/dt = v - a z, a = sigma0|v|/g(v):
        z(h) = z_ss + (z - z_ss) exp(-a h), z_ss = v / a; z(h) = z + v h when v = 0."""
        return np.array([bristle_step(p, vi, zi, h)[1] for p, vi, zi in zip(self.joint_params, v, z, strict=True)])


def bristle_step(p: tuple, v: float, z0: float, h: float) -> tuple[float, float]:
    """One joint's bristles over a step h [s] at a frozen rate v [rad/s], solved exactly
    (z' = v - a z, a = sigma0 |v| / g(v)). p = (Fs, Fc, vs, sigma0, sigma1, sigma2).

    Returns (mean of sigma0 z + sigma1 z' over the step [N m], z at the end [rad]); the mean
    uses z_mean = z_ss + (z0 - z_ss) (1 - e^(-a h)) / (a h) and (z(h) - z0) / h. The one
    implementation is the compiled :func:`toolkit.physics.bristle` that both engines run.
    """
    from .physics import bristle

    Fs, Fc, vs, s0, s1, _ = p
    return bristle(float(Fs), float(Fc), float(vs), float(s0), float(s1), float(v), float(z0), float(h))
