"""Compiled (numba) kernels of the plant: the planar 2R closed form (M, C, G of
:class:`toolkit.closed_form.Planar2R`, forward and inverse dynamics) and :meth:`toolkit.plant.Plant.step`
(LuGre's exact bristle step, RK4, refinement), on plain floats of 2 joints.

The integrator follows toolkit.plant operation by operation (same stages, same order of the
floating-point operations); the accelerations come from the closed form solved as a 2 x 2 system
instead of Pinocchio's ABA (they agree to a few ulp), and the cosines and sines of the RK4 stages
2-4 from those of the substep's start by angle addition (:func:`_turn`; a few ulp, 6 % less time
per step). Units: SI (rad, rad/s, N m, kg, m, s).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["cf_derive", "cf_eval", "plant_step"]


# =========================================================================================================
# closed-form planar 2R dynamics (toolkit.closed_form.Planar2R, from its parameters)
# =========================================================================================================
@njit(cache=True)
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


@njit(cache=True, inline="always")
def _mass_sc(cf, c1, s1):
    """(M11, M12, M22) [kg m^2] from cos q2, sin q2 (0-based: c1 = cos q[1])."""
    k = cf[3] * c1 - cf[5] * cf[4] * s1
    return cf[0] + 2.0 * cf[2] * k, cf[5] * (cf[1] + cf[2] * k), cf[1]


@njit(cache=True, inline="always")
def _nle_sc(cf, c0, s0, c1, s1, v0, v1):
    """C(q, v) v + G(q) [N m] (Christoffel C) from the cosines and sines of q; cos and sin of the
    absolute angle q0 + s2 q1 by the angle-sum formulas (s2 = +-1)."""
    h = cf[2] * (cf[3] * s1 + cf[5] * cf[4] * c1)
    c, s = c0, s0
    t1 = -(s * cf[6] + c * cf[7]) * cf[10] + (c * cf[6] - s * cf[7]) * cf[11]
    c, s = c0 * c1 - cf[5] * s0 * s1, s0 * c1 + cf[5] * c0 * s1
    t2 = -(s * cf[8] + c * cf[9]) * cf[10] + (c * cf[8] - s * cf[9]) * cf[11]
    return -h * v1 * v0 - h * (v0 + cf[5] * v1) * v1 - (t1 + t2), h * v0 * v0 - cf[5] * t2


@njit(cache=True, inline="always")
def _gravity(cf, q0, q1):
    """G(q) [N m] = dV/dq."""
    n0, n1 = _nle_sc(cf, math.cos(q0), math.sin(q0), math.cos(q1), math.sin(q1), 0.0, 0.0)
    return n0, n1


@njit(cache=True, inline="always")
def _fd(cf, q0, q1, v0, v1, t0, t1):
    """Forward dynamics q'' = M^-1 (tau - C v - G) [rad/s^2]."""
    c0, s0, c1, s1 = math.cos(q0), math.sin(q0), math.cos(q1), math.sin(q1)
    M11, M12, M22 = _mass_sc(cf, c1, s1)
    n0, n1 = _nle_sc(cf, c0, s0, c1, s1, v0, v1)
    r0, r1 = t0 - n0, t1 - n1
    det = M11 * M22 - M12 * M12
    return (M22 * r0 - M12 * r1) / det, (M11 * r1 - M12 * r0) / det


@njit(cache=True, inline="always")
def _id(cf, q0, q1, v0, v1, a0, a1):
    """Inverse dynamics M a + C v + G [N m] (what RNEA computes)."""
    c0, s0, c1, s1 = math.cos(q0), math.sin(q0), math.cos(q1), math.sin(q1)
    M11, M12, M22 = _mass_sc(cf, c1, s1)
    n0, n1 = _nle_sc(cf, c0, s0, c1, s1, v0, v1)
    return M11 * a0 + M12 * a1 + n0, M12 * a0 + M22 * a1 + n1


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
        G[i, 0], G[i, 1] = _gravity(cf, q[i, 0], q[i, 1])
    return M, nle, G


# =========================================================================================================
# plant (toolkit.plant.Plant.step, toolkit.friction.bristle_step)
# =========================================================================================================
@njit(cache=True, inline="always")
def _bristle(Fs, Fc, vs, s0, s1, v, z0, h):
    """(mean bristle torque over the step [N m], z at its end [rad]) at a frozen rate v [rad/s]."""
    x2 = (v / vs) ** 2
    # exp(-x2) is exactly 0.0 beyond 746 (below the smallest subnormal): skip the slow underflow path
    a = s0 * abs(v) / (Fc + (Fs - Fc) * (math.exp(-x2) if x2 < 746.0 else 0.0))
    ah = a * h
    if ah < 1e-9:
        z1 = z0 + v * h
        zm = z0 + 0.5 * v * h
    else:
        zss = v / a
        e = math.exp(-ah)
        z1 = zss + (z0 - zss) * e
        zm = zss + (z0 - zss) * (1.0 - e) / ah
    return s0 * zm + s1 * (z1 - z0) / h, z1


_S3, _S5, _S7, _S9 = 1.0 / 6.0, 1.0 / 120.0, 1.0 / 5040.0, 1.0 / 362880.0
_C2, _C4, _C6, _C8, _C10 = 0.5, 1.0 / 24.0, 1.0 / 720.0, 1.0 / 40320.0, 1.0 / 3628800.0


@njit(cache=True, inline="always")
def _turn(c, s, d):
    """(cos(q + d), sin(q + d)) from cos q, sin q (angle addition); cos d, sin d by their Taylor
    series through d^10 for |d| <= 0.1 rad (remainder below 3e-18 relative), by libm beyond."""
    if abs(d) <= 0.1:
        d2 = d * d
        sd = d * (1.0 - d2 * (_S3 - d2 * (_S5 - d2 * (_S7 - d2 * _S9))))
        cd = 1.0 - d2 * (_C2 - d2 * (_C4 - d2 * (_C6 - d2 * (_C8 - d2 * _C10))))
    else:
        cd, sd = math.cos(d), math.sin(d)
    return c * cd - s * sd, s * cd + c * sd


@njit(cache=True, inline="always")
def _fd_sc(cf, c0, s0, c1, s1, v0, v1, t0, t1):
    """:func:`_fd` from the cosines and sines of q."""
    M11, M12, M22 = _mass_sc(cf, c1, s1)
    n0, n1 = _nle_sc(cf, c0, s0, c1, s1, v0, v1)
    r0, r1 = t0 - n0, t1 - n1
    det = M11 * M22 - M12 * M12
    return (M22 * r0 - M12 * r1) / det, (M11 * r1 - M12 * r0) / det


@njit(cache=True, inline="always")  # inlined: ~6 % less per step, same bits
def _substep(cf, fp, fr, q0, q1, v0, v1, z0, z1, ud0, ud1, h, vf0, vf1):
    """One RK4 substep of length h [s] with the bristle rates frozen at vf; fp: (2, 6) LuGre rows."""
    if fr:
        F0, z0n = _bristle(fp[0, 0], fp[0, 1], fp[0, 2], fp[0, 3], fp[0, 4], vf0, z0, h)
        F1, z1n = _bristle(fp[1, 0], fp[1, 1], fp[1, 2], fp[1, 3], fp[1, 4], vf1, z1, h)
        c0, c1 = fp[0, 5], fp[1, 5]
    else:
        F0 = F1 = 0.0
        z0n, z1n = z0, z1
        c0 = c1 = 0.0
    t0, t1 = ud0 - F0, ud1 - F1
    hh = 0.5 * h
    k0, n0, k1, n1 = math.cos(q0), math.sin(q0), math.cos(q1), math.sin(q1)
    a0, a1 = _fd_sc(cf, k0, n0, k1, n1, v0, v1, t0 - c0 * v0, t1 - c1 * v1)
    w0, w1 = v0 + hh * a0, v1 + hh * a1
    p0, r0 = _turn(k0, n0, hh * v0)
    p1, r1 = _turn(k1, n1, hh * v1)
    b0, b1 = _fd_sc(cf, p0, r0, p1, r1, w0, w1, t0 - c0 * w0, t1 - c1 * w1)
    x0, x1 = v0 + hh * b0, v1 + hh * b1
    p0, r0 = _turn(k0, n0, hh * w0)
    p1, r1 = _turn(k1, n1, hh * w1)
    cc0, cc1 = _fd_sc(cf, p0, r0, p1, r1, x0, x1, t0 - c0 * x0, t1 - c1 * x1)
    y0, y1 = v0 + h * cc0, v1 + h * cc1
    p0, r0 = _turn(k0, n0, h * x0)
    p1, r1 = _turn(k1, n1, h * x1)
    d0, d1 = _fd_sc(cf, p0, r0, p1, r1, y0, y1, t0 - c0 * y0, t1 - c1 * y1)
    h6 = h / 6.0
    return (
        q0 + h6 * (v0 + 2.0 * (w0 + x0) + y0),
        q1 + h6 * (v1 + 2.0 * (w1 + x1) + y1),
        v0 + h6 * (a0 + 2.0 * (b0 + cc0) + d0),
        v1 + h6 * (a1 + 2.0 * (b1 + cc1) + d1),
        z0n,
        z1n,
    )


@njit(cache=True, inline="always")
def _needs_refine(a0, a1, b0, b1, v_small, dv_rel):
    if a0 * b0 <= 0.0 or min(abs(a0), abs(b0)) < v_small or abs(b0 - a0) > dv_rel * abs(a0):
        return True
    if a1 * b1 <= 0.0 or min(abs(a1), abs(b1)) < v_small or abs(b1 - a1) > dv_rel * abs(a1):
        return True
    return False


@njit(cache=True, inline="always")  # inlined: ~6 % less per step, same bits
def plant_step(cf, fp, fr, q0, q1, v0, v1, z0, z1, u0, u1, d0, d1, period, substeps, refine, v_small, dv_rel, gc):
    """Plant.step: advance (q, dq, z) by ``period`` [s] with u, F_d [N m] held; gc: add G(q_k) to the
    held torque outside the controller (Plant's gravity_compensation). Returns (q0, q1, v0, v1, z0,
    z1, number of refined substeps)."""
    ud0, ud1 = u0 - d0, u1 - d1
    if gc:
        G0, G1 = _gravity(cf, q0, q1)
        ud0, ud1 = ud0 + G0, ud1 + G1
    h = period / substeps
    nref = 0
    for _ in range(substeps):
        n = _substep(cf, fp, fr, q0, q1, v0, v1, z0, z1, ud0, ud1, h, v0, v1)
        if fr and refine > 1 and _needs_refine(v0, v1, n[2], n[3], v_small, dv_rel):
            nref += 1
            hr = h / refine
            qr0, qr1, vr0, vr1, zr0, zr1 = q0, q1, v0, v1, z0, z1
            for j in range(refine):
                s = (j + 0.5) / refine
                vm0 = v0 + s * (n[2] - v0)
                vm1 = v1 + s * (n[3] - v1)
                qr0, qr1, vr0, vr1, zr0, zr1 = _substep(
                    cf, fp, fr, qr0, qr1, vr0, vr1, zr0, zr1, ud0, ud1, hr, vm0, vm1
                )
            n = (qr0, qr1, vr0, vr1, zr0, zr1)
        q0, q1, v0, v1, z0, z1 = n
    return q0, q1, v0, v1, z0, z1, nref
