"""The run loop of both engines, written once: sample the reference and the funnel, call the law's
compiled step, apply the controller's model where the law asks for it, hold u and F_d, advance the
plant (LuGre's exact bristle step + RK4 with refinement, toolkit.plant), accumulate the metrics of
toolkit.metric_defs, trace every ``every``-th sample.

This file is a template: toolkit/batch/compile.py copies it for each (law, plant) pair, replacing
the import lines marked ``# <law>``, ``# <init>``, ``# <plant>`` and ``# <step>`` with the law's
step and working state, the plant's module and the plant's generated step module
(toolkit/batch/_step.py, compiled once per plant and joint count), and the joint count ``NJ``
(``# <n>``) (_plant_cf: the compiled closed form; _plant_pin: Pinocchio's ABA through object
mode), into a module whose name carries the hash of every source it compiles; numba caches that
module (``cache=True``), so a change of any source is a new module and is always seen. As imported
here it is the zero law on the closed form (a valid module, for linting and reading).

Columns of P (N, NCOL): :data:`FIELDS` (NJ per joint parameter); L (N, NL): the law's own columns
(:func:`toolkit.controllers.base.Law.columns`); PM, CM (N, NPM): the plant's and the controller's
model constants (the same plant module); st0: the law's initial state. Units: SI.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, objmode

from ..controllers.base import _zero_step as law_step  # <law>
from ..controllers.base import no_final as law_final  # <final>
from ..controllers.base import no_state as law_init  # <init>
from ..metric_defs import METRICS, acc_finish, acc_new, acc_sample, acc_step
from ..physics import (
    STEP_ACCEL,
    STEP_PLUS_GRAVITY,
    STEP_STOP,
    STOP_FUNNEL,
    STOP_INITIAL,
    STOP_INTERRUPTED,
    STOP_NONE,
    STOP_STATE,
    STOP_TORQUE,
    funnel,
    poll_interrupt,
    sine,
)
from . import _plant_cf as plant  # <plant>
from . import _step as step  # <step>
from ._views import borrow, keep

NJ = 2  # <n> joints of the run loop (the generated module's own count; the template's: 2)
FIELDS = (
    ("friction", 1), ("Fs", NJ), ("Fc", NJ), ("vs", NJ), ("sigma0", NJ), ("sigma1", NJ), ("sigma2", NJ),
    ("substeps", 1), ("refine", 1), ("v_small", 1), ("dv_rel", 1), ("period", 1),
    ("q0", NJ), ("dq0", NJ), ("z0", NJ), ("ref_amplitude", NJ), ("ref_omega", NJ), ("ref_offset", NJ),
    ("dist_constant", NJ), ("dist_amplitude", NJ), ("dist_frequency", NJ), ("rho_0", NJ), ("rho_ss", NJ),
    ("alpha", NJ), ("rms_window", 2), ("du_threshold", 1), ("hf_window", 1), ("gravity_compensation", 1),
)  # fmt: skip


def _offsets():
    out, at = {}, 0
    for name, width in FIELDS:
        out[name] = at
        at += width
    return out, at


COL, NCOL = _offsets()
_FR, _FS, _FC, _VS, _S0, _S1, _SG2 = (COL[k] for k in ("friction", "Fs", "Fc", "vs", "sigma0", "sigma1", "sigma2"))
_SUB, _REF, _VSM, _DVR, _T = (COL[k] for k in ("substeps", "refine", "v_small", "dv_rel", "period"))
_Q0, _DQ0, _Z0, _RA, _RW, _RO = (COL[k] for k in ("q0", "dq0", "z0", "ref_amplitude", "ref_omega", "ref_offset"))
_DC, _DA, _DF = COL["dist_constant"], COL["dist_amplitude"], COL["dist_frequency"]
_R0, _RSS, _AL = COL["rho_0"], COL["rho_ss"], COL["alpha"]
_RMSW, _DUT, _HFW, _GCOMP = COL["rms_window"], COL["du_threshold"], COL["hf_window"], COL["gravity_compensation"]

NMET = len(METRICS)  # per-joint metrics before the law's final signals
OUT_INT = ("stop_step", "stop_code", "steps", "refined_steps", "stop_joint")
TRACE_STATE = ("q", "dq", "z", "q_des", "dq_des", "ddq_des")
TRACE_STEP = ("u", "tau_dist", "rho")  # then the law's signals
# the plant step's scratch offsets (toolkit/batch/_step.py): compile-time constants of the loop
_Q, _V, _Z, _UD = step._Q, step._V, step._Z, step._UD
plant_step, plant_scratch, step_once = step.plant_step, step.plant_scratch, step.step_once


@njit(cache=True)
def run_one(
    r, P, PM, CM, L, variant, K, st0, nsig, fin_idx, check_start, outf, outi, every, trx, trs, stf, tr_row, poll
):
    """Run row r for K[r] periods. Writes outf[r] (per-joint metrics NMET + finals, joint-major
    blocks of NJ, then stop_time [s] and stop_value) and outi[r] (:data:`OUT_INT`); traces every
    every-th sample into row tr_row (if >= 0) of trx (states) and trs (per-step values), and the law's
    final working state into stf[tr_row] (when stf has its width); polls for Ctrl-C / SIGTERM every
    ``poll`` steps (0: never)."""
    n = np.int64(NJ)  # an int64, as the law sees q.shape[0]: its helpers compile once, not per literal
    if tr_row < 0:
        every = 0
    T = P[r, _T]
    Kr = K[r]
    pm_own, cm_own, p_own = PM[r], CM[r], L[r]
    fr = P[r, _FR] > 0.5
    fp = np.empty((n, 6))
    for i in range(n):
        fp[i, 0], fp[i, 1], fp[i, 2] = P[r, _FS + i], P[r, _FC + i], P[r, _VS + i]
        fp[i, 3], fp[i, 4], fp[i, 5] = P[r, _S0 + i], P[r, _S1 + i], P[r, _SG2 + i]
    substeps, refine = int(P[r, _SUB]), int(P[r, _REF])
    v_small, dv_rel = P[r, _VSM], P[r, _DVR]
    gcomp = P[r, _GCOMP] > 0.5
    # Every array a control step passes on is a borrowed view (toolkit/batch/_views.py: no atomic
    # reference counts per step) of an owner that stays bound to the end of the run: the vectors
    # of one joint each are blocks of one owner, the others their own (the names ending in _own).
    vec_own = np.zeros(16 * n)
    vec = borrow(vec_own)
    q, v, z, e, de = vec[0:n], vec[n : 2 * n], vec[2 * n : 3 * n], vec[3 * n : 4 * n], vec[4 * n : 5 * n]
    qd, dqd, ddqd = vec[5 * n : 6 * n], vec[6 * n : 7 * n], vec[7 * n : 8 * n]
    rho, drho, ddrho = vec[8 * n : 9 * n], vec[9 * n : 10 * n], vec[10 * n : 11 * n]
    u, d, gv, stopinfo = vec[11 * n : 12 * n], vec[12 * n : 13 * n], vec[13 * n : 14 * n], vec[14 * n : 14 * n + 2]
    for i in range(n):
        q[i], v[i], z[i] = P[r, _Q0 + i], P[r, _DQ0 + i], P[r, _Z0 + i]
    pm, cm, p = borrow(pm_own), borrow(cm_own), borrow(p_own)
    st_own = law_init(st0, n)
    st = borrow(st_own)
    sig_own = np.full((nsig, n), np.nan)
    sig = borrow(sig_own)
    nfin = fin_idx.shape[0]
    hw = int(P[r, _HFW])
    acc_own = acc_new(n, hw)
    acc = borrow(acc_own)
    lo, hi, dut = P[r, _RMSW], P[r, _RMSW + 1], P[r, _DUT]
    code, cut, nref, sj, sval = STOP_NONE, Kr, 0, -1, np.nan
    ws_own, wc_own = plant.workspace(pm), plant.workspace(cm)
    ws, wc = borrow(ws_own), borrow(wc_own)
    x_own = plant_scratch(pm, fp)
    x = borrow(x_own)
    # no sin for a joint with no sinusoidal disturbance (0 sin = 0), unless its phase overflows within
    # the run (0 sin(inf) is NaN: the run stops, as it would with the sine evaluated)
    dist_sin = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        wd = 2.0 * math.pi * P[r, _DF + i]
        dist_sin[i] = P[r, _DA + i] != 0.0 or not (math.isfinite(wd) and math.isfinite(wd * (T * Kr)))
    same_alpha = True
    for i in range(1, n):
        if P[r, _AL + i] != P[r, _AL]:
            same_alpha = False
    for k in range(Kr + 1):
        tk = k * T
        ex = 0.0
        for i in range(n):
            qd[i], dqd[i], ddqd[i] = sine(P[r, _RO + i], P[r, _RA + i], P[r, _RW + i], tk)
            if i == 0 or not same_alpha:  # one exp for the joints' funnels when their rates are equal
                ex = math.exp(-P[r, _AL + i] * tk)
            rho[i], drho[i], ddrho[i] = funnel(P[r, _R0 + i], P[r, _RSS + i], P[r, _AL + i], ex)
            e[i] = q[i] - qd[i]
            de[i] = v[i] - dqd[i]
        inwin = acc_sample(acc, n, hw, tk, lo, hi, e, rho)  # metrics at sample k (states 0..cut)
        if k == Kr:
            break
        if k == 0 and check_start:  # a start outside the funnel is refused: |e(0)| < rho(0)
            for i in range(n):
                if abs(e[i]) >= rho[i] and sj < 0:
                    sj, sval = i, abs(e[i]) / rho[i]
            if sj >= 0:
                code, cut = STOP_INITIAL, 0
                break
        if poll > 0 and k % poll == 0 and k > 0:
            flag = 0
            with objmode(flag="int64"):
                flag = poll_interrupt()
            if flag:
                code, cut = STOP_INTERRUPTED, k
                break
        # ---- control at t_k --------------------------------------------------------------------------
        want = every > 0 and k % every == 0
        kind = law_step(p, variant, tk, q, v, e, de, qd, dqd, ddqd, rho, drho, ddrho, st, u, sig, want, stopinfo)
        if kind == STEP_STOP:
            code, cut, sj, sval = STOP_FUNNEL, k, int(stopinfo[0]), stopinfo[1]
            break
        if kind == STEP_ACCEL:
            plant.inverse(cm, wc, q, v, u, gv)
            for i in range(n):  # element by element: a slice assignment compiles a shape check (1.5 s)
                u[i] = gv[i]
        elif kind == STEP_PLUS_GRAVITY:
            plant.gravity(cm, wc, q, gv)
            for i in range(n):
                u[i] = gv[i] + u[i]
        finite = True
        for i in range(n):
            if not math.isfinite(u[i]):
                finite = False
        if not finite:
            code, cut = STOP_TORQUE, k
            break
        for i in range(n):
            d[i] = P[r, _DC + i]
            if dist_sin[i]:
                d[i] = d[i] + P[r, _DA + i] * math.sin(2.0 * math.pi * P[r, _DF + i] * tk)
        acc_step(acc, n, hw, k, inwin, u, dut)  # metrics of u
        # ---- traces -----------------------------------------------------------------------------------
        if every > 0 and k % every == 0:
            j = k // every
            for i in range(n):
                trx[tr_row, j, i], trx[tr_row, j, n + i], trx[tr_row, j, 2 * n + i] = q[i], v[i], z[i]
                trx[tr_row, j, 3 * n + i], trx[tr_row, j, 4 * n + i], trx[tr_row, j, 5 * n + i] = qd[i], dqd[i], ddqd[i]
                trs[tr_row, j, i], trs[tr_row, j, n + i], trs[tr_row, j, 2 * n + i] = u[i], d[i], rho[i]
                for m in range(nsig):
                    trs[tr_row, j, (3 + m) * n + i] = sig[m, i]
        # ---- plant ------------------------------------------------------------------------------------
        if gcomp:  # G(q_k) of the plant's model held over the step, outside the controller
            plant.gravity(pm, ws, q, gv)
        for i in range(n):
            x[_UD + i] = u[i] - d[i] + gv[i] if gcomp else u[i] - d[i]
            x[_Q + i], x[_V + i], x[_Z + i] = q[i], v[i], z[i]
        nref += plant_step(x, fr, T, substeps, refine, v_small, dv_rel)
        for i in range(n):
            q[i], v[i], z[i] = x[_Q + i], x[_V + i], x[_Z + i]
        ok = True
        for i in range(n):
            if not (math.isfinite(q[i]) and math.isfinite(v[i]) and math.isfinite(z[i])):
                ok = False
        if not ok:
            code, cut = STOP_STATE, k
            break
    if every > 0 and cut % every == 0 and code != STOP_STATE:  # the last sample (a failed step's is stored)
        j = cut // every
        for i in range(n):
            trx[tr_row, j, i], trx[tr_row, j, n + i], trx[tr_row, j, 2 * n + i] = q[i], v[i], z[i]
            trx[tr_row, j, 3 * n + i], trx[tr_row, j, 4 * n + i], trx[tr_row, j, 5 * n + i] = qd[i], dqd[i], ddqd[i]
    if cut > 0:
        law_final(st, n, sig)  # the signals of the last control step that need the law's state
    if tr_row >= 0 and stf.shape[1] == st.shape[0]:
        for i in range(st.shape[0]):
            stf[tr_row, i] = st[i]
    met = np.empty(NMET * n)
    acc_finish(acc, n, hw, cut, met)
    for i in range(n):
        for m in range(NMET):
            outf[r, m * n + i] = met[m * n + i]
        for m in range(nfin):  # the law's final signals
            outf[r, (NMET + m) * n + i] = sig[fin_idx[m], i] if cut > 0 else np.nan
    outf[r, outf.shape[1] - 2] = cut * T
    outf[r, outf.shape[1] - 1] = sval
    outi[r, 0], outi[r, 1], outi[r, 2], outi[r, 3], outi[r, 4] = cut, code, Kr, nref, sj
    keep(vec_own), keep(st_own), keep(sig_own), keep(acc_own), keep(x_own)  # the owners, bound to here
    keep(ws_own), keep(wc_own), keep(pm_own), keep(cm_own), keep(p_own)


@njit(cache=True, nogil=True)
def run_rows(
    rows, P, PM, CM, L, variant, K, st0, nsig, fin_idx, check_start, outf, outi, every, trx, trs, stf, tr_idx, poll
):
    """The runs ``rows`` in turn, on the calling thread, without the GIL: Python threads running
    disjoint sets of rows run in parallel (toolkit.batch.engine), with no threading layer to compile
    and nothing to oversubscribe inside a Dask worker."""
    for j in range(rows.shape[0]):
        r = rows[j]
        run_one(
            r,
            P,
            PM,
            CM,
            L,
            variant,
            K,
            st0,
            nsig,
            fin_idx,
            check_start,
            outf,
            outi,
            every,
            trx,
            trs,
            stf,
            tr_idx[r],
            poll,
        )
