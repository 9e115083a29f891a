"""Metrics of a run record against the funnel (the reproduction's metrics.json)."""

from __future__ import annotations

import numpy as np

from .funnel import PAPER_FUNNEL, Funnel
from .record import RunRecord

__all__ = ["run_metrics", "METRIC_UNITS"]

METRIC_UNITS = {
    "max_abs_xi": "1",
    "violation_fraction": "1 (fraction of samples with |e| >= rho)",
    "first_violation_time": "s",
    "rms_error_2_10": "rad (RMS of e over 2 s <= t <= 10 s)",
    "max_abs_u": "N m",
    "total_variation_u": "N m (sum of |u_k+1 - u_k|)",
    "final_W_norm": "1 (||W^_i|| at the last sample)",
    "final_sigma_hat": "rad/s^2 (sigma^ at the last sample; None for FTSMC, which has none)",
}


def run_metrics(rec: RunRecord, funnel: Funnel = PAPER_FUNNEL) -> list[dict]:
    """Per joint: max |xi|, fraction of samples outside the funnel, first violation time (None if
    none), RMS error over [2, 10] s, max |u|, total variation of u, final ||W^|| and sigma^ (None
    when the controller has none). xi = e / rho at the record's samples."""
    rho = funnel(rec.t)[0]
    e = rec.q - rec.q_des
    xi = np.abs(e) / rho
    window = (rec.t >= 2.0) & (rec.t <= 10.0)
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
                "rms_error_2_10": float(np.sqrt(np.mean(e[window, i] ** 2))) if window.any() else None,
                "max_abs_u": float(np.abs(rec.u[:, i]).max()) if len(rec.u) else None,
                "total_variation_u": float(np.abs(np.diff(rec.u[:, i])).sum()) if len(rec.u) > 1 else 0.0,
                "final_W_norm": float(W[-1, i]) if W is not None and len(W) else None,
                "final_sigma_hat": float(sg[-1, i]) if sg is not None and len(sg) else None,
            }
        )
    return out
