"""Metrics of a run record, as toolkit.metric_defs declares them (names, units, window,
thresholds). A record made by :func:`toolkit.runner.run` carries them in ``meta["metrics"]``,
computed by the run loop itself; any other record (a hand-wired :func:`toolkit.simulate.simulate`,
or a metric against another funnel) is replayed through the same compiled accumulation
(:func:`toolkit.metric_defs.metrics_of_arrays`), so the record's metrics and a study's columns are
one computation under the same names.

The funnel is read from the record (``meta["funnel"]``); a record without one is measured against
the funnel given, by default eq. 41's. The window is [0.2 T, T] of the run's planned duration T
(2-10 s for the paper's 10 s runs); it is reported with the metrics (``rms_window``) and every
label that uses it names it (:func:`window_label`).
"""

from __future__ import annotations

import math

import numpy as np

from . import spec
from .errors import InputError
from .funnel import PAPER_FUNNEL, Funnel
from .metric_defs import HF_WINDOW as HF_WINDOW_S
from .metric_defs import JUMP_THRESHOLD, METRICS, WINDOW_START, hf_samples, metrics_of_arrays
from .record import RunRecord

__all__ = [
    "run_metrics",
    "record_funnel",
    "rms_window",
    "window_label",
    "METRIC_UNITS",
    "HF_WINDOW",
    "JUMP_THRESHOLD",
]

HF_WINDOW = hf_samples(1e-3, HF_WINDOW_S)
"""Samples of the moving average of chatter_hf_rms_u at the paper's 1 kHz (toolkit.metric_defs)."""


def _finals() -> dict[str, str]:
    """{signal: unit} of the final signals the registered laws declare."""
    from .controllers import LAWS

    out = {}
    for law in LAWS.values():
        for f in law.finals:
            u = law.signal_units[law.signals.index(f)] if law.signal_units else "?"
            out.setdefault(f, u)
    return dict(sorted(out.items()))


_FINALS = _finals()
METRIC_UNITS = {
    "max_abs_xi": "1",
    "violation_fraction": "1 (fraction of samples with |e| >= rho)",
    "first_violation_time": "s",
    "rms_error": "rad (RMS of e over the window rms_window)",
    "max_abs_xi_window": "1 (max |xi| over the window rms_window)",
    "max_abs_u": "N m",
    "total_variation_u": "N m (sum of |u_k - u_k-1| over the whole run)",
    "chatter_tv_u": "N m (sum of |u_k - u_k-1| over the window rms_window)",
    "chatter_hf_rms_u": f"N m (RMS of u about its {HF_WINDOW}-sample centred moving average, over rms_window)",
    "chatter_jump_fraction": f"1 (fraction of steps with |u_k - u_k-1| > {JUMP_THRESHOLD:g} N m, over rms_window)",
    **{f"final_{s}": f"{u} ({s} at the last control step; None for a law without it)" for s, u in _FINALS.items()},
}
assert tuple(METRIC_UNITS)[: len(METRICS)] == tuple(m for m, _ in METRICS), "METRIC_UNITS follows metric_defs"


def record_funnel(rec: RunRecord, default: Funnel = PAPER_FUNNEL) -> Funnel:
    """The funnel of the run (from its meta), or ``default`` for a record that has none."""
    d = rec.meta.get("funnel")
    if d is None:
        return default
    try:
        return spec.from_dict(Funnel, d, "funnel.")
    except InputError as exc:
        raise InputError(f"the record's funnel is invalid: {exc}") from None


def rms_window(rec: RunRecord) -> tuple[float, float]:
    """The metrics' window [s]: the record's own, else [0.2 T, T] of the run's planned duration T."""
    m = rec.meta.get("metrics")
    if isinstance(m, dict) and isinstance(m.get("window"), list) and len(m["window"]) == 2:
        return float(m["window"][0]), float(m["window"][1])
    T = float(rec.meta.get("duration", rec.t[-1]))
    return WINDOW_START * T, T


def window_label(window) -> str:
    """ "2-10 s" for the window (2, 10) [s]: the label of every windowed metric."""
    lo, hi = window
    return f"{lo:g}-{hi:g} s"


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def run_metrics(rec: RunRecord, funnel: Funnel | None = None) -> list[dict]:
    """Per joint, the metrics of :data:`METRIC_UNITS` (None where undefined: no violation, no
    window, a law without that signal) and ``rms_window``. The record's own (``meta["metrics"]``,
    from the run loop) unless a funnel is given or the record has none; then the record's arrays
    through the same compiled accumulation."""
    lo, hi = rms_window(rec)
    n = rec.q.shape[1]
    own = rec.meta.get("metrics")
    if funnel is None and isinstance(own, dict) and isinstance(own.get("values"), dict):
        vals = own["values"]
        out = []
        for i in range(n):
            row = {k: (vals[k][i] if k in vals else None) for k in METRIC_UNITS}
            row["rms_window"] = [lo, hi]
            out.append(row)
        return out
    funnel = funnel or record_funnel(rec)
    rho = np.ascontiguousarray(funnel(rec.t)[0], dtype=float)
    e = np.ascontiguousarray(rec.q - rec.q_des, dtype=float)
    period = float(rec.meta.get("sample_period", rec.t[1] - rec.t[0] if len(rec.t) > 1 else 1e-3))
    M = metrics_of_arrays(
        np.ascontiguousarray(rec.t, dtype=float), e, rho, np.ascontiguousarray(rec.u, dtype=float), lo, hi,
        hf_samples(period), float(JUMP_THRESHOLD),
    )  # fmt: skip
    out = []
    for i in range(n):
        row = {name: _num(M[m, i]) for m, (name, _) in enumerate(METRICS)}
        for s in _FINALS:
            sig = rec.signals.get(s)
            row[f"final_{s}"] = _num(sig[-1, i]) if sig is not None and len(sig) else None
        row["rms_window"] = [lo, hi]
        out.append(row)
    return out
