"""Compiled (numba) kernels of the batch engine: the laws of :mod:`toolkit.controllers`, the plant
of :mod:`toolkit.plant` (the planar 2R closed form of :class:`toolkit.closed_form.Planar2R`, forward
and inverse dynamics; LuGre's exact bristle step, RK4, refinement) and the sampled-data loop of
:mod:`toolkit.simulate`, for one run per call of :func:`_run_one`, with per-run parameters in the
rows of one float matrix ``P`` (N, NCOL).

The arithmetic follows the Python path operation by operation (same order of the floating-point
operations) wherever it decides the trajectory, so that a run agrees with
``simulate(Plant(...), controller)`` to rounding (the tests bound max |q - q_run| by 1e-12 rad).
The differences, each a few ulp: the rigid-body accelerations come from the closed form solved as
a 2 x 2 system instead of Pinocchio's ABA; the cosines and sines of the RK4 stages 2-4 come from
those of the substep's start by angle addition (:func:`_turn`); the RBF Gaussians are products of
per-axis exponentials (:func:`_estimate`).

One file on purpose: numba's cache (``cache=True``) is keyed by the stamp of the file of the
function compiled, and a compiled function carries the code of the jitted functions it calls. A
law here calling a plant in another file would keep running the old plant from the cache after
the plant's file changed (tests/test_batch.py checks that every jitted function here is defined
here).

Units: SI throughout (rad, rad/s, N m, kg, m, s); see :mod:`toolkit.batch.params` for every column.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# -- law and stop codes ----------------------------------------------------------------------------
LAW_CODES = {"zero": 0, "pd": 1, "smc": 2, "ftsmc": 3, "bsmc": 4, "known_model": 5, "logblf": 6}
STOP_NONE, STOP_FUNNEL, STOP_TORQUE, STOP_STATE, STOP_INITIAL = 0, 1, 2, 3, 4

# -- the column layout of P (name, width); every column is documented in toolkit.batch.params ------
FIELDS = (
    ("m1", 1), ("m2", 1), ("I1", 1), ("I2", 1), ("c1", 2), ("p", 2), ("c2", 2), ("s2", 1), ("g_plane", 2),
    ("friction", 1), ("Fs", 2), ("Fc", 2), ("vs", 2), ("sigma0", 2), ("sigma1", 2), ("sigma2", 2),
    ("substeps", 1), ("refine", 1), ("v_small", 1), ("dv_rel", 1), ("period", 1),
    ("q0", 2), ("dq0", 2), ("z0", 2),
    ("ref_amplitude", 2), ("ref_omega", 2), ("ref_offset", 2),
    ("dist_constant", 2), ("dist_amplitude", 2), ("dist_frequency", 2),
    ("rho_0", 2), ("rho_ss", 2), ("alpha", 2),
    ("c", 2), ("k", 2), ("varsigma", 2), ("M_n", 2), ("kp", 2), ("kd", 2),
    ("beta", 2), ("gamma", 2), ("K1", 2), ("K2", 2), ("zeta", 2), ("g", 2), ("k1", 2), ("k2", 2),
    ("eta_f", 2), ("eta_f_leak", 2), ("eta_s", 2), ("eta_s_leak", 2), ("q_scale", 1), ("dq_scale", 1),
    ("rms_window", 2), ("du_threshold", 1), ("hf_window", 1), ("gravity_compensation", 1),
)  # fmt: skip


def _offsets():
    out, at = {}, 0
    for name, width in FIELDS:
        out[name] = at
        at += width
    return out, at


COL, NCOL = _offsets()
(_M1, _M2, _I1, _I2, _C1, _P, _C2, _S2, _GP, _FR, _FS, _FC, _VS, _S0, _S1, _SG2, _SUB, _REF, _VSM, _DVR, _T) = (
    COL[n]
    for n in (
        "m1", "m2", "I1", "I2", "c1", "p", "c2", "s2", "g_plane", "friction", "Fs", "Fc", "vs", "sigma0",
        "sigma1", "sigma2", "substeps", "refine", "v_small", "dv_rel", "period",
    )
)  # fmt: skip
(_Q0, _DQ0, _Z0, _RA, _RW, _RO, _DC, _DA, _DF, _R0, _RSS, _AL) = (
    COL[n]
    for n in (
        "q0", "dq0", "z0", "ref_amplitude", "ref_omega", "ref_offset", "dist_constant", "dist_amplitude",
        "dist_frequency", "rho_0", "rho_ss", "alpha",
    )
)  # fmt: skip
(_GC, _GK, _VSG, _MN, _KP, _KD, _BE, _GA, _K1, _K2, _ZE, _GS, _LK1, _LK2) = (
    COL[n] for n in ("c", "k", "varsigma", "M_n", "kp", "kd", "beta", "gamma", "K1", "K2", "zeta", "g", "k1", "k2")
)
_GCOMP = COL["gravity_compensation"]
(_EF, _EFL, _ES, _ESL, _QS, _DQS, _RMSW, _DUT, _HFW) = (
    COL[n]
    for n in ("eta_f", "eta_f_leak", "eta_s", "eta_s_leak", "q_scale", "dq_scale", "rms_window", "du_threshold",
              "hf_window")
)  # fmt: skip

# -- outputs -----------------------------------------------------------------------------------------
OUT_FIELDS = (
    "max_abs_xi", "violation_fraction", "first_violation_time", "rms_error", "max_abs_xi_window", "max_abs_u",
    "total_variation_u", "hf_rms_u", "du_fraction", "final_W_norm", "final_sigma_hat",
)  # fmt: skip
NOUT = 2 * len(OUT_FIELDS) + 1  # per joint pairs, then stop_time
(_OXI, _OVF, _OFV, _ORMS, _OXW, _OU, _OTV, _OHF, _ODU, _OW, _OSG) = (2 * i for i in range(len(OUT_FIELDS)))
_OSTOP = 2 * len(OUT_FIELDS)
OUT_INT = ("stop_step", "stop_code", "steps", "refined_steps")
# trace channels (two per name): at samples (q, dq, z, q_des, dq_des, ddq_des); per step (u, F_d, s,
# F_hat, W_norm, sigma_hat, aux, rho); aux: V of BSMC (0.5 s^2 / (1 - xi^2)) and of logblf, ds_target
# of the known model
TRACE_STATE = ("q", "dq", "z", "q_des", "dq_des", "ddq_des")
TRACE_STEP = ("u", "tau_dist", "s", "F_hat", "W_norm", "sigma_hat", "aux", "rho")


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


# Taylor coefficients of sin (1/3!, ..., 1/9!) and cos (1/2!, ..., 1/10!) for _turn
_TS3, _TS5, _TS7, _TS9 = 1.0 / 6.0, 1.0 / 120.0, 1.0 / 5040.0, 1.0 / 362880.0
_TC2, _TC4, _TC6, _TC8, _TC10 = 0.5, 1.0 / 24.0, 1.0 / 720.0, 1.0 / 40320.0, 1.0 / 3628800.0


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def _fd_sc(cf, c0, s0, c1, s1, v0, v1, t0, t1):
    """Forward dynamics q'' = M^-1 (tau - C v - G) [rad/s^2] from the cosines and sines of q."""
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


# =========================================================================================================
# RBF network and adaptive laws (toolkit.rbf, toolkit.controllers._adaptive)
# =========================================================================================================
@njit(cache=True, inline="always")  # inlined: ~6 % less per step, same bits
def _advance(W, sg, phi, rW, rS, dt, ef0, ef1, efl0, efl1, es0, es1, esl0, esl1):
    """Explicit Euler of eqs. 28-29 over dt [s] with the previous sample's regressors (in place)."""
    U = W.shape[1]
    a0, a1 = dt * ef0, dt * ef1
    for u in range(U):
        W[0, u] = W[0, u] + a0 * (rW[0] * phi[0, u] - efl0 * W[0, u])
        W[1, u] = W[1, u] + a1 * (rW[1] * phi[1, u] - efl1 * W[1, u])
    sg[0] = sg[0] + dt * es0 * (rS[0] - esl0 * sg[0])
    sg[1] = sg[1] + dt * es1 * (rS[1] - esl1 * sg[1])


@njit(cache=True, inline="always")  # inlined: ~6 % less per step, same bits
def _estimate(W, phi, cen, inv2s2, q0, q1, v0, v1, qs, dqs, ex):
    """Phi_i(X_i) (in place, eqs. 11-12) and W^_i^T Phi_i per joint. The Gaussian of the lattice
    unit (a, b) is evaluated as exp(-da^2 k) exp(-db^2 k) (2 x grid exponentials per joint instead
    of grid^2); it differs from toolkit.rbf's exp(-(da^2 + db^2) k) by a few ulp. ex: (4, grid)
    work array."""
    G = ex.shape[1]
    X00, X01, X10, X11 = q0 / qs, v0 / dqs, q1 / qs, v1 / dqs
    for a in range(G):
        c = cen[a * G, 0]  # the lattice's axis values (centres[u] = (g[u // G], g[u % G]))
        d = X00 - c
        ex[0, a] = math.exp(-(d * d) * inv2s2)
        d = X10 - c
        ex[2, a] = math.exp(-(d * d) * inv2s2)
        c = cen[a, 1]
        d = X01 - c
        ex[1, a] = math.exp(-(d * d) * inv2s2)
        d = X11 - c
        ex[3, a] = math.exp(-(d * d) * inv2s2)
    F0 = 0.0
    F1 = 0.0
    for a in range(G):
        for b in range(G):
            u = a * G + b
            phi[0, u] = ex[0, a] * ex[1, b]
            phi[1, u] = ex[2, a] * ex[3, b]
            F0 += W[0, u] * phi[0, u]
            F1 += W[1, u] * phi[1, u]
    return F0, F1


@njit(cache=True)
def _norms(W, sg, has_sigma, W_fin, s_fin):
    """||W^_i|| and sigma^_i into W_fin, s_fin (NaN sigma^ for a law without one)."""
    for i in range(2):
        acc = 0.0
        for j in range(W.shape[1]):
            acc += W[i, j] * W[i, j]
        W_fin[i] = math.sqrt(acc)
        s_fin[i] = sg[i] if has_sigma else np.nan


@njit(cache=True, inline="always")
def _sgn(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(cache=True, inline="always")
def _sig(x, a):
    """|x|^a sign(x)."""
    return abs(x) ** a * _sgn(x)


@njit(cache=True, inline="always")
def _trace_reference(trx, row, j, qd, dqd, ddqd):
    """q_d, q_d', q_d'' of the sample into state channels 6-11 of trace row ``row``, slot j."""
    trx[row, j, 6], trx[row, j, 7], trx[row, j, 8] = qd[0], qd[1], dqd[0]
    trx[row, j, 9], trx[row, j, 10], trx[row, j, 11] = dqd[1], ddqd[0], ddqd[1]


# =========================================================================================================
# one run
# =========================================================================================================
@njit(cache=True)
def _run_one(r, law, variant, P, K, cen, inv2s2, outf, outi, every, trx, trs, tr_row):
    """Run row r of P for K[r] periods. variant: 1 = 'printed' (smc, ftsmc, bsmc) or 'exact'
    (logblf), 0 = the other. Writes outf[r], outi[r] and, if every > 0 and tr_row >= 0, every
    every-th sample into row tr_row of the traces trx (states) and trs (per-step values)."""
    if tr_row < 0:
        every = 0
    T = P[r, _T]
    Kr = K[r]
    cf = cf_derive(
        P[r, _M1], P[r, _M2], P[r, _I1], P[r, _I2], P[r, _C1], P[r, _C1 + 1], P[r, _P], P[r, _P + 1],
        P[r, _C2], P[r, _C2 + 1], P[r, _S2], P[r, _GP], P[r, _GP + 1],
    )  # fmt: skip
    fr = P[r, _FR] > 0.5
    fp = np.empty((2, 6))
    for i in range(2):
        fp[i, 0], fp[i, 1], fp[i, 2] = P[r, _FS + i], P[r, _FC + i], P[r, _VS + i]
        fp[i, 3], fp[i, 4], fp[i, 5] = P[r, _S0 + i], P[r, _S1 + i], P[r, _SG2 + i]
    substeps, refine = int(P[r, _SUB]), int(P[r, _REF])
    v_small, dv_rel = P[r, _VSM], P[r, _DVR]
    gcomp = P[r, _GCOMP] > 0.5
    q0, q1 = P[r, _Q0], P[r, _Q0 + 1]
    v0, v1 = P[r, _DQ0], P[r, _DQ0 + 1]
    z0, z1 = P[r, _Z0], P[r, _Z0 + 1]
    adaptive = law == 2 or law == 3 or law == 4 or (law == 6 and variant == 0)
    has_sigma = law == 2 or law == 4 or law == 6
    U = cen.shape[0]
    W = np.zeros((2, U))
    phi = np.zeros((2, U))
    grid = int(round(math.sqrt(U)))
    rbf_ex = np.empty((4, grid))
    sg = np.zeros(2)
    rW = np.zeros(2)
    rS = np.zeros(2)
    ef0, ef1, efl0, efl1 = P[r, _EF], P[r, _EF + 1], P[r, _EFL], P[r, _EFL + 1]
    es0, es1, esl0, esl1 = P[r, _ES], P[r, _ES + 1], P[r, _ESL], P[r, _ESL + 1]
    if not has_sigma:
        es0 = es1 = esl0 = esl1 = 0.0
    qs, dqs = P[r, _QS], P[r, _DQS]
    pending = False
    t_prev = 0.0
    # metrics
    xmax = np.zeros(2)
    xwin = np.zeros(2)
    nviol = np.zeros(2)
    fviol = np.full(2, -1.0)
    sse = np.zeros(2)
    nwin = 0
    umax = np.zeros(2)
    tv = np.zeros(2)
    ndu = np.zeros(2)
    hf = np.zeros(2)
    nhf = 0
    hw = int(P[r, _HFW])
    hh = hw // 2
    buf = np.zeros((2, hw))
    bsum = np.zeros(2)
    W_fin = np.full(2, np.nan)
    s_fin = np.full(2, np.nan)
    u_prev0 = 0.0
    u_prev1 = 0.0
    lo, hi, dut = P[r, _RMSW], P[r, _RMSW + 1], P[r, _DUT]
    code = STOP_NONE
    cut = Kr
    nref = 0
    e = np.empty(2)
    de = np.empty(2)
    qd = np.empty(2)
    dqd = np.empty(2)
    ddqd = np.empty(2)
    rho = np.empty(2)
    drho = np.empty(2)
    ddrho = np.empty(2)
    u = np.empty(2)
    sv = np.zeros(2)
    Fh = np.zeros(2)
    aux = np.zeros(2)
    same_alpha = P[r, _AL] == P[r, _AL + 1]  # one exp for both joints' funnels (the same number)
    # no sin for a joint with no sinusoidal disturbance (0 sin = 0), unless its phase overflows within
    # the run (0 sin(inf) is NaN on the reference path: the same stop here)
    wd0, wd1 = 2.0 * math.pi * P[r, _DF], 2.0 * math.pi * P[r, _DF + 1]  # as the phase below is evaluated
    dist_sin0 = P[r, _DA] != 0.0 or not (math.isfinite(wd0) and math.isfinite(wd0 * (T * Kr)))
    dist_sin1 = P[r, _DA + 1] != 0.0 or not (math.isfinite(wd1) and math.isfinite(wd1 * (T * Kr)))
    for k in range(Kr + 1):
        tk = k * T
        ex = 0.0
        for i in range(2):
            A, w = P[r, _RA + i], P[r, _RW + i]
            sn, cs = math.sin(w * tk), math.cos(w * tk)
            qd[i] = P[r, _RO + i] + A * sn
            dqd[i] = A * w * cs
            ddqd[i] = -A * (w * w) * sn
            r0, rs, al = P[r, _R0 + i], P[r, _RSS + i], P[r, _AL + i]
            if i == 0 or not same_alpha:
                ex = math.exp(-al * tk)
            rho[i] = (r0 - rs) * ex + rs
            drho[i] = -al * (r0 - rs) * ex
            ddrho[i] = al * al * (r0 - rs) * ex
        e[0], e[1] = q0 - qd[0], q1 - qd[1]
        de[0], de[1] = v0 - dqd[0], v1 - dqd[1]
        # metrics at sample k (states 0..cut)
        inwin = tk >= lo - 1e-12 and tk <= hi + 1e-12
        if inwin:
            nwin += 1
        for i in range(2):
            x = abs(e[i]) / rho[i]
            if x > xmax[i] or x != x:
                xmax[i] = x
            if x >= 1.0:
                nviol[i] += 1.0
                if fviol[i] < 0.0:
                    fviol[i] = tk
            if inwin:
                sse[i] += e[i] * e[i]
                if x > xwin[i] or x != x:
                    xwin[i] = x
        if k == Kr:
            break
        if k == 0 and (law == 4 or law == 6):  # check_initial: |e(0)| < rho(0)
            if abs(e[0]) >= rho[0] or abs(e[1]) >= rho[1]:
                code, cut = STOP_INITIAL, 0
                break
        # ---- control at t_k --------------------------------------------------------------------------
        stop = False
        if law == 4:  # BSMC stops when |xi_i| >= 1 (before its estimates move: they stay those of k - 1)
            for i in range(2):
                if abs(e[i] / rho[i]) >= 1.0:
                    stop = True
        elif law == 6:  # logblf stops when D_i = rho_i^2 - e_i^2 <= 0
            for i in range(2):
                if rho[i] * rho[i] - e[i] * e[i] <= 0.0:
                    stop = True
        if stop:
            code, cut = STOP_FUNNEL, k
            break
        if adaptive and pending:
            _advance(W, sg, phi, rW, rS, tk - t_prev, ef0, ef1, efl0, efl1, es0, es1, esl0, esl1)
        if law == 0:
            u[0] = 0.0
            u[1] = 0.0
        elif law == 1:  # PD + gravity
            G0, G1 = _gravity(cf, q0, q1)
            u[0] = G0 - P[r, _KP] * e[0] - P[r, _KD] * de[0]
            u[1] = G1 - P[r, _KP + 1] * e[1] - P[r, _KD + 1] * de[1]
        elif law == 2:  # SMC, eq. 37
            ce = 1.0 if variant == 0 else 0.0
            F0, F1 = _estimate(W, phi, cen, inv2s2, q0, q1, v0, v1, qs, dqs, rbf_ex)
            Fh[0], Fh[1] = F0, F1
            for i in range(2):
                c, vs = P[r, _GC + i], P[r, _VSG + i]
                s = de[i] + c * e[i]
                sv[i] = s
                u[i] = P[r, _MN + i] * (
                    -Fh[i] - P[r, _GK + i] * s - ce * c * de[i] + ddqd[i] - sg[i] * s / (abs(s) + vs)
                )
                rW[i] = s
                rS[i] = s * s / (abs(s) + vs)
        elif law == 3:  # FTSMC, eqs. 36-39
            F0, F1 = _estimate(W, phi, cen, inv2s2, q0, q1, v0, v1, qs, dqs, rbf_ex)
            Fh[0], Fh[1] = F0, F1
            for i in range(2):
                be, ga = P[r, _BE + i], P[r, _GA + i]
                S = e[i] + be * _sig(de[i], ga)
                sv[i] = S
                terms = _sig(de[i], 2.0 - ga) / (be * ga) + P[r, _K1 + i] * S + P[r, _K2 + i] * _sig(S, P[r, _ZE + i])
                if variant == 0:
                    u[i] = P[r, _MN + i] * (ddqd[i] - Fh[i] - terms)
                else:
                    u[i] = Fh[i] - P[r, _MN + i] * (ddqd[i] + terms)
                rW[i] = S
                rS[i] = 0.0
        elif law == 4:  # BSMC, eqs. 7, 9, 17, 27-29
            for i in range(2):
                if abs(e[i] / rho[i]) >= 1.0:
                    stop = True
            if not stop:
                F0, F1 = _estimate(W, phi, cen, inv2s2, q0, q1, v0, v1, qs, dqs, rbf_ex)
                Fh[0], Fh[1] = F0, F1
                b = 2.0 if variant == 1 else 1.0
                for i in range(2):
                    c, vs = P[r, _GC + i], P[r, _VSG + i]
                    xi = e[i] / rho[i]
                    dxi = (de[i] - xi * drho[i]) / rho[i]
                    s = c * xi + dxi
                    theta = c * (de[i] - xi * drho[i])
                    sv[i] = s
                    bar = 1.0 - xi * xi
                    robust = sg[i] * s / (bar * (abs(s) + vs))
                    barrier = b * rho[i] * s * xi * dxi / bar
                    u[i] = P[r, _MN + i] * (-Fh[i] - P[r, _GK + i] * rho[i] * s + ddqd[i] - theta - robust - barrier)
                    aux[i] = 0.5 * s * s / bar  # V, the barrier part of eq. 24 (recorded by BSMC)
                    rW[i] = s / rho[i] if variant == 1 else s / (rho[i] * bar)
                    rS[i] = s * s / (rho[i] * bar * (abs(s) + vs))
        elif law == 5:  # known model, eq. 20 (computed torque)
            acc = np.empty(2)
            for i in range(2):
                c = P[r, _GC + i]
                xi = e[i] / rho[i]
                dxi = (de[i] - xi * drho[i]) / rho[i]
                s = c * xi + dxi
                theta = c * (de[i] - xi * drho[i])
                lam = -(dxi * drho[i] + xi * ddrho[i]) - (de[i] * drho[i] - xi * drho[i] * drho[i]) / rho[i]
                ds = -P[r, _GK + i] * s - P[r, _GS + i] * _sgn(s)
                sv[i] = s
                aux[i] = ds
                acc[i] = ddqd[i] - theta - lam + rho[i] * ds
            u[0], u[1] = _id(cf, q0, q1, v0, v1, acc[0], acc[1])
        else:  # log-barrier backstepping (toolkit.controllers.logblf)
            Dm = np.empty(2)
            da = np.empty(2)
            z2 = np.empty(2)
            beta = P[r, _BE]
            for i in range(2):
                D = rho[i] * rho[i] - e[i] * e[i]
                rr = drho[i] / rho[i]
                dr = (ddrho[i] * rho[i] - drho[i] * drho[i]) / (rho[i] * rho[i])
                kappa = math.sqrt(rr * rr + beta)
                dkappa = rr * dr / kappa
                k1 = P[r, _LK1 + i]
                alpha = -(k1 + kappa) * e[i]
                da[i] = -dkappa * e[i] - (k1 + kappa) * de[i]
                z2[i] = de[i] - alpha
                Dm[i] = D
                if D <= 0.0:
                    stop = True
            if not stop:
                for i in range(2):
                    sv[i] = z2[i]
                    aux[i] = 0.5 * math.log(rho[i] * rho[i] / Dm[i]) + 0.5 * z2[i] * z2[i]
                if variant == 1:
                    acc = np.empty(2)
                    for i in range(2):
                        acc[i] = ddqd[i] + da[i] - P[r, _LK2 + i] * z2[i] - e[i] / Dm[i]
                    u[0], u[1] = _id(cf, q0, q1, v0, v1, acc[0], acc[1])
                else:
                    F0, F1 = _estimate(W, phi, cen, inv2s2, q0, q1, v0, v1, qs, dqs, rbf_ex)
                    Fh[0], Fh[1] = F0, F1
                    for i in range(2):
                        vs = P[r, _VSG + i]
                        robust = sg[i] * z2[i] / (abs(z2[i]) + vs)
                        u[i] = P[r, _MN + i] * (
                            ddqd[i] + da[i] - Fh[i] - P[r, _LK2 + i] * z2[i] - e[i] / Dm[i] - robust
                        )
                        rW[i] = z2[i]
                        rS[i] = z2[i] * z2[i] / (abs(z2[i]) + vs)
        if stop:
            code, cut = STOP_FUNNEL, k
            break
        if adaptive:
            pending = True
            t_prev = tk
        if not math.isfinite(u[0] + u[1]):
            code, cut = STOP_TORQUE, k
            break
        if adaptive and every > 0 and k % every == 0:
            _norms(W, sg, has_sigma, W_fin, s_fin)
        d0, d1 = P[r, _DC], P[r, _DC + 1]
        if dist_sin0:
            d0 = d0 + P[r, _DA] * math.sin(2.0 * math.pi * P[r, _DF] * tk)
        if dist_sin1:
            d1 = d1 + P[r, _DA + 1] * math.sin(2.0 * math.pi * P[r, _DF + 1] * tk)
        # ---- metrics of u -------------------------------------------------------------------------------
        for i in range(2):
            ui = u[i]
            if abs(ui) > umax[i]:
                umax[i] = abs(ui)
            if k > 0:
                du = abs(ui - (u_prev0 if i == 0 else u_prev1))
                tv[i] += du
                if du > dut:
                    ndu[i] += 1.0
            slot = k % hw
            if k >= hw:
                bsum[i] -= buf[i, slot]
            buf[i, slot] = ui
            bsum[i] += ui
            if slot == hw - 1:  # re-sum exactly once per window (no drift of the running sum)
                acc3 = 0.0
                for j in range(hw):
                    acc3 += buf[i, j]
                bsum[i] = acc3
            if k >= hw - 1:
                dev = buf[i, (k - hh) % hw] - bsum[i] / hw
                hf[i] += dev * dev
        if k >= hw - 1:
            nhf += 1
        u_prev0, u_prev1 = u[0], u[1]
        # ---- traces -----------------------------------------------------------------------------------
        if every > 0 and k % every == 0:
            j = k // every
            trx[tr_row, j, 0], trx[tr_row, j, 1], trx[tr_row, j, 2] = q0, q1, v0
            trx[tr_row, j, 3], trx[tr_row, j, 4], trx[tr_row, j, 5] = v1, z0, z1
            _trace_reference(trx, tr_row, j, qd, dqd, ddqd)
            trs[tr_row, j, 14], trs[tr_row, j, 15] = rho[0], rho[1]
            trs[tr_row, j, 0], trs[tr_row, j, 1], trs[tr_row, j, 2], trs[tr_row, j, 3] = u[0], u[1], d0, d1
            trs[tr_row, j, 4], trs[tr_row, j, 5], trs[tr_row, j, 6], trs[tr_row, j, 7] = sv[0], sv[1], Fh[0], Fh[1]
            trs[tr_row, j, 8], trs[tr_row, j, 9] = W_fin[0], W_fin[1]
            trs[tr_row, j, 10], trs[tr_row, j, 11] = s_fin[0], s_fin[1]
            trs[tr_row, j, 12], trs[tr_row, j, 13] = aux[0], aux[1]
        # ---- plant ------------------------------------------------------------------------------------
        q0, q1, v0, v1, z0, z1, nr = plant_step(
            cf, fp, fr, q0, q1, v0, v1, z0, z1, u[0], u[1], d0, d1, T, substeps, refine, v_small, dv_rel, gcomp
        )
        nref += nr
        if not math.isfinite(q0 + q1 + v0 + v1 + z0 + z1):
            code, cut = STOP_STATE, k
            break
    if every > 0 and cut % every == 0 and code != STOP_STATE:  # the last sample (a failed step's is stored)
        j = cut // every
        trx[tr_row, j, 0], trx[tr_row, j, 1], trx[tr_row, j, 2] = q0, q1, v0
        trx[tr_row, j, 3], trx[tr_row, j, 4], trx[tr_row, j, 5] = v1, z0, z1
        _trace_reference(trx, tr_row, j, qd, dqd, ddqd)
    if adaptive and cut > 0:  # the estimates of the last control sample (those used at step cut - 1)
        _norms(W, sg, has_sigma, W_fin, s_fin)
    n_samples = cut + 1
    for i in range(2):
        outf[r, _OXI + i] = xmax[i]
        outf[r, _OVF + i] = nviol[i] / n_samples
        outf[r, _OFV + i] = fviol[i] if fviol[i] >= 0.0 else np.nan
        outf[r, _ORMS + i] = math.sqrt(sse[i] / nwin) if nwin > 0 else np.nan
        outf[r, _OXW + i] = xwin[i] if nwin > 0 else np.nan
        outf[r, _OU + i] = umax[i] if cut > 0 else np.nan
        outf[r, _OTV + i] = tv[i]
        outf[r, _OHF + i] = math.sqrt(hf[i] / nhf) if nhf > 0 else np.nan
        outf[r, _ODU + i] = ndu[i] / (cut - 1) if cut > 1 else np.nan
        outf[r, _OW + i] = W_fin[i]
        outf[r, _OSG + i] = s_fin[i]
    outf[r, _OSTOP] = cut * T
    outi[r, 0], outi[r, 1], outi[r, 2], outi[r, 3] = cut, code, Kr, nref


@njit(cache=True)
def run_serial(law, variant, P, K, cen, inv2s2, outf, outi, every, trx, trs, tr_idx):
    """Every run in turn, on the calling thread (no threading layer: safe inside Dask workers)."""
    for r in range(P.shape[0]):
        _run_one(r, law, variant, P, K, cen, inv2s2, outf, outi, every, trx, trs, tr_idx[r])


@njit(cache=True, parallel=True)
def run_parallel(law, variant, P, K, cen, inv2s2, outf, outi, every, trx, trs, tr_idx, order):
    """Every run, one per iteration of a prange over a shuffled order (balances early stops across
    the static chunks of the threading layer); NUMBA_NUM_THREADS / numba.set_num_threads apply."""
    for j in prange(order.shape[0]):
        r = order[j]
        _run_one(r, law, variant, P, K, cen, inv2s2, outf, outi, every, trx, trs, tr_idx[r])
