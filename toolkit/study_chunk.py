"""One chunk of a study's runs (what a Dask task, or the calling process, does) and the columns of
its rows: the one place that reads the engine's per-run result (:func:`toolkit.study_engine.run_rows`)
and its metric names, so that a rename there is one edit here."""

from __future__ import annotations

import itertools
import re

import numpy as np

from .errors import ToolkitError
from .study import StudySpec

__all__ = ["run_chunk", "row_columns", "run_row", "robustness", "XI_METRIC"]

# The engine's per-run result, read here and nowhere else: run_rows gives (completed, stop
# time [s], stop reason, simulated s, {metric: [joint 1, joint 2]}, engine); the funnel verdict
# reads the metric below.
XI_METRIC = "max_abs_xi"


def run_chunk(
    spec_text: str, indices: list[int], engine: str = "auto", threads: int | None = 1, files=None, spec=None,
    first: int | None = None,
):  # fmt: skip
    """Rows (one per run) of the runs ``indices`` of the study: its axis values, whether it left the
    funnel or failed (an error: the run could not be made, with the reason), stop time and reason,
    and the run's metrics per joint, from the batch engine. Pure: the same indices give the same
    rows. threads: numba threads (1 inside a Dask worker). files: {path: sha256} of the files the
    runs read (the study's identity): a file that changed since the study started stops the chunk.
    spec: the StudySpec of ``spec_text`` when the caller has it (the in-process path). first: the
    half of an uncached run loop's callees to compile first (toolkit.batch.compile.compile_first:
    on Dask the task's place in the submission order modulo 2, so that the first two tasks, on two
    workers, share the first compile; None in-process).

    A run's batch parameters come from its grid point's scenario, made once per grid point, with
    the run's random values set as the scenario would set them (:class:`toolkit.study_engine.RowMaker`:
    the same checks and messages, no Scenario per run); a study with a random axis that is not a
    plain parameter (period, duration, gravity, ...) makes each run's Scenario."""
    if files:
        from .identity import file_sha256

        for path, sha in files.items():
            now = file_sha256(path)
            if now != sha:
                raise ToolkitError(f"{path} changed while the study ran (sha256 {sha[:12]}... -> {str(now)[:12]}...)")
    from .batch.compile import compile_first

    compile_first(first)
    st = spec if spec is not None else StudySpec.from_toml(spec_text, check=False)
    rows, batches = {}, {}
    for k, vals, (maker, row, error) in _batch_rows(st, indices):
        if error is not None:  # e.g. a drawn value the scenario refuses: a failed run, kept
            rows[k] = _row(st, k, vals, None, error)
        else:
            batches.setdefault(maker.batch_key, (maker, []))[1].append((k, vals, row))
    for maker, runs in batches.values():
        for (k, vals, _), res in zip(runs, _run_batch(maker, [r for _, _, r in runs], threads, engine), strict=True):
            rows[k] = _row(st, k, vals, *res)
    return [rows[k] for k in indices]


def run_row(st: StudySpec, k: int, res, error: str | None = None) -> dict:
    """The store's row of run k of the study from its engine result ``res`` (one row of
    :func:`toolkit.study_engine.run_scenarios`), or of a run that could not be made (res None,
    ``error`` its reason)."""
    return _row(st, k, st.axis_values(k), res, error)


def _batch_rows(st: StudySpec, indices):
    """(run, its axis values, (RowMaker, batch row, None) or (None, None, the reason it cannot be
    made)) of every run: a RowMaker per grid point, given the runs' random values, or one per run
    (its Scenario) when a random axis is not one RowMaker takes or the grid point alone is refused."""
    from .study_engine import RowMaker

    grid_keys = {k for k, _ in st.grid}
    for g, ks in itertools.groupby(indices, key=lambda k: k // st.runs):
        ks = list(ks)
        vals = [st.axis_values(k) for k in ks]
        try:
            maker = RowMaker(st.scenario(g * st.runs, draws=False))
            if not all(maker.supports(key) for key, _, _ in st.random):
                maker = None
        except ToolkitError:  # the grid point alone is refused: each run says why (Scenario.set)
            maker = None
        if maker is not None:
            made = maker.make([{k: v for k, v in x.items() if k not in grid_keys} for x in vals], f"study '{st.name}'")
            for k, x, row in zip(ks, vals, made, strict=True):
                yield k, x, ((None, None, str(row)) if isinstance(row, Exception) else (maker, row, None))
            continue
        for k, x in zip(ks, vals, strict=True):
            try:
                m = RowMaker(st.scenario(k))
                yield k, x, (m, m.row, None)
            except ToolkitError as exc:
                yield k, x, (None, None, str(exc))


def _run_batch(maker, rows, threads, engine):
    """[(result, None) or (None, error)] of the rows in one batch; when the batch refuses them (one
    run's drawn value past a limit), each run alone, so that only the refused ones fail."""
    from .study_engine import run_rows

    args = (maker.structure, maker.law, maker.variant)
    try:
        return [(r, None) for r in run_rows(*args, rows, threads=threads, engine=engine)]
    except ToolkitError:
        out = []
        for row in rows:
            try:
                out.append((run_rows(*args, [row], threads=threads, engine=engine)[0], None))
            except ToolkitError as exc:
                out.append((None, re.sub(r"^run 0: ", "", str(exc))))  # the batch of one's index
        return out


def _row(st: StudySpec, k: int, vals: dict, res, error) -> dict:
    g, r = divmod(k, st.runs)
    row = {"run": k, "grid_point": g, "draw": r}
    text_axes = _text_axes(st)
    for key, v in vals.items():
        if isinstance(v, list):
            for i, x in enumerate(v):
                row[f"{key}[{i + 1}]"] = float(x)
        else:
            row[key] = str(v) if key in text_axes else float(v)
    if res is None:
        row.update(completed=False, left_funnel=False, failed=True, error=error, stop_time=0.0, stop_reason="",
                   sim_seconds=0.0, engine="")  # fmt: skip
        if st.points:
            row["robustness"] = None
        return row
    completed, stop_time, reason, sim, metrics, engine = res
    xi = [x for x in metrics.get(XI_METRIC, []) if x is not None]
    left = (not completed) or any(x >= 1.0 for x in xi)
    row.update(completed=completed, left_funnel=left, failed=False, error="", stop_time=stop_time,
               stop_reason=reason, sim_seconds=sim, engine=engine)  # fmt: skip
    for name, per_joint in metrics.items():
        for i, v in enumerate(per_joint, 1):
            row[f"{name}_{i}"] = v
    if st.points:  # a study of given points (a search's runs): its objective
        row["robustness"] = float(robustness([res])[0])
    return row


def robustness(metrics_rows) -> np.ndarray:
    """r = 1 - max over joints of max |ξ| [1] per run (run_scenarios rows); a missing (non-finite)
    number: -1; a run that stopped: at most 0."""
    out = []
    for completed, _, _, _, m, _ in metrics_rows:
        r = 1.0 - max(np.inf if v is None else v for v in m["max_abs_xi"])
        if not np.isfinite(r):
            r = -1.0
        out.append(r if completed else min(r, 0.0))  # a run that stopped is a counterexample
    return np.array(out)


def _text_axes(st: StudySpec) -> set:
    return {key for key, values in st.grid if any(isinstance(v, str) for v in values)}


def row_columns(st: StudySpec, joints: int | None = None) -> list[tuple[str, str]]:
    """(column, type) of every row of the study's store, in order: "int64", "float64", "bool", "string";
    joints: the arm's joint count n (columns NAME_1 ... NAME_n of each metric; None: the study's)."""
    from .study_engine import METRIC_NAMES

    text_axes = _text_axes(st)
    cols = [("run", "int64"), ("grid_point", "int64"), ("draw", "int64")]
    for key, v in st.axis_values(0).items():
        if isinstance(v, list):
            cols += [(f"{key}[{i + 1}]", "float64") for i in range(len(v))]
        else:
            cols.append((key, "string" if key in text_axes else "float64"))
    cols += [("completed", "bool"), ("left_funnel", "bool"), ("failed", "bool"), ("error", "string")]
    cols += [("stop_time", "float64"), ("stop_reason", "string"), ("sim_seconds", "float64"), ("engine", "string")]
    n = st.joints if joints is None else int(joints)
    cols += [(f"{m}_{i}", "float64") for m in METRIC_NAMES for i in range(1, n + 1)]
    if st.points:
        cols.append(("robustness", "float64"))
    return cols
