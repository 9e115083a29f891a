"""What the summaries of ``scorbot simulate`` and ``scorbot inspect`` say about a run, computed
from the run record's arrays alone (e = q - q_des, rho from the record's funnel or its ``rho``
signal): max |e_i| and RMS e_i [rad], max |xi_i| = max |e_i / rho_i| [-], and the funnel
verdict (inside, or left at the first sample where some |xi_i| >= 1). A funnel whose rho is not
finite and positive at every sample (a hand-made meta: rho_0 = rho_ss with alpha = -1e308, a
zero ``rho`` signal) is reported as unusable, never divided by.

Also the joint-limit check of a run (:func:`joint_limit_warning`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["usable_rho", "run_metrics", "joint_limit_warning", "format_metrics"]


def usable_rho(rec) -> tuple[np.ndarray | None, str | None]:
    """(rho [rad] of shape (K+1, n), None) when the record's funnel is known and rho is finite and
    positive at every sample; (None, why) otherwise (why None: the record gives no funnel)."""
    from .funnel import rho_of

    with np.errstate(all="ignore"):
        rho = rho_of(rec)
    if rho is None:
        return None, None
    with np.errstate(all="ignore"):
        xi = np.abs(rec.q - rec.q_des) / rho
    bad = ~(np.isfinite(rho) & (rho > 0))
    if bad.any():
        k = int(np.argmax(bad.any(axis=1)))
        return None, f"its funnel gives rho = {rho[k].tolist()} rad at t = {rec.t[k]:.6g} s (not finite and positive)"
    if not np.all(np.isfinite(xi)):  # rho so small (subnormal) that e / rho overflows
        k = int(np.argmax(~np.isfinite(xi).all(axis=1)))
        return None, f"e / rho overflows at t = {rec.t[k]:.6g} s (rho = {rho[k].tolist()} rad)"
    return rho, None


def run_metrics(rec) -> dict:
    """max |e| [rad], RMS e [rad], max |xi| [-] and the funnel verdict of a run record, per joint
    (lists over the joints). ``funnel``: "inside", "left" (then ``left_at`` [s] and
    ``left_joint``, 1-based), "unknown" (no funnel in the record) or "unusable" (``funnel_note``
    says why)."""
    e = rec.q - rec.q_des
    out = {
        "max_abs_error": np.abs(e).max(axis=0).tolist(),
        "rms_error": np.sqrt(np.mean(e**2, axis=0)).tolist(),
        "max_abs_xi": None,
        "funnel": "unknown",
        "left_at": None,
        "left_joint": None,
        "funnel_note": None,
    }
    rho, why = usable_rho(rec)
    if rho is None:
        if why is not None:
            out["funnel"], out["funnel_note"] = "unusable", why
        return out
    xi = np.abs(e) / rho
    out["max_abs_xi"] = xi.max(axis=0).tolist()
    outside = xi >= 1.0
    if outside.any():
        k = int(np.argmax(outside.any(axis=1)))
        out.update(funnel="left", left_at=float(rec.t[k] - rec.t[0]), left_joint=int(np.argmax(outside[k])) + 1)
    else:
        out["funnel"] = "inside"
    return out


def format_metrics(m: dict) -> str:
    """Two lines of text of :func:`run_metrics`' result."""

    def vec(v, fmt):
        return "[" + ", ".join(format(x, fmt) for x in v) + "]"

    line1 = f"max |e| = {vec(m['max_abs_error'], '.4g')} rad, RMS e = {vec(m['rms_error'], '.4g')} rad"
    if m["funnel"] == "inside":
        line2 = f"max |xi| = {vec(m['max_abs_xi'], '.4g')}: inside the funnel throughout"
    elif m["funnel"] == "left":
        line2 = (
            f"max |xi| = {vec(m['max_abs_xi'], '.4g')}: left the funnel at t = {m['left_at']:.6g} s "
            f"(joint {m['left_joint']})"
        )
    elif m["funnel"] == "unusable":
        line2 = f"funnel unusable: {m['funnel_note']}"
    else:
        line2 = "no funnel in the record: xi not computed"
    return f"{line1}\n{line2}"


def joint_limit_warning(rec, names, lower, upper) -> str | None:
    """One line when the run's q leaves [lower, upper] [rad] of some joint (the first sample it
    does, and how far it went), else None. Joints without limits (not finite, or lower = upper:
    no range given) are not checked."""
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    parts = []
    for i, name in enumerate(names):
        if not hi[i] > lo[i]:  # no range given (lower = upper, as URDF's default): not limited
            continue
        q = rec.q[:, i]
        out = np.zeros(q.shape, bool)
        if np.isfinite(lo[i]):
            out |= q < lo[i]
        if np.isfinite(hi[i]):
            out |= q > hi[i]
        if out.any():
            k = int(np.argmax(out))
            parts.append(
                f"{name} at t = {rec.t[k] - rec.t[0]:.6g} s (q from {q.min():.4g} to {q.max():.4g} rad, "
                f"limits [{lo[i]:.4g}, {hi[i]:.4g}] rad)"
            )
    return "the run leaves the joint limits: " + "; ".join(parts) if parts else None
