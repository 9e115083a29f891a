"""The batch engine's entry point: :func:`simulate_batch` (many runs of one law on one
:class:`~toolkit.batch.structure.BatchStructure`, per-run parameters as arrays) returning a
:class:`~toolkit.batch.result.BatchResult`; :func:`resolve_params`; :func:`set_threads`.

Two engines give the same numbers: ``"numba"`` (compiled kernels on the planar 2R closed form,
parallel over runs) and ``"python"`` (each run through ``simulate(Plant(robot, LuGre), law)`` with
Pinocchio's ABA, one after another: the reference path, and the path of 2-DoF models the closed
form does not cover). ``engine="auto"`` picks the first when the model allows it.
"""

from __future__ import annotations

import dataclasses
import functools
import time

import numpy as np
import pinocchio as pin

from ..errors import InputError, ModelStructureError
from . import _kernels as kr
from ._kernels import cf_eval
from .params import (
    DEFAULT_DU_THRESHOLD,
    DEFAULT_HF_WINDOW,
    LAW_PARAM_NAMES,
    LAW_PARAMS,
    broadcast,
    n_runs,
)
from .reference import model_variant, python_run, record_metrics, row_funnel, row_reference
from .result import STOP_REASONS, BatchResult, BatchTraces
from .structure import CHECK_RTOL, BatchStructure, _cf_array, _nominal_cf, batch_structure, check_closed_form

__all__ = [
    "BatchStructure",
    "BatchResult",
    "BatchTraces",
    "batch_structure",
    "simulate_batch",
    "resolve_params",
    "check_closed_form",
    "set_threads",
    "get_threads",
    "STOP_REASONS",
    "VARIANTS",
    "CHECK_RTOL",
]

VARIANTS = {
    "smc": ("consistent", "printed"),
    "ftsmc": ("consistent", "printed"),
    "bsmc": ("printed", "consistent"),
    "logblf": ("rbf", "exact"),
}
_PRINTED_OR_EXACT = {"printed", "exact"}
_CF = ("m1", "m2", "I1", "I2", "c1", "p", "c2")


# ------------------------------------------------------------------------------------------------
# threads
# ------------------------------------------------------------------------------------------------
def set_threads(n: int | None = None) -> int:
    """Threads of the parallel kernel for this thread of the process (numba.set_num_threads);
    None: all of NUMBA_NUM_THREADS. Use ``set_threads(1)`` in a Dask worker process (or pass
    ``threads=1`` to :func:`simulate_batch`, which then runs without the threading layer)."""
    import numba

    numba.set_num_threads(int(n) if n else numba.config.NUMBA_NUM_THREADS)
    return numba.get_num_threads()


def get_threads() -> int:
    import numba

    return numba.get_num_threads()


# ------------------------------------------------------------------------------------------------
# parameters
# ------------------------------------------------------------------------------------------------
def _defaults(structure: BatchStructure, law: str) -> dict:
    """Defaults of every parameter (one run) from the toolkit's dataclasses."""
    from ..controllers import LAWS
    from ..friction import PAPER_LUGRE
    from ..funnel import PAPER_FUNNEL
    from ..plant import IntegratorSettings
    from ..reference import PAPER_INITIAL_Q, PAPER_REFERENCE
    from ..spec import plain

    st = IntegratorSettings()
    d = {
        "gravity": float(np.linalg.norm(structure.robot.model.gravity.linear)),
        "friction": 1.0,
        "gravity_compensation": 0.0,
        **{k: PAPER_LUGRE.array(k) for k in ("Fs", "Fc", "vs", "sigma0", "sigma1", "sigma2")},
        "substeps": st.substeps,
        "refine": st.refine,
        "v_small": st.v_small,
        "dv_rel": st.dv_rel,
        "period": 1e-3,
        "duration": 10.0,
        "q0": [float(p) for p in PAPER_INITIAL_Q],
        "dq0": [0.0, 0.0],
        "z0": [0.0, 0.0],
        "ref_amplitude": list(PAPER_REFERENCE.amplitude),
        "ref_omega": list(PAPER_REFERENCE.omega),
        "ref_offset": list(PAPER_REFERENCE.offset),
        "dist_constant": [0.0, 0.0],
        "dist_amplitude": [0.0, 0.0],
        "dist_frequency": [0.0, 0.0],
        "du_threshold": DEFAULT_DU_THRESHOLD,
        "hf_window": DEFAULT_HF_WINDOW,
    }
    d.update(zip(("rho_0", "rho_ss", "alpha"), PAPER_FUNNEL.arrays(), strict=True))
    if structure.planar is not None:
        d.update(_nominal_cf(structure.planar))
    lp = LAWS[law].params()
    for name in LAW_PARAMS[law]:
        if name in ("q_scale", "dq_scale"):
            d[name] = float(getattr(lp.rbf, name))
        elif name == "beta" and law == "logblf":
            d[name] = [float(lp.beta)] * 2
        elif name == "omega_n":
            d[name] = float(lp.omega_n)
        else:
            v = getattr(lp, name)
            if v is not None:
                d[name] = np.array(plain(v), dtype=float)
    return d


def resolve_params(structure: BatchStructure, params: dict, law: str, n: int | None = None) -> dict:
    """Every parameter of a batch as arrays (N,) or (N, 2): the defaults of the toolkit's
    dataclasses, overridden by ``params``; derived defaults (M_n, kp, kd, rms_window) per run;
    plus ``K`` (N,) steps and ``hf_window_samples`` (N,). Refuses unknown names with one line."""
    if law not in LAW_PARAMS:
        raise InputError(f"unknown law {law!r} for the batch engine (known: {', '.join(LAW_PARAMS)})")
    params = dict(params or {})
    foreign = sorted(k for k in params if k in LAW_PARAM_NAMES and k not in LAW_PARAMS[law])
    if foreign:
        raise InputError(f"{law} takes no parameter {', '.join(foreign)} (it takes: {', '.join(LAW_PARAMS[law])})")
    if structure.planar is None:
        cf_given = sorted(k for k in params if k in _CF)
        if cf_given:
            raise InputError(
                f"{', '.join(cf_given)}: closed-form parameters need a planar 2R model ({structure.reason})"
            )
    N = n if n is not None else n_runs(params)
    if not (isinstance(N, (int, np.integer)) and N >= 1):
        raise InputError(f"the number of runs must be a positive integer, got {N!r}")
    d = _defaults(structure, law)
    out = {}
    for name in set(d) | set(params):
        if name == "s2":
            out[name] = np.full(N, float(d[name]))
            continue
        out[name] = broadcast(name, params[name] if name in params else d[name], N)
    T, dur = out["period"], out["duration"]
    if np.any(T <= 0) or np.any(dur <= 0):
        raise InputError("period and duration must be positive")
    ratio = dur / T
    K = np.rint(ratio).astype(np.int64)
    if np.any(K < 1) or np.any(np.abs(K * T - dur) > 1e-9 * dur):
        i = int(np.argmax((K < 1) | (np.abs(K * T - dur) > 1e-9 * dur)))
        raise InputError(f"run {i}: duration {dur[i]:g} s is not a positive whole number of periods {T[i]:g} s")
    out["K"] = K
    for name in ("substeps", "refine"):
        if np.any(out[name] < 1) or np.any(out[name] != np.round(out[name])):
            raise InputError(f"{name} must be a positive integer per run")
    if structure.planar is not None and (np.any(out["m1"] < 0) or np.any(out["m2"] <= 0)):
        raise InputError("link masses must be positive (m1 >= 0, m2 > 0) [kg]")
    if "rms_window" not in params:
        out["rms_window"] = np.stack([0.2 * dur, dur], axis=1)
    out["hf_window_samples"] = 2 * np.floor(out["hf_window"] / (2 * T) + 1e-9).astype(np.int64) + 1
    needs_m0 = ("M_n" in LAW_PARAMS[law] and "M_n" not in params) or (
        law == "pd" and ("kp" not in params or "kd" not in params)
    )
    if needs_m0:
        M0 = _m0(structure, out, N)
        if "M_n" in LAW_PARAMS[law] and "M_n" not in params:
            out["M_n"] = M0
        if law == "pd":
            w = out["omega_n"][:, None]
            if "kp" not in params:
                out["kp"] = M0 * w**2
            if "kd" not in params:
                out["kd"] = 2 * M0 * w
    return out


def _m0(structure: BatchStructure, out: dict, N: int) -> np.ndarray:
    """M_ii(q = 0) [kg m^2] of each run's model (N, 2)."""
    if structure.planar is None:
        m = structure.robot.model
        M = pin.crba(m, m.createData(), pin.neutral(m))
        return np.tile(np.diag(M), (N, 1))
    M0 = np.empty((N, 2))
    z = np.zeros((1, 2))
    for i in range(N):
        cf = {k: out[k][i] for k in (*_CF, "s2")}
        M, _, _ = cf_eval(_cf_array(cf, 0.0, structure.g_down), z, z)
        M0[i] = M[0, 0, 0], M[0, 1, 1]
    return M0


def _pack(structure: BatchStructure, full: dict, N: int) -> np.ndarray:
    P = np.zeros((N, kr.NCOL))
    for name, width in kr.FIELDS:
        at = kr.COL[name]
        if name == "g_plane":
            P[:, at : at + 2] = full["gravity"][:, None] * structure.g_down[None, :]
        elif name == "hf_window":
            P[:, at] = full["hf_window_samples"]
        elif name in full and full[name] is not None:
            P[:, at : at + width] = np.asarray(full[name]).reshape(N, width)
    return P


def _variant_code(law: str, variant: str | None) -> tuple[str | None, int]:
    if law not in VARIANTS:
        if variant is not None:
            raise InputError(f"{law} has a single form; got variant {variant!r}")
        return None, 0
    v = variant if variant is not None else VARIANTS[law][0]
    if v not in VARIANTS[law]:
        raise InputError(f"{law} variant must be one of {', '.join(VARIANTS[law])}, got {v!r}")
    return v, 1 if v in _PRINTED_OR_EXACT else 0


def _trace_index(N: int, traces, trace_runs) -> tuple[int, np.ndarray]:
    if traces is None:
        return 0, np.full(N, -1, dtype=np.int64)
    every = int(traces)
    if every < 1:
        raise InputError(f"traces must be a positive sample stride, got {traces!r}")
    runs = np.arange(N) if trace_runs is None else np.unique(np.asarray(trace_runs, dtype=np.int64))
    if runs.size and (runs.min() < 0 or runs.max() >= N):
        raise InputError(f"trace_runs must index the {N} runs")
    idx = np.full(N, -1, dtype=np.int64)
    idx[runs] = np.arange(runs.size)
    return every, idx


def simulate_batch(
    structure: BatchStructure,
    params: dict | None = None,
    law: str = "bsmc",
    variant: str | None = None,
    *,
    n: int | None = None,
    traces: int | None = None,
    trace_runs=None,
    threads: int | None = None,
    engine: str = "auto",
    check_runs: int = 4,
) -> BatchResult:
    """Run N runs of ``law`` (zero, pd, smc, ftsmc, bsmc, known_model, logblf) on the structure's
    robot, with per-run ``params`` (name -> array, see :mod:`toolkit.batch.params`; N from their
    leading dimension or ``n``). variant: the law's reading/form/estimate (default: the law's first).
    traces: keep every traces-th sample (None: none; 1 with ``trace_runs=[i]``: the full record of
    run i). threads: kernel threads (1: no threading layer, for Dask workers; None: numba's
    setting). engine: "numba", "python" (reference path) or "auto". check_runs: how many of the
    batch's distinct robot parameter rows are checked against Pinocchio before the run (the
    nominal model is checked by :func:`batch_structure`)."""
    v, vcode = _variant_code(law, variant)
    full = resolve_params(structure, params or {}, law, n)
    N = len(full["K"])
    if engine == "auto":
        engine = "numba" if structure.planar is not None else "python"
    if engine not in ("numba", "python"):
        raise InputError(f"engine must be 'numba', 'python' or 'auto', got {engine!r}")
    if engine == "numba" and structure.planar is None:
        raise ModelStructureError(f"the numba engine needs a planar 2R model: {structure.reason}")
    every, tidx = _trace_index(N, traces, trace_runs)
    if structure.planar is not None and check_runs > 0:
        _check_rows(structure, full, N, check_runs)
    if engine == "python":
        return _run_python(structure, full, law, v, N, every, tidx)
    return _run_numba(structure, full, law, v, vcode, N, every, tidx, threads)


def _check_rows(structure, full, N, count):
    """Check the closed form of up to ``count`` distinct parameter rows (the extremes of m2 first)
    against Pinocchio models built with those parameters."""
    keys = (*_CF, "gravity")
    rows = np.concatenate([np.asarray(full[k]).reshape(N, -1) for k in keys], axis=1)
    _, first = np.unique(rows, axis=0, return_index=True)
    if first.size <= 1 and np.allclose(rows[0], rows[0]):
        nominal = np.concatenate(
            [np.ravel(_nominal_cf(structure.planar)[k]) for k in _CF]
            + [[np.linalg.norm(structure.robot.model.gravity.linear)]]
        )
        if np.array_equal(rows[0], nominal):
            return
    m2 = full["m2"][first]
    pick = list(dict.fromkeys([first[np.argmin(m2)], first[np.argmax(m2)], *first.tolist()]))[:count]
    for i in pick:
        cf = {k: full[k][i] for k in (*_CF, "s2")}
        robot = model_variant(structure.robot, **{k: full[k][i] for k in _CF}, gravity=full["gravity"][i])
        check_closed_form(robot, cf, structure.g_down, float(full["gravity"][i]), states=16, seed=int(i))


@functools.lru_cache(maxsize=8)
def _centres(grid: int):
    from ..params import Param
    from ..rbf import RBFDesign, RBFNetwork

    net = RBFNetwork(RBFDesign(grid=Param(int(grid), "1", "batch")))
    return np.ascontiguousarray(net.centres), float(net._inv2s2)


def _alloc_traces(N, full, every, tidx):
    R = int((tidx >= 0).sum())
    nx, ns = 2 * len(kr.TRACE_STATE), 2 * len(kr.TRACE_STEP)
    if every == 0 or R == 0:
        return np.zeros((1, 1, nx)), np.zeros((1, 1, ns)), 0
    J = int(full["K"].max()) // every + 1
    return np.full((R, J, nx), np.nan), np.full((R, J, ns), np.nan), J


def _traces(every, tidx, trx, trs, full, stop):
    """The traces of the traced runs; t [s] is NaN past each run's last sample (stop: (N,) steps done)."""
    runs = np.flatnonzero(tidx >= 0)
    if every == 0 or runs.size == 0:
        return None
    J = trx.shape[1]
    t = (np.arange(J)[None, :] * every) * full["period"][runs, None]
    t = np.where(np.arange(J)[None, :] * every <= stop[runs, None], t, np.nan)
    at = {nm: trx[:, :, 2 * i : 2 * i + 2] for i, nm in enumerate(kr.TRACE_STATE)}
    step = {nm: trs[:, :, 2 * i : 2 * i + 2] for i, nm in enumerate(kr.TRACE_STEP)}
    return BatchTraces(every, runs, t, **at, **step)


def _result(law, v, engine, outf, outi, wall, threads, traces, full=None):
    metrics = {name: outf[:, 2 * i : 2 * i + 2].copy() for i, name in enumerate(kr.OUT_FIELDS)}
    return BatchResult(
        law=law,
        variant=v,
        engine=engine,
        completed=outi[:, 1] == kr.STOP_NONE,
        stop_step=outi[:, 0].copy(),
        stop_code=outi[:, 1].copy(),
        stop_time=outf[:, kr._OSTOP].copy(),
        steps=outi[:, 2].copy(),
        refined_steps=outi[:, 3].copy(),
        metrics=metrics,
        wall_time=wall,
        threads=threads,
        traces=traces,
        params=full or {},
    )


def _run_numba(structure, full, law, v, vcode, N, every, tidx, threads):
    P = _pack(structure, full, N)
    cen, inv2s2 = _centres(structure.rbf_grid)
    outf = np.zeros((N, kr.NOUT))
    outi = np.zeros((N, len(kr.OUT_INT)), dtype=np.int64)
    trx, trs, _ = _alloc_traces(N, full, every, tidx)
    K = full["K"]
    code = kr.LAW_CODES[law]
    t0 = time.perf_counter()
    if threads == 1 or N == 1:
        kr.run_serial(code, vcode, P, K, cen, inv2s2, outf, outi, every, trx, trs, tidx)
        used = 1
    else:
        import numba

        before = numba.get_num_threads()
        if threads is not None:
            numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))
        used = numba.get_num_threads()
        order = np.random.default_rng(0).permutation(N).astype(np.int64)  # balances early stops
        try:
            kr.run_parallel(code, vcode, P, K, cen, inv2s2, outf, outi, every, trx, trs, tidx, order)
        finally:
            numba.set_num_threads(before)
    wall = time.perf_counter() - t0
    return _result(law, v, "numba", outf, outi, wall, used, _traces(every, tidx, trx, trs, full, outi[:, 0]), full)


def _row(full: dict, i: int) -> dict:
    return {k: (v[i] if v is not None else None) for k, v in full.items()}


def _run_python(structure, full, law, v, N, every, tidx):
    outf = np.full((N, kr.NOUT), np.nan)
    outi = np.zeros((N, len(kr.OUT_INT)), dtype=np.int64)
    trx, trs, J = _alloc_traces(N, full, every, tidx)
    t0 = time.perf_counter()
    base = None
    for i in range(N):
        row = _row(full, i)
        if structure.planar is not None:
            robot = model_variant(structure.robot, **{k: row[k] for k in _CF}, gravity=row["gravity"])
        else:
            if base is None or base[0] != row["gravity"]:
                m = pin.Model(structure.robot.model)
                m.gravity = pin.Motion(np.array([0.0, 0.0, -float(row["gravity"]), 0.0, 0.0, 0.0]))
                base = (row["gravity"], dataclasses.replace(structure.robot, model=m))
            robot = base[1]
        rec = python_run(robot, law, v, row, structure.rbf_grid)
        T = row["period"]
        if rec is None:  # refused: initial error outside the funnel
            outi[i] = 0, kr.STOP_INITIAL, row["K"], 0
            outf[i, kr._OSTOP] = 0.0
            if every and tidx[i] >= 0:  # its one sample, as the kernel traces it
                _fill_start(trx, tidx[i], row)
            continue
        cut = int(rec.meta["steps"])
        reason = rec.meta["stop_reason"] or ""
        if rec.meta["complete"]:
            code = kr.STOP_NONE
        elif "funnel" in reason:
            code = kr.STOP_FUNNEL
        elif "torque" in reason or "controller" in reason:
            code = kr.STOP_TORQUE
        else:
            code = kr.STOP_STATE
        outi[i] = cut, code, row["K"], 0
        outf[i, kr._OSTOP] = cut * T
        row["hf_window_samples"] = full["hf_window_samples"][i]
        met = record_metrics(rec, row)
        for j, name in enumerate(kr.OUT_FIELDS):
            outf[i, 2 * j : 2 * j + 2] = met[name]
        if every and tidx[i] >= 0:
            _fill_trace(trx, trs, tidx[i], every, rec, row)
    wall = time.perf_counter() - t0
    return _result(law, v, "python", outf, outi, wall, 1, _traces(every, tidx, trx, trs, full, outi[:, 0]), full)


def _fill_start(trx, r, row):
    """Sample 0 of trace row r from the run's parameters: the initial state and the reference at t = 0."""
    ref = [x[0] for x in row_reference(row)(np.zeros(1))]
    for i, x in enumerate((row["q0"], row["dq0"], row["z0"], *ref)):
        trx[r, 0, 2 * i : 2 * i + 2] = x


def _fill_trace(trx, trs, r, every, rec, row):
    """Row r of the traces from a reference-path record; rho(t_k) [rad] from the run's funnel (eq. 8)."""
    ns = len(rec.t)
    js = np.arange(0, ns, every)
    for i, nm in enumerate(kr.TRACE_STATE):
        trx[r, : len(js), 2 * i : 2 * i + 2] = getattr(rec, nm)[js]
    ks = np.arange(0, len(rec.u), every)
    trs[r, : len(ks), 0:2] = rec.u[ks]
    trs[r, : len(ks), 2:4] = rec.tau_dist[ks]
    trs[r, : len(ks), 14:16] = row_funnel(row)(rec.t[ks])[0]
    sig = rec.signals
    for col, names in ((4, ("s", "z2")), (6, ("F_hat",)), (8, ("W_norm",)), (10, ("sigma_hat",)),
                       (12, ("ds_target", "V"))):  # fmt: skip
        for nm in names:
            if nm in sig:
                trs[r, : len(ks), col : col + 2] = sig[nm][ks]
