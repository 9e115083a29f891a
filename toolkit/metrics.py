"""Metrics of a run record against the funnel the run used (the reproduction's metrics.json).

The funnel is read from the record (``meta["funnel"]``, written by :func:`toolkit.runner.run`);
a record made without one (a hand-wired :func:`toolkit.simulate.simulate`) is measured against
the funnel given, by default eq. 41's. The window is [0.2 T, T] of the run's planned duration T
(2-10 s for the paper's 10 s runs); it is reported with the metrics (``rms_window``) and every
label that uses it names it (:func:`window_label`).

Chattering, three measures of the held input u [N m] over the window (the paper's "less
chattering" claim of Fig. 6 is checked against each, ``analyses/audit_chatter.py``):

* ``chatter_tv_u``: total variation sum_k |u_k+1 - u_k| [N m] over the window;
* ``chatter_hf_rms_u``: RMS of u about its centred moving average of ``HF_WINDOW`` = 51 samples
  (51 ms at 1 kHz) [N m]: the part of u faster than about 20 Hz;
* ``chatter_jump_fraction``: fraction of steps with |u_k+1 - u_k| > ``JUMP_THRESHOLD`` = 1 N m
  (a rate of 1000 N m/s at 1 kHz) [1].
"""

from __future__ import annotations

import numpy as np

from . import spec
from .errors import InputError
from .funnel import PAPER_FUNNEL, Funnel
from .record import RunRecord

__all__ = [
    "run_metrics",
    "record_funnel",
    "rms_window",
    "window_label",
    "chatter",
    "moving_average",
    "METRIC_UNITS",
    "HF_WINDOW",
    "JUMP_THRESHOLD",
]

HF_WINDOW = 51
"""choice: samples of the centred moving average of chatter_hf_rms_u (51 ms at 1 kHz, odd so
that it is centred; a 0.4 Hz reference and its first harmonics pass it almost unchanged)."""

JUMP_THRESHOLD = 1.0
"""choice: |u_k+1 - u_k| [N m] above which a step counts as a jump in chatter_jump_fraction
(1000 N m/s at 1 kHz: the smooth part of any paper run changes u by < 0.1 N m per step)."""

METRIC_UNITS = {
    "max_abs_xi": "1",
    "violation_fraction": "1 (fraction of samples with |e| >= rho)",
    "first_violation_time": "s",
    "rms_error": "rad (RMS of e over the window rms_window)",
    "max_abs_u": "N m",
    "total_variation_u": "N m (sum of |u_k+1 - u_k| over the whole run)",
    "chatter_tv_u": "N m (sum of |u_k+1 - u_k| over the window rms_window)",
    "chatter_hf_rms_u": f"N m (RMS of u about its {HF_WINDOW}-sample centred moving average, over rms_window)",
    "chatter_jump_fraction": f"1 (fraction of steps with |u_k+1 - u_k| > {JUMP_THRESHOLD:g} N m, over rms_window)",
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


def window_label(window) -> str:
    """ "2-10 s" for the window (2, 10) [s]: the label of every windowed metric."""
    lo, hi = window
    return f"{lo:g}-{hi:g} s"


def moving_average(x: np.ndarray, width: int = HF_WINDOW) -> np.ndarray:
    """Centred moving average of x (K,) over ``width`` samples (odd), the ends averaged over the
    samples that exist (no padding)."""
    x = np.asarray(x, dtype=float)
    if width < 1 or width % 2 == 0:
        raise InputError(f"moving-average width must be a positive odd number of samples, got {width}")
    h = width // 2
    c = np.concatenate([[0.0], np.cumsum(x)])
    k = np.arange(len(x))
    lo, hi = np.maximum(k - h, 0), np.minimum(k + h + 1, len(x))
    return (c[hi] - c[lo]) / (hi - lo)


def chatter(u: np.ndarray, width: int = HF_WINDOW, threshold: float = JUMP_THRESHOLD) -> dict:
    """The three chattering measures of one input series u (K,) [N m]: total variation [N m],
    RMS about the centred moving average of ``width`` samples [N m], fraction of steps with
    |du| > ``threshold`` [1]. An empty or one-sample series has zero chattering."""
    u = np.asarray(u, dtype=float)
    if len(u) < 2:
        return {"chatter_tv_u": 0.0, "chatter_hf_rms_u": 0.0, "chatter_jump_fraction": 0.0}
    du = np.abs(np.diff(u))
    hf = u - moving_average(u, width)
    return {
        "chatter_tv_u": float(du.sum()),
        "chatter_hf_rms_u": float(np.sqrt(np.mean(hf * hf))),
        "chatter_jump_fraction": float(np.mean(du > threshold)),
    }


def run_metrics(rec: RunRecord, funnel: Funnel | None = None) -> list[dict]:
    """Per joint: max |xi|, fraction of samples outside the funnel, first violation time (None if
    none), RMS error over :func:`rms_window`, max |u|, total variation of u over the run, the three
    chattering measures of :func:`chatter` over the window, final ||W^|| and sigma^ (None when the
    controller has none). xi = e / rho at the record's samples; the funnel is the record's
    (:func:`record_funnel`) unless one is given."""
    funnel = funnel or record_funnel(rec)
    rho = funnel(rec.t)[0]
    e = rec.q - rec.q_des
    xi = np.abs(e) / rho
    lo, hi = rms_window(rec)
    window = (rec.t >= lo - 1e-12) & (rec.t <= hi + 1e-12)
    uwin = window[: len(rec.u)]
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
                **chatter(rec.u[uwin, i]),
                "final_W_norm": float(W[-1, i]) if W is not None and len(W) else None,
                "final_sigma_hat": float(sg[-1, i]) if sg is not None and len(sg) else None,
            }
        )
    return out
