"""One chunk of a study's runs (what a Dask task does) and the columns of its rows: the one place
that reads the engine's per-run result (:func:`toolkit.study_engine.run_scenarios`) and its metric
names, so that a rename there is one edit here."""

from __future__ import annotations

import re

from .errors import ToolkitError
from .study import StudySpec

__all__ = ["run_chunk", "row_columns", "run_row", "XI_METRIC"]

# The engine's per-run result, read here and nowhere else: run_scenarios gives (completed, stop
# time [s], stop reason, simulated s, {metric: [joint 1, joint 2]}, engine); the funnel verdict
# reads the metric below.
XI_METRIC = "max_abs_xi"


def run_chunk(spec_text: str, indices: list[int], engine: str = "auto", threads: int | None = 1, files=None):
    """Rows (one per run) of the runs ``indices`` of the study: its axis values, whether it left the
    funnel or failed (an error: the run could not be made, with the reason), stop time and reason,
    and the run's metrics per joint, from the batch engine. Pure: the same indices give the same
    rows. threads: numba threads (1 inside a Dask worker). files: {path: sha256} of the files the
    runs read (the study's identity): a file that changed since the study started stops the chunk."""
    from .study_engine import run_scenarios

    if files:
        from .identity import file_sha256

        for path, sha in files.items():
            now = file_sha256(path)
            if now != sha:
                raise ToolkitError(f"{path} changed while the study ran (sha256 {sha[:12]}... -> {str(now)[:12]}...)")
    st = StudySpec.from_toml(spec_text, check=False)
    scs, ok, rows = [], [], {}
    for k in indices:
        try:
            scs.append(st.scenario(k))
            ok.append(k)
        except ToolkitError as exc:  # e.g. a drawn value the scenario refuses: a failed run, kept
            rows[k] = _row(st, k, None, str(exc))
    try:
        results = list(zip(ok, run_scenarios(scs, threads=threads, engine=engine), strict=True)) if scs else []
    except ToolkitError:  # one run the batch refuses (e.g. a drawn value past a limit): run them one by one
        results = []
        for k, sc in zip(ok, scs, strict=True):
            try:
                results.append((k, run_scenarios([sc], threads=threads, engine=engine)[0]))
            except ToolkitError as exc:
                rows[k] = _row(st, k, None, re.sub(r"^run 0: ", "", str(exc)))  # the batch of one's index
    for k, res in results:
        rows[k] = _row(st, k, res, None)
    return [rows[k] for k in indices]


def run_row(st: StudySpec, k: int, res, error: str | None = None) -> dict:
    """The store's row of run k of the study from its engine result ``res`` (one row of
    :func:`toolkit.study_engine.run_scenarios`), or of a run that could not be made (res None,
    ``error`` its reason)."""
    return _row(st, k, res, error)


def _row(st: StudySpec, k: int, res, error) -> dict:
    g, r = divmod(k, st.runs)
    row = {"run": k, "grid_point": g, "draw": r}
    text_axes = {key for key, values in st.grid if any(isinstance(v, str) for v in values)}
    for key, v in st.axis_values(k).items():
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
        from .falsify import robustness

        row["robustness"] = float(robustness([res])[0])
    return row


def row_columns(st: StudySpec) -> list[tuple[str, str]]:
    """(column, type) of every row of the study's store, in order: "int64", "float64", "bool", "string"."""
    from .study_engine import METRIC_NAMES

    text_axes = {key for key, values in st.grid if any(isinstance(v, str) for v in values)}
    cols = [("run", "int64"), ("grid_point", "int64"), ("draw", "int64")]
    for key, v in st.axis_values(0).items():
        if isinstance(v, list):
            cols += [(f"{key}[{i + 1}]", "float64") for i in range(len(v))]
        else:
            cols.append((key, "string" if key in text_axes else "float64"))
    cols += [("completed", "bool"), ("left_funnel", "bool"), ("failed", "bool"), ("error", "string")]
    cols += [("stop_time", "float64"), ("stop_reason", "string"), ("sim_seconds", "float64"), ("engine", "string")]
    cols += [(f"{m}_{i}", "float64") for m in METRIC_NAMES for i in (1, 2)]
    if st.points:
        cols.append(("robustness", "float64"))
    return cols
