"""The plant's step of both engines, written once: LuGre's exact bristle step, RK4 with
refinement (toolkit.plant), on one plant's rigid-body solve, for NJ joints.

This file is a template, as toolkit/batch/_loop.py is: toolkit/batch/compile.py copies it for
each (plant, joint count) pair, replacing the import line marked ``# <plant>`` with the plant's
module and the joint count ``NJ`` (``# <n>``), into a module whose name carries the hash of every
source it compiles. numba caches it (``cache=True``), and every law's run loop on that plant
calls the cached step instead of compiling it again (about 4 s of each law's first compile).
As imported here it is the closed form for 2 joints (a valid module, for linting and reading).
Units: SI.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..physics import bristle
from . import _plant_cf as plant  # <plant>

NJ = 2  # <n> joints of the plant step (the generated module's own count; the template's: 2)

# The plant step works in one flat float64 array x (numba counts the references of every array it
# passes or slices, which would cost more than the 2R solve; one array is one count per call), in
# blocks of NJ: the state (q, v, z) and the substep's end state, the torque without the bristles',
# a stage's torque and offset, the RK4 stages' rates and accelerations, the refinement's predictor
# rates and its running state, the held torque u - F_d; then the LuGre rows (NJ x 6: Fs, Fc, vs,
# sigma0, sigma1, sigma2), the plant's constants (plant.row_length(NJ)) and its scratch
# (plant.scratch_length(NJ)).
_Q, _V, _Z, _QN, _VN, _ZN, _TU, _TAU, _OFF, _A, _W, _B, _X, _CC, _Y, _D, _VM, _QR, _VR, _ZR, _UD = (
    k * NJ for k in range(21)
)
_FP = 21 * NJ
_PM = _FP + 6 * NJ
_WS = _PM + plant.row_length(NJ)
NX = _WS + plant.scratch_length(NJ)


@njit(cache=False)  # a call, not inlined: the step compiles in 2.4 s instead of 4.3 s, at the same speed
def _substep(x, fr, iq, iv, iz, h, ivf, jq, jv, jz):
    """One RK4 substep of length h [s] of x (see NX) from the state at x[iq], x[iv], x[iz] (NJ
    each) into x[jq], x[jv], x[jz] (which may be the same blocks), with the held torque x[_UD]
    [N m] and the bristle rates frozen at x[ivf] [rad/s]."""
    for i in range(NJ):
        if fr:
            f = _FP + 6 * i
            F, z1 = bristle(x[f], x[f + 1], x[f + 2], x[f + 3], x[f + 4], x[ivf + i], x[iz + i], h)
            x[_TU + i] = x[_UD + i] - F
            x[jz + i] = z1
        else:
            x[_TU + i] = x[_UD + i]
            x[jz + i] = x[iz + i]
    hh = 0.5 * h
    plant.prepare(x, _PM, _WS, iq)
    c = 1.0 if fr else 0.0  # viscous damping sigma2 only with friction
    for i in range(NJ):
        x[_OFF + i] = 0.0
        x[_TAU + i] = x[_TU + i] - c * x[_FP + 6 * i + 5] * x[iv + i]
    plant.accel(x, _PM, _WS, iq, _OFF, iv, _TAU, _A)
    for i in range(NJ):
        x[_W + i] = x[iv + i] + hh * x[_A + i]
        x[_OFF + i] = hh * x[iv + i]
        x[_TAU + i] = x[_TU + i] - c * x[_FP + 6 * i + 5] * x[_W + i]
    plant.accel(x, _PM, _WS, iq, _OFF, _W, _TAU, _B)
    for i in range(NJ):
        x[_X + i] = x[iv + i] + hh * x[_B + i]
        x[_OFF + i] = hh * x[_W + i]
        x[_TAU + i] = x[_TU + i] - c * x[_FP + 6 * i + 5] * x[_X + i]
    plant.accel(x, _PM, _WS, iq, _OFF, _X, _TAU, _CC)
    for i in range(NJ):
        x[_Y + i] = x[iv + i] + h * x[_CC + i]
        x[_OFF + i] = h * x[_X + i]
        x[_TAU + i] = x[_TU + i] - c * x[_FP + 6 * i + 5] * x[_Y + i]
    plant.accel(x, _PM, _WS, iq, _OFF, _Y, _TAU, _D)
    h6 = h / 6.0
    for i in range(NJ):
        q, v = x[iq + i], x[iv + i]
        x[jq + i] = q + h6 * (v + 2.0 * (x[_W + i] + x[_X + i]) + x[_Y + i])
        x[jv + i] = v + h6 * (x[_A + i] + 2.0 * (x[_B + i] + x[_CC + i]) + x[_D + i])


@njit(cache=False, inline="always")
def _needs_refine(x, ia, ib, v_small, dv_rel):
    """True where a rate is small or reverses in the step, or changes by more than dv_rel of itself."""
    for i in range(NJ):
        a, b = x[ia + i], x[ib + i]
        if a * b <= 0.0 or min(abs(a), abs(b)) < v_small or abs(b - a) > dv_rel * abs(a):
            return True
    return False


@njit(cache=True)
def plant_step(x, fr, period, substeps, refine, v_small, dv_rel):
    """Advance the state (q, v, z) [rad, rad/s, rad] in x[_Q], x[_V], x[_Z] by ``period`` [s] with
    the torque x[_UD] = u - F_d [N m] held (LuGre's exact bristle step, RK4, refinement:
    toolkit.plant). Returns the number of refined substeps."""
    h = period / substeps
    nref = 0
    # the offsets as int64 values, not the literals of each call site: _substep compiles once, not twice
    q, v, z, qn, vn, zn = np.int64(_Q), np.int64(_V), np.int64(_Z), np.int64(_QN), np.int64(_VN), np.int64(_ZN)
    qr, vr, zr, vm = np.int64(_QR), np.int64(_VR), np.int64(_ZR), np.int64(_VM)
    for _ in range(substeps):
        _substep(x, fr, q, v, z, h, v, qn, vn, zn)
        if fr and refine > 1 and _needs_refine(x, _V, _VN, v_small, dv_rel):
            nref += 1
            hr = h / refine
            for i in range(NJ):
                x[_QR + i], x[_VR + i], x[_ZR + i] = x[_Q + i], x[_V + i], x[_Z + i]
            for j in range(refine):
                s = (j + 0.5) / refine  # predictor rate at the substep's midpoint
                for i in range(NJ):
                    x[_VM + i] = x[_V + i] + s * (x[_VN + i] - x[_V + i])
                _substep(x, fr, qr, vr, zr, hr, vm, qr, vr, zr)
            for i in range(NJ):
                x[_QN + i], x[_VN + i], x[_ZN + i] = x[_QR + i], x[_VR + i], x[_ZR + i]
        for i in range(NJ):
            x[_Q + i], x[_V + i], x[_Z + i] = x[_QN + i], x[_VN + i], x[_ZN + i]
    return nref


@njit(cache=True)
def plant_scratch(pm, fp):
    """A fresh x (NX,) holding the plant's constants pm and the LuGre rows fp (NJ, 6)."""
    x = np.zeros(NX)
    for i in range(min(pm.shape[0], _WS - _PM)):  # a padded row: its first row_length(NJ) entries
        x[_PM + i] = pm[i]
    for i in range(NJ):
        for j in range(6):
            x[_FP + 6 * i + j] = fp[i, j]
    return x


@njit(cache=True)
def step_once(pm, fp, fr, q, v, z, u, d, period, substeps, refine, v_small, dv_rel, gcomp):
    """One period of the plant for a Python caller (toolkit.simulate.step_plant): (q, v, z) (NJ,)
    [rad, rad/s, rad] advanced in place with u, d [N m] held (and G(q_k) of the plant's model added
    if gcomp); returns the number of refined substeps."""
    x = plant_scratch(pm, fp)
    gv = np.zeros(NJ)
    if gcomp:
        plant.gravity(pm, plant.workspace(pm), q, gv)
    for i in range(NJ):
        x[_UD + i] = u[i] - d[i] + gv[i] if gcomp else u[i] - d[i]
        x[_Q + i], x[_V + i], x[_Z + i] = q[i], v[i], z[i]
    nr = plant_step(x, fr, period, substeps, refine, v_small, dv_rel)
    for i in range(NJ):
        q[i], v[i], z[i] = x[_Q + i], x[_V + i], x[_Z + i]
    return nr
