"""Metrics of a run record against the funnel the run used (the reproduction's metrics.json).

The funnel is read from the record (``meta["funnel"]``, written by :func:`toolkit.runner.run`);
a record made without one (a hand-wired :func:`toolkit.simulate.simulate`) is measured against
the funnel given, by default eq. 41's. The RMS window is [0.2 T, T] of the run's planned
duration T (2-10 s for the paper's 10 s runs), and is reported with the metrics.
"""

from __future__ import annotations

import numpy as np

from . import spec
from .errors import InputError
from .funnel import PAPER_FUNNEL, Funnel
from .record import RunRecord

__all__ = ["run_metrics", "record_funnel", "rms_window", "METRIC_UNITS"]

METRIC_UNITS = {
    "max_abs_xi": "1",
    "violation_fraction": "1 (fraction of samples with |e| >= rho)",
    "first_violation_time": "s",
    "rms_error": "rad (RMS of e over the window rms_window)",
    "max_abs_u": "N m",
    "total_variation_u": "N m (sum of |u_k+1 - u_k|)",
    "final_W_norm": "1 (||W^_i|| at the last sample; None for a law without W^)",
    "final_sigma_hat": "rad/s^2 (sigma^ at the last sample; None for a law without sigma^)",
}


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
    """[0.2 T, T] [s] of the run's planned duration T."""
    T = float(rec.meta.get("duration", rec.t[-1]))
    return 0.2 * T, T


def run_metrics(rec: RunRecord, funnel: Funnel | None = None) -> list[dict]:
    """Per joint: max |xi|, fraction of samples outside the funnel, first violation time (None if
    none), RMS error over :func:`rms_window`, max |u|, total variation of u, final ||W^|| and
    sigma^ (None when the controller has none). xi = e / rho at the record's samples; the funnel
    is the record's (:func:`record_funnel`) unless one is given."""
    funnel = funnel or record_funnel(rec)
    rho = funnel(rec.t)[0]
    e = rec.q - rec.q_des
    xi = np.abs(e) / rho
    lo, hi = rms_window(rec)
    window = (rec.t >= lo - 1e-12) & (rec.t <= hi + 1e-12)
    out = []
    for i in range(e.shape[1]):
        viol = xi[:, i] >= 1.0
        W = rec.signals.get("W_norm")
        sg = rec.signals.get("sigma_hat")
        out.append(
            {
                "max_abs_xi": float(xi[:, i].max()),
                "violation_fraction": float(viol.mean()),
                "first_violation_time": float(rec.t[np.argmax(viol)]) if viol.any() else None,
                "rms_error": float(np.sqrt(np.mean(e[window, i] ** 2))) if window.any() else None,
                "rms_window": [lo, hi],
                "max_abs_u": float(np.abs(rec.u[:, i]).max()) if len(rec.u) else None,
                "total_variation_u": float(np.abs(np.diff(rec.u[:, i])).sum()) if len(rec.u) > 1 else 0.0,
                "final_W_norm": float(W[-1, i]) if W is not None and len(W) else None,
                "final_sigma_hat": float(sg[-1, i]) if sg is not None and len(sg) else None,
            }
        )
    return out
