"""The batch engine's entry point: :func:`simulate_batch` (many runs of one law on one
:class:`~toolkit.batch.structure.BatchStructure`, per-run parameters as arrays) returning a
:class:`~toolkit.batch.result.BatchResult`; :func:`resolve_params`; :func:`set_threads`.

Both engines run the same compiled loop (toolkit/batch/_loop.py): the law's step from its own file,
the physics of toolkit/physics.py, the metrics of toolkit/metric_defs.py. They differ only in the
rigid-body solve: ``"numba"`` the planar 2R closed form, or on any other serial chain of 1-12
revolute joints the compiled serial chain (toolkit/batch/_plant_chain.py: Featherstone's ABA and
RNEA; either checked against Pinocchio when a batch starts), parallel over runs; ``"pinocchio"``
Pinocchio's ABA through numba's object mode, run by run (the reference path).
``engine="auto"`` is ``"numba"``.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pinocchio as pin

from ..errors import InputError
from ..loading import reference_offset
from ..metric_defs import HF_WINDOW, JUMP_THRESHOLD, WINDOW_START, metric_columns
from . import _loop as lp
from ._plant_cf import cf_eval
from .compile import catching_signals, loop_module
from .params import MODEL_PARAMS, PARAMS, broadcast, law_infos, n_runs
from .result import STOP_REASONS, BatchResult, BatchTraces
from .structure import CHECK_RTOL, BatchStructure, _cf_array, _nominal_cf, batch_structure, check_closed_form
from .structure import model_variant as _model_variant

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
    "law_of",
    "STOP_REASONS",
    "CHECK_RTOL",
]

_CF = MODEL_PARAMS


def set_threads(n: int | None = None) -> int:
    """Set the batch's default thread count (numba's setting, None: every core numba may use,
    NUMBA_NUM_THREADS); returns the count in effect."""
    import numba

    numba.set_num_threads(
        numba.config.NUMBA_NUM_THREADS if n is None else max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))
    )
    return numba.get_num_threads()


def get_threads() -> int:
    import numba

    return numba.get_num_threads()


def law_of(law):
    """The declaration of ``law`` (a name or a Law); an unknown name is an error, never another law."""
    from ..controllers import LAWS
    from ..controllers.base import Law

    if isinstance(law, Law):
        return law
    if law not in LAWS:
        raise InputError(f"unknown law {law!r} (registered: {', '.join(sorted(LAWS))})")
    return LAWS[law]


# ------------------------------------------------------------------------------------------------
# parameters
# ------------------------------------------------------------------------------------------------
def _defaults(structure: BatchStructure) -> dict:
    """Defaults of every plant and run parameter (one run) from the toolkit's dataclasses; on an arm
    of n != 2 joints the Scorbot's per-joint values by :func:`toolkit.spec.extend_joints`, the
    reference offset by :func:`reference_offset`, and no friction (LuGre only where it is given)."""
    from ..friction import PAPER_LUGRE
    from ..funnel import PAPER_FUNNEL
    from ..plant import IntegratorSettings
    from ..reference import PAPER_INITIAL_Q, PAPER_REFERENCE
    from ..spec import extend_joints

    nj = structure.robot.model.nv

    def ext(v):
        return [float(x) for x in extend_joints([float(y) for y in v], nj)]

    st = IntegratorSettings()
    g = float(np.linalg.norm(structure.robot.model.gravity.linear))
    r0, rss, al = (ext(a) for a in PAPER_FUNNEL.arrays())
    amp = ext(PAPER_REFERENCE.amplitude)
    if nj == 2:
        off = [float(x) for x in PAPER_REFERENCE.offset]
    else:
        off = reference_offset(structure.robot, amp, r0).tolist()
    d = {
        "gravity": g,
        "model_gravity": g,
        "friction": 1.0 if nj == 2 else 0.0,
        "gravity_compensation": 0.0,
        **{k: ext(PAPER_LUGRE.array(k)) for k in ("Fs", "Fc", "vs", "sigma0", "sigma1", "sigma2")},
        "substeps": st.substeps,
        "refine": st.refine,
        "v_small": st.v_small,
        "dv_rel": st.dv_rel,
        "period": 1e-3,
        "duration": 10.0,
        "q0": [o + float(p) for o, p in zip(off, ext(PAPER_INITIAL_Q), strict=True)],
        "dq0": [0.0] * nj,
        "z0": [0.0] * nj,
        "ref_amplitude": amp,
        "ref_omega": ext(PAPER_REFERENCE.omega),
        "ref_offset": off,
        "dist_constant": [0.0] * nj,
        "dist_amplitude": [0.0] * nj,
        "dist_frequency": [0.0] * nj,
        "du_threshold": JUMP_THRESHOLD,
        "hf_window": HF_WINDOW,
        "rho_0": r0,
        "rho_ss": rss,
        "alpha": al,
    }
    if structure.planar is not None:
        nom = _nominal_cf(structure.planar)
        d.update({k: nom[k] for k in _CF})
        d.update({"model_" + k: nom[k] for k in _CF})
    return d


_MEMO: dict = {}


def _per_object(kind: str, obj, make):
    """make(obj), computed once per object (kept alive with its value, so that an id is never
    reused while its entry stands): a law's declaration or a batch structure, both unchanging."""
    key = (kind, id(obj))
    hit = _MEMO.get(key)
    if hit is None or hit[0] is not obj:
        if len(_MEMO) > 256:
            _MEMO.clear()
        hit = _MEMO[key] = (obj, make(obj))
    return hit[1]


def _law_names(law) -> tuple[dict, dict]:
    """(infos by dotted name, alias -> dotted name for a unique last part)."""
    return _per_object("names", law, _law_names_of)


def _law_names_of(law) -> tuple[dict, dict]:
    infos = law_infos(law)
    last: dict = {}
    for k in infos:
        last.setdefault(k.split(".")[-1], []).append(k)
    alias = {a: ks[0] for a, ks in last.items() if len(ks) == 1 and a != ks[0]}
    return infos, alias


def resolve_params(structure: BatchStructure, params: dict, law, n: int | None = None) -> dict:
    """Every parameter of a batch as arrays (N,) or (N, 2): the defaults of the toolkit's
    dataclasses, overridden by ``params``; derived defaults per run (the law's, from the
    controller's model's M_ii(q = 0); rms_window); plus ``K`` (N,) steps and ``hf_window_samples``
    (N,). Refuses unknown names with one line."""
    law = law_of(law)
    infos, alias = _law_names(law)
    params = {alias.get(k, k): v for k, v in dict(params or {}).items()}
    if "rbf.grid" in params:
        raise InputError("rbf.grid is one per batch (batch_structure(rbf_grid=...)), not a per-run parameter")
    table = {**PARAMS, **{k: v for k, v in infos.items() if k != "rbf.grid"}}
    own = ", ".join(k for k in infos if k != "rbf.grid") or "none"
    plant = ", ".join(sorted(PARAMS))
    for k in params:
        if k not in table:
            raise InputError(f"{law.name} takes no batch parameter {k!r} (its own: {own}; plant and run: {plant})")
    if structure.planar is None:
        cf_given = sorted(k for k in params if k in _CF or k.removeprefix("model_") in _CF)
        if cf_given:
            raise InputError(
                f"{', '.join(cf_given)}: closed-form parameters need a planar 2R model ({structure.reason})"
            )
    nj = structure.robot.model.nv
    N = n if n is not None else n_runs(params, table, nj)
    if not (isinstance(N, (int, np.integer)) and N >= 1):
        raise InputError(f"the number of runs must be a positive integer, got {N!r}")
    d = dict(_per_object("defaults", structure, _defaults))  # a copy: the law's defaults are added to it
    lobj = law.params()
    from ..controllers.base import pack_params

    row = pack_params(lobj, nj)
    for j, name in enumerate(k for k in infos):
        v = row[nj * j : nj * j + nj]
        if not np.isnan(v).all():
            d[name] = v if infos[name].kind == "joint" else float(v[0])
    out = {}
    for name in set(d) | set(params):
        if name in params:
            out[name] = broadcast(name, params[name], N, table, nj)
        elif name in infos and name != "rbf.grid":
            out[name] = broadcast(name, d[name], N, table, nj)
        elif name in PARAMS:
            out[name] = broadcast(name, d[name], N, table, nj)
    T, dur = out["period"], out["duration"]
    if np.any(T <= 0) or np.any(dur <= 0):
        raise InputError("period and duration must be positive")
    K = np.rint(dur / T).astype(np.int64)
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
        out["rms_window"] = np.stack([WINDOW_START * dur, dur], axis=1)
    out["hf_window_samples"] = 2 * np.floor(out["hf_window"] / (2 * T) + 1e-9).astype(np.int64) + 1
    M0 = _m0(structure, out, N)
    derives = set(law.derived(lobj, M0[0])) - set(params)  # what the rule fills in that the runs do not give
    given = [k for k in params if k in infos]
    objs: dict = {}
    # the law's derived defaults, from the controller's model and the run's own leaves
    for i in range(N) if derives else ():
        key = tuple(np.asarray(out[k][i]).tobytes() for k in given)
        if key not in objs:
            objs[key] = _run_params(lobj, infos, out, given, i) if given else lobj
        for name, val in law.derived(objs[key], M0[i]).items():
            if name in derives:
                out.setdefault(name, np.zeros((N, nj)))
                out[name][i] = val
    return out


def _run_params(lobj, infos, out, given, i):
    """The law's parameter object with run i's values of the leaves ``given`` per run (what a
    derived default such as PD's kp = M_ii(0) omega_n^2 reads)."""
    from ..params import Param
    from ..spec import put_leaf

    for name in given:
        v, unit = out[name][i], infos[name].unit
        leaf = (
            tuple(Param(float(x), unit, "batch") for x in v)
            if infos[name].kind == "joint"
            else Param(float(v), unit, "batch")
        )
        lobj = put_leaf(lobj, name, leaf)
    return lobj


def _m0(structure: BatchStructure, out: dict, N: int) -> np.ndarray:
    """M_ii(q = 0) [kg m^2] of each run's controller model (N, n)."""
    if structure.planar is None:
        m = structure.robot.model
        M = pin.crba(m, m.createData(), pin.neutral(m))
        return np.tile(np.diag(M), (N, 1))
    M0 = np.empty((N, 2))
    z = np.zeros((1, 2))
    for i in range(N):
        cf = {k: out["model_" + k][i] for k in _CF} | {"s2": structure.planar.s2}
        M, _, _ = cf_eval(_cf_array(cf, 0.0, structure.g_down), z, z)
        M0[i] = M[0, 0, 0], M[0, 1, 1]
    return M0


def _pack_common(mod, full: dict, N: int) -> np.ndarray:
    """The columns of P (mod.FIELDS of the run loop ``mod``, for its joint count)."""
    P = np.zeros((N, mod.NCOL))
    for name, width in mod.FIELDS:
        at = mod.COL[name]
        src = full["hf_window_samples"] if name == "hf_window" else full[name]
        P[:, at : at + width] = np.asarray(src, dtype=float).reshape(N, width)
    return P


def _pack_cf(structure, full, N, prefix=""):
    out = np.empty((N, 12))
    for i in range(N):
        cf = {k: full[prefix + k][i] for k in _CF} | {"s2": structure.planar.s2}
        out[i] = _cf_array(cf, float(full[prefix + "gravity"][i]), structure.g_down)
    return out


def _pack_chain(structure, full, N, prefix=""):
    """Rows of the compiled serial chain (toolkit/batch/_plant_chain.py) of the structure's robot,
    its gravity per run: the magnitude ``gravity`` [m/s^2] along the model's own direction (the
    world's -z when the model has none)."""
    from ._plant_chain import chain_row

    row = chain_row(structure.robot.model)
    g0 = np.asarray(structure.robot.model.gravity.linear, dtype=float)
    unit = g0 / np.linalg.norm(g0) if np.linalg.norm(g0) > 0 else np.array([0.0, 0.0, -1.0])
    out = np.tile(row, (N, 1))
    out[:, 1:4] = np.asarray(full[prefix + "gravity"], dtype=float)[:, None] * unit[None, :]
    return out


def _pack_law(law, full, N, nj) -> np.ndarray:
    """The law's columns (N, leaves x nj): leaf j, joint i at column j nj + i."""
    infos, _ = _law_names(law)
    cols = []
    for name, info in infos.items():
        if name == "rbf.grid":
            cols.append(np.zeros((N, nj)))
            continue
        a = np.asarray(full[name], dtype=float)
        cols.append(a.reshape(N, nj) if info.kind == "joint" else np.repeat(a.reshape(N, 1), nj, axis=1))
    return np.concatenate(cols, axis=1) if cols else np.zeros((N, 0))


# ------------------------------------------------------------------------------------------------
# runs
# ------------------------------------------------------------------------------------------------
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


def _params_object(law, structure):
    obj = law.params()
    if hasattr(obj, "rbf"):
        from ..params import Param

        rbf = dataclasses.replace(obj.rbf, grid=Param(int(structure.rbf_grid), "1", "batch"))
        obj = dataclasses.replace(obj, rbf=rbf)
    return obj


def simulate_batch(
    structure: BatchStructure,
    params: dict | None = None,
    law="bsmc",
    variant: str | None = None,
    *,
    n: int | None = None,
    traces: int | None = None,
    trace_runs=None,
    threads: int | None = None,
    engine: str = "auto",
    check_runs: int = 4,
    poll: int = 0,
) -> BatchResult:
    """Run N runs of ``law`` (a registered law's name or its declaration) on the structure's robot,
    with per-run ``params`` (name -> array, see :mod:`toolkit.batch.params`; N from their leading
    dimension or ``n``). variant: the law's reading/form/estimate (default: its first). traces:
    keep every traces-th sample (None: none; 1 with ``trace_runs=[i]``: the full record of run i).
    threads: kernel threads (1: no threading layer, for Dask workers; None: numba's setting).
    engine: "numba", "pinocchio" (the reference path) or "auto". check_runs: how many of the
    batch's distinct robot parameter rows are checked against Pinocchio before the run. poll:
    check for Ctrl-C / SIGTERM every ``poll`` steps (serial runs only; 0: never)."""
    law = law_of(law)
    vi = law.variant_index(variant)
    v = law.variants[vi] if law.variants else None
    full = resolve_params(structure, params or {}, law, n)
    N = len(full["K"])
    if engine == "auto":
        engine = "numba"
    if engine not in ("numba", "pinocchio"):
        raise InputError(f"engine must be 'numba', 'pinocchio' or 'auto', got {engine!r}")
    kind = "pin" if engine == "pinocchio" else ("cf" if structure.planar is not None else "chain")
    every, tidx = _trace_index(N, traces, trace_runs)
    if structure.planar is not None and check_runs > 0 and engine == "numba":
        _check_rows(structure, full, N, check_runs)
    pobj = _params_object(law, structure)
    nj = structure.robot.model.nv
    st0 = law.initial_state(pobj, nj)
    nsig = len(law.signals)
    fin = np.array([law.signals.index(s) for s in law.finals], dtype=np.int64)
    ncols = len(metric_columns(law.finals))
    outf = np.zeros((N, nj * ncols + 2))
    outi = np.zeros((N, len(lp.OUT_INT)), dtype=np.int64)
    R = int((tidx >= 0).sum())
    J = int(full["K"].max()) // every + 1 if every and R else 1
    trx = np.full((max(R, 1), J, 6 * nj), np.nan)
    trs = np.full((max(R, 1), J, nj * (3 + nsig)), np.nan)
    mod = loop_module(law, kind, nj)
    P = _pack_common(mod, full, N)
    L = _pack_law(law, full, N, nj)
    K = full["K"]
    stf = np.full((max(R, 1), st0.shape[0] if law.init is not None else 0), np.nan)  # the laws' final states
    args = (vi, K, st0, nsig, fin, 1 if law.start_inside else 0, outf, outi, every, trx, trs, stf)
    t0 = time.perf_counter()
    if engine == "pinocchio":
        used = 1
        _run_pinocchio(mod, structure, full, N, P, L, args, tidx, poll)
    else:
        if kind == "cf":
            PM, CM = _pack_cf(structure, full, N), _pack_cf(structure, full, N, "model_")
        else:
            PM, CM = _pack_chain(structure, full, N), _pack_chain(structure, full, N, "model_")
        used = 1 if N == 1 else max(1, min(int(threads) if threads is not None else get_threads(), N))
        if used == 1:
            with catching_signals():
                mod.run_rows(np.arange(N, dtype=np.int64), P, PM, CM, L, *args, tidx, poll)
        else:  # threads over interleaved shares of a shuffled order (balances early stops); no GIL held
            from concurrent.futures import ThreadPoolExecutor

            order = np.random.default_rng(0).permutation(N).astype(np.int64)
            shares = [np.ascontiguousarray(order[k::used]) for k in range(used)]
            with ThreadPoolExecutor(used) as pool:
                for f in [pool.submit(mod.run_rows, sh, P, PM, CM, L, *args, tidx, 0) for sh in shares]:
                    f.result()
    wall = time.perf_counter() - t0
    traces = _traces(law, every, tidx, trx, trs, full, outi[:, 0], nj)
    if traces is not None and law.init is not None:
        traces = dataclasses.replace(traces, final_state=stf[: traces.runs.size].copy())
    return _result(law, v, engine, outf, outi, wall, used, traces, full, nj)


def _pin_models(structure, full, i):
    """(plant model, controller model) of run i as Pinocchio models."""
    if structure.planar is not None:
        plant = _model_variant(structure.robot, **{k: full[k][i] for k in _CF}, gravity=full["gravity"][i])
        ctrl = _model_variant(
            structure.robot, **{k: full["model_" + k][i] for k in _CF}, gravity=full["model_gravity"][i]
        )
        return plant.model, ctrl.model

    def with_g(g):
        m = pin.Model(structure.robot.model)
        m.gravity = pin.Motion(np.array([0.0, 0.0, -float(g), 0.0, 0.0, 0.0]))
        return m

    return with_g(full["gravity"][i]), with_g(full["model_gravity"][i])


def _run_pinocchio(mod, structure, full, N, P, L, args, tidx, poll):
    from . import _plant_pin

    for i in range(N):
        plant, ctrl = _pin_models(structure, full, i)
        kp, kc = _plant_pin.register(plant), _plant_pin.register(ctrl)
        try:
            PM = np.full((N, 1), float(kp))
            CM = np.full((N, 1), float(kc))
            with catching_signals():
                mod.run_one(i, P, PM, CM, L, *args, tidx[i], poll)
        finally:
            _plant_pin.unregister(kp)
            _plant_pin.unregister(kc)


def _check_rows(structure, full, N, count):
    """Check the closed form of up to ``count`` distinct parameter rows (the extremes of m2 first)
    against Pinocchio models built with those parameters (plant and controller models)."""
    for prefix in ("", "model_"):
        keys = [prefix + k for k in _CF] + [prefix + "gravity"]
        rows = np.concatenate([np.asarray(full[k]).reshape(N, -1) for k in keys], axis=1)
        _, first = np.unique(rows, axis=0, return_index=True)
        nominal = np.concatenate(
            [np.ravel(_nominal_cf(structure.planar)[k]) for k in _CF]
            + [[np.linalg.norm(structure.robot.model.gravity.linear)]]
        )
        if first.size == 1 and np.array_equal(rows[first[0]], nominal):
            continue
        m2 = full[prefix + "m2"][first]
        pick = list(dict.fromkeys([first[np.argmin(m2)], first[np.argmax(m2)], *first.tolist()]))[:count]
        for i in pick:
            cf = {k: full[prefix + k][i] for k in _CF} | {"s2": structure.planar.s2}
            g = float(full[prefix + "gravity"][i])
            robot = _model_variant(structure.robot, **{k: full[prefix + k][i] for k in _CF}, gravity=g)
            check_closed_form(robot, cf, structure.g_down, g, states=16, seed=int(i))


def _traces(law, every, tidx, trx, trs, full, stop, nj):
    """The traces of the traced runs; t [s] is NaN past each run's last sample (stop: (N,) steps done)."""
    runs = np.flatnonzero(tidx >= 0)
    if every == 0 or runs.size == 0:
        return None
    J = trx.shape[1]
    t = (np.arange(J)[None, :] * every) * full["period"][runs, None]
    t = np.where(np.arange(J)[None, :] * every <= stop[runs, None], t, np.nan)
    at = {nm: trx[:, :, nj * i : nj * i + nj] for i, nm in enumerate(lp.TRACE_STATE)}
    step = {nm: trs[:, :, nj * i : nj * i + nj] for i, nm in enumerate(lp.TRACE_STEP)}
    sig = {nm: trs[:, :, nj * (3 + m) : nj * (4 + m)] for m, nm in enumerate(law.signals)}
    return BatchTraces(every, runs, t, **at, **step, signals=sig)


def _result(law, v, engine, outf, outi, wall, threads, traces, full=None, nj=2):
    names = metric_columns(law.finals)
    metrics = {name: outf[:, nj * i : nj * i + nj].copy() for i, name in enumerate(names)}
    return BatchResult(
        law=law.name,
        variant=v,
        engine=engine,
        completed=outi[:, 1] == 0,
        stop_step=outi[:, 0].copy(),
        stop_code=outi[:, 1].copy(),
        stop_time=outf[:, -2].copy(),
        stop_joint=outi[:, 4].copy(),
        stop_value=outf[:, -1].copy(),
        steps=outi[:, 2].copy(),
        refined_steps=outi[:, 3].copy(),
        metrics=metrics,
        wall_time=wall,
        threads=threads,
        traces=traces,
        params=full or {},
        signals=law.signals,
    )
