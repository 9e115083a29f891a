"""The compiled plant of the batch kernels: the planar 2R closed form of
:class:`toolkit.closed_form.Planar2R` (M, C, G read off the Pinocchio model and checked against it
when a batch starts, toolkit.batch.structure), as the rigid-body solve of the run loop.

The plant interface every run loop uses (toolkit/batch/_loop.py; the others are
toolkit/batch/_plant_pin.py and _plant_chain.py), arrays of the run's n joints:
``workspace(pm)`` the solve's scratch, allocated once per run; ``prepare(pm, ws, q)`` what the solve
keeps of q (here cos, sin), once per RK4 substep; ``accel(pm, ws, q, off, v, tau, out)``
q'' = M^-1 (tau - C v - G) [rad/s^2] at q + off (the RK4 stages' positions as offsets from the
prepared q; here by angle addition, cheaper than libm); ``gravity(pm, ws, q, out)`` G(q) [N m];
``inverse(pm, ws, q, v, acc, out)`` M acc + C v + G [N m] (RNEA). pm: the plant's row of
constants (:func:`cf_derive`): a, b [kg m^2], m2 [kg], A, B [m^2], s2, first moments [kg m],
gravity in the plane [m/s^2]. Every function here calls only this file's, so numba's cache (keyed by
this file's stamp) is safe for those the run loop calls by name (workspace, gravity, inverse): a
Dask worker loads what another compiled (toolkit.batch.compile.compile_first).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

NPM = 12  # constants of a row (cf_derive)


@njit(cache=True)  # called from Python only (toolkit.batch.structure); its own file keys its cache
def cf_derive(m1, m2, I1, I2, c1x, c1y, px, py, c2x, c2y, s2, gx, gy):
    """Derived constants of a planar 2R arm (Planar2R's M, C, G): (a, b, m2, A, B, s2, w1x, w1y,
    w2x, w2y, gx, gy); a, b [kg m^2], A, B [m^2], w = m c first moments [kg m], g [m/s^2]."""
    out = np.empty(12)
    b = I2 + m2 * (c2x * c2x + c2y * c2y)
    out[0] = I1 + m1 * (c1x * c1x + c1y * c1y) + m2 * (px * px + py * py) + b
    out[1] = b
    out[2] = m2
    out[3] = px * c2x + py * c2y
    out[4] = px * c2y - py * c2x
    out[5] = s2
    out[6] = m1 * c1x + m2 * px
    out[7] = m1 * c1y + m2 * py
    out[8] = m2 * c2x
    out[9] = m2 * c2y
    out[10] = gx
    out[11] = gy
    return out


@njit(cache=False)
def _mass_sc(cf, c1, s1, o=0):
    """(M11, M12, M22) [kg m^2] from cos q2, sin q2 (0-based: c1 = cos q[1]); the constants at
    cf[o : o + NPM]."""
    k = cf[o + 3] * c1 - cf[o + 5] * cf[o + 4] * s1
    return cf[o] + 2.0 * cf[o + 2] * k, cf[o + 5] * (cf[o + 1] + cf[o + 2] * k), cf[o + 1]


@njit(cache=False)
def _nle_sc(cf, c0, s0, c1, s1, v0, v1, o=0):
    """C(q, v) v + G(q) [N m] (Christoffel C) from the cosines and sines of q; cos and sin of the
    absolute angle q0 + s2 q1 by the angle-sum formulas (s2 = +-1); the constants at cf[o : o + NPM]."""
    h = cf[o + 2] * (cf[o + 3] * s1 + cf[o + 5] * cf[o + 4] * c1)
    c, s = c0, s0
    t1 = -(s * cf[o + 6] + c * cf[o + 7]) * cf[o + 10] + (c * cf[o + 6] - s * cf[o + 7]) * cf[o + 11]
    c, s = c0 * c1 - cf[o + 5] * s0 * s1, s0 * c1 + cf[o + 5] * c0 * s1
    t2 = -(s * cf[o + 8] + c * cf[o + 9]) * cf[o + 10] + (c * cf[o + 8] - s * cf[o + 9]) * cf[o + 11]
    return -h * v1 * v0 - h * (v0 + cf[o + 5] * v1) * v1 - (t1 + t2), h * v0 * v0 - cf[o + 5] * t2


# Taylor coefficients of sin (1/3!, ..., 1/9!) and cos (1/2!, ..., 1/10!) for turned()
_TS3, _TS5, _TS7, _TS9 = 1.0 / 6.0, 1.0 / 120.0, 1.0 / 5040.0, 1.0 / 362880.0
_TC2, _TC4, _TC6, _TC8, _TC10 = 0.5, 1.0 / 24.0, 1.0 / 720.0, 1.0 / 40320.0, 1.0 / 3628800.0


@njit(cache=False)
def _turn(c, s, d):
    """(cos(q + d), sin(q + d)) from cos q, sin q (angle addition); cos d, sin d by their Taylor
    series through d^10 for |d| <= 0.1 rad (remainder below 3e-18 relative), by libm beyond."""
    if abs(d) <= 0.1:
        d2 = d * d
        sd = d * (1.0 - d2 * (_TS3 - d2 * (_TS5 - d2 * (_TS7 - d2 * _TS9))))
        cd = 1.0 - d2 * (_TC2 - d2 * (_TC4 - d2 * (_TC6 - d2 * (_TC8 - d2 * _TC10))))
    else:
        cd, sd = math.cos(d), math.sin(d)
    return c * cd - s * sd, s * cd + c * sd


def row_length(n: int) -> int:
    """Constants of a row for n joints (the closed form is for n = 2)."""
    return NPM


def scratch_length(n: int) -> int:
    """The solve's scratch in the run loop's flat array: the prepared cosines and sines."""
    return 4


@njit(cache=True)
def workspace(pm):
    """The solve's scratch: cos q0, sin q0, cos q1, sin q1 of the prepared q."""
    return np.zeros(4)


@njit(cache=False, inline="always")
def prepare(x, ipm, iws, iq):
    """What the solve keeps of q = x[iq : iq + 2] [rad]: its cosines and sines, into x[iws : iws + 4]."""
    q0, q1 = x[iq], x[iq + 1]
    x[iws], x[iws + 1], x[iws + 2], x[iws + 3] = math.cos(q0), math.sin(q0), math.cos(q1), math.sin(q1)


@njit(cache=False, inline="always")
def accel(x, ipm, iws, iq, ioff, iv, itau, iout):
    """q'' = M^-1 (tau - C v - G) [rad/s^2] at q + off into x[iout : iout + 2]: q = x[iq : iq + 2]
    the prepared angles [rad], off = x[ioff : ...] an offset [rad] (cos, sin of q + off by angle
    addition, cheaper than libm), v = x[iv : ...] [rad/s], tau = x[itau : ...] [N m]; the
    constants at x[ipm], the prepared cosines and sines at x[iws]."""
    c0, s0 = _turn(x[iws], x[iws + 1], x[ioff])
    c1, s1 = _turn(x[iws + 2], x[iws + 3], x[ioff + 1])
    M11, M12, M22 = _mass_sc(x, c1, s1, ipm)
    n0, n1 = _nle_sc(x, c0, s0, c1, s1, x[iv], x[iv + 1], ipm)
    r0, r1 = x[itau] - n0, x[itau + 1] - n1
    det = M11 * M22 - M12 * M12
    x[iout], x[iout + 1] = (M22 * r0 - M12 * r1) / det, (M11 * r1 - M12 * r0) / det


@njit(cache=True)
def gravity(pm, ws, q, out):
    """G(q) [N m] = dV/dq into out."""
    out[0], out[1] = _nle_sc(pm, math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1]), 0.0, 0.0)


@njit(cache=True)
def inverse(pm, ws, q, v, a, out):
    """Inverse dynamics M a + C v + G [N m] (what RNEA computes) into out."""
    c0, s0, c1, s1 = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    M11, M12, M22 = _mass_sc(pm, c1, s1)
    n0, n1 = _nle_sc(pm, c0, s0, c1, s1, v[0], v[1])
    a0, a1 = a[0], a[1]
    out[0], out[1] = M11 * a0 + M12 * a1 + n0, M12 * a0 + M22 * a1 + n1


@njit(cache=True)
def cf_eval(cf, q, v):
    """For checks against Pinocchio: (M (N, 2, 2), C v + G (N, 2), G (N, 2)) at states q, v (N, 2)."""
    n = q.shape[0]
    M = np.empty((n, 2, 2))
    nle = np.empty((n, 2))
    G = np.empty((n, 2))
    for i in range(n):
        c0, s0, c1, s1 = math.cos(q[i, 0]), math.sin(q[i, 0]), math.cos(q[i, 1]), math.sin(q[i, 1])
        M11, M12, M22 = _mass_sc(cf, c1, s1)
        M[i, 0, 0], M[i, 0, 1], M[i, 1, 0], M[i, 1, 1] = M11, M12, M12, M22
        nle[i, 0], nle[i, 1] = _nle_sc(cf, c0, s0, c1, s1, v[i, 0], v[i, 1])
        G[i, 0], G[i, 1] = _nle_sc(cf, c0, s0, c1, s1, 0.0, 0.0)
    return M, nle, G
