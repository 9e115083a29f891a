"""Figures (matplotlib, Agg backend). The only toolkit module besides replay/cli that draws.

Run figures draw what each run's record holds, with no case per controller: a run's colour comes
from :data:`PALETTE` in the order runs are first drawn in the process (:func:`colour_of`), the
funnel rho_i(t) from the record (:func:`rho_of`), and the adaptation figure draws each requested
signal for the runs that recorded it. Legends sit outside the data; the run figures share one
width (:data:`WIDTH`) and a height per row (:data:`ROW`), so that they line up on the report page.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .funnel import rho_of
from .io import atomic_write  # noqa: E402

__all__ = [
    "plt",
    "save_figure",
    "model_check_figure",
    "coupling_time_figure",
    "coupling_sweep_figure",
    "nominal_figure",
    "PALETTE",
    "colour_of",
    "rho_of",
    "tracking_figure",
    "error_funnel_figure",
    "xi_figure",
    "adaptation_figure",
    "input_figure",
    "varsigma_figure",
]

WIDTH = 9.0  # in: the run figures' width (the report's column at 120 dpi)
ROW = 2.3  # in: height per row of axes
PALETTE = (  # Okabe & Ito's colour-blind safe set (yellow darkened to read on white), then greys
    "#0072B2",
    "#D55E00",
    "#009E73",
    "#CC79A7",
    "#E69F00",
    "#56B4E9",
    "#8C7A00",
    "#555555",
)
_SEEN: dict[str, str] = {}


def colour_of(name: str) -> str:
    """The run's colour: the next palette entry the first time a name is drawn in this process,
    the same one after (so one run has one colour across a job's figures and its replay)."""
    if name not in _SEEN:
        _SEEN[name] = PALETTE[len(_SEEN) % len(PALETTE)]
    return _SEEN[name]


def _legend_above(fig, axes, ncol=None, **kw):
    """One legend for the figure, above the axes (outside the data), from the first axes' handles."""
    handles, labels = axes.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside upper center", ncol=ncol or min(len(labels), 6), fontsize=9, **kw)


def save_figure(fig, stem: str | os.PathLike) -> list[Path]:
    """Save ``fig`` as ``stem.png`` and ``stem.svg`` atomically; close it; return the paths."""
    stem = Path(stem)
    out = []
    for ext in ("png", "svg"):
        path = stem.with_suffix(f".{ext}")
        atomic_write(path, lambda tmp, ext=ext: fig.savefig(tmp, format=ext, dpi=120, bbox_inches="tight"))
        out.append(path)
    plt.close(fig)
    return out


def model_check_figure(report, q2: np.ndarray, h: np.ndarray):
    """Left: per-state error distributions of the 'equal' rows of a ConsistencyReport (log10).
    Right: C_printed - C_christoffel per unit rate over q2: D11/dq2 = -h(q2), D12/dq1 = +h(q2),
    h = m2 L1 L2 sin q2 [kg m^2]. Legends below the axes."""
    fig, (ax1, ax2) = plt.subplots(
        1, 2, figsize=(WIDTH + 1, 4.8), layout="constrained", gridspec_kw={"width_ratios": [1.7, 1]}
    )
    floor = 1e-18
    bins = np.linspace(-18, -11, 57)
    for k, r in enumerate(x for x in report.rows if x.expect == "equal" and x.per_state is not None):
        ax1.hist(
            np.log10(np.maximum(r.per_state, floor)),
            bins=bins,
            histtype="step",
            lw=1.2,
            color=PALETTE[k % len(PALETTE)],
            ls=("-", "--", ":")[k // len(PALETTE) % 3],
            label=f"{r.quantity} vs {r.reference} [{r.unit}]",
        )
    ax1.set_xlabel("log10 max |Pinocchio − reference| per state")
    ax1.set_ylabel(f"states (of {report.n_states})")
    ax1.set_title("Pinocchio against the closed form and itself", fontsize=10)
    ax1.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    order = np.argsort(q2)
    ax2.plot(q2[order], -h[order], label="(C_printed − C)₁₁ / q2' = −h(q2)")
    ax2.plot(q2[order], h[order], label="(C_printed − C)₁₂ / q1' = +h(q2)")
    ax2.axhline(0, color="k", lw=0.5)
    ax2.set_xlabel("q2 [rad]")
    ax2.set_ylabel("[kg m²]")
    ax2.set_title("printed C of eq. 40 minus Pinocchio's (Christoffel) C", fontsize=10)
    ax2.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=1, frameon=False)
    return fig


def coupling_time_figure(report, joint: int, name: str):
    """tau_i, R_i and R_i's four parts over time along one reference [N m]; legends right of the axes."""
    res, t = report.result, report.t
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(WIDTH, 2 * ROW + 0.8), sharex=True, layout="constrained")
    ax1.plot(t, res.tau[:, joint], label="τ_i (inverse dynamics)")
    ax1.plot(t, res.R[:, joint], label="R_i (eq. 3)")
    ax1.set_ylabel("[N m]")
    ax1.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
    ax1.set_title(
        f"{name}: torque and coupling term (split {report.split.kind}, q̄ = {tuple(report.split.nominal)} rad, "
        f"{report.split.coriolis} C; q_d = {report.amplitude:g} sin(2π {report.frequency:.4g} t) rad)",
        fontsize=9,
    )
    ax2.plot(t, res.R[:, joint], "k", lw=1.5, label="R_i")
    for part in ("inertial", "mismatch", "velocity", "gravity"):
        ax2.plot(t, res.parts[part][:, joint], lw=1, label=part)
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("[N m]")
    ax2.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False, title="parts of R_i")
    return fig


def coupling_sweep_figure(sweep, joint_names):
    """Per joint: peak |R_i| / peak |tau_i| (log colour) and the dominant part over (A, f)."""
    from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm

    parts = ("inertial", "mismatch", "velocity", "gravity")
    fig, axes = plt.subplots(2, 2, figsize=(WIDTH + 1, 7.5), layout="constrained")
    f, A = sweep.frequencies, sweep.amplitudes
    cmap = ListedColormap(["tab:blue", "tab:orange", "tab:green", "tab:red"])
    for i, name in enumerate(joint_names):
        ax = axes[0, i]
        r = np.maximum(sweep.ratio[..., i], 1e-6)
        m = ax.pcolormesh(f, A, r, norm=LogNorm(vmin=r.min(), vmax=r.max()), shading="nearest")
        fig.colorbar(m, ax=ax, label="peak |R_i| / peak |tau_i|")
        ax.set_title(f"{name}: coupling relative to torque")
        ax = axes[1, i]
        m = ax.pcolormesh(
            f, A, sweep.dominant[..., i], cmap=cmap, norm=BoundaryNorm([-0.5, 0.5, 1.5, 2.5, 3.5], 4), shading="nearest"
        )
        cb = fig.colorbar(m, ax=ax, ticks=[0, 1, 2, 3])
        cb.ax.set_yticklabels(parts)
        ax.set_title(f"{name}: part of R_i with the largest peak")
        for ax in axes[:, i]:
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("f [Hz]")
            ax.set_ylabel("A [rad]")
            ax.plot([0.4], [0.1], "w*", ms=12, mec="k")
    fig.suptitle(
        f"q_d = A sin(2π f t) on both joints, {sweep.duration:g} s at {sweep.rate:g} Hz; "
        f"split {sweep.split.kind}, q̄ = {tuple(sweep.split.nominal)} rad, {sweep.split.coriolis} C; "
        "★ the paper's reference (A = 0.1 rad, f = 0.4 Hz)",
        fontsize=10,
    )
    return fig


def nominal_figure(ns, joint_names):
    """Peak |R_i| [N m] on the paper's reference against the nominal configuration q̄."""
    fig, axes = plt.subplots(1, 2, figsize=(WIDTH + 1, 3.8), layout="constrained")
    for i, name in enumerate(joint_names):
        ax = axes[i]
        m = ax.pcolormesh(ns["grid2"], ns["grid1"], ns["peak_R"][..., i], shading="nearest")
        fig.colorbar(m, ax=ax, label="peak |R_i| [N m]")
        ax.plot([0], [0], "w*", ms=12, mec="k")
        ax.set_xlabel("q̄2 [rad]")
        ax.set_ylabel("q̄1 [rad]")
        ax.set_title(f"{name}: coupling vs nominal configuration (frozen split); ★ q̄ = 0", fontsize=9)
    return fig


def _rho_or(rec, funnel):
    """The record's rho (:func:`rho_of`), else the given funnel's at the record's times, else None."""
    rho = rho_of(rec)
    if rho is None and funnel is not None:
        rho = funnel(rec.t)[0]
    return rho


def _joints(runs) -> int:
    return next(iter(runs.values())).q.shape[1]


def tracking_figure(runs: dict, title: str):
    """q_i and q_di [rad] over t [s] for each run (Figs. 3-4)."""
    n = _joints(runs)
    fig, axes = plt.subplots(n, 1, figsize=(WIDTH, n * ROW + 0.9), sharex=True, squeeze=False, layout="constrained")
    first = next(iter(runs.values()))
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(first.t, first.q_des[:, i], "k--", lw=1, label="q_d")
        for name, rec in runs.items():
            ax.plot(rec.t, rec.q[:, i], color=colour_of(name), lw=1, label=name)
        ax.set_ylabel(f"q{i + 1} [rad]")
    axes[-1, 0].set_xlabel("t [s]")
    axes[0, 0].set_title(title, fontsize=10)  # (a suptitle would sit under the legend)
    _legend_above(fig, axes[0, 0])
    return fig


def error_funnel_figure(runs: dict, funnel=None):
    """e_i [rad] of every run against +-rho_i (Figs. 4c, d); a zoomed lower row (|e| <= 3 rho_ss)
    after t = 1 s. rho from each record (:func:`rho_of`), else from ``funnel``."""
    n = _joints(runs)
    fig, axes = plt.subplots(2, n, figsize=(WIDTH, 2 * ROW + 0.9), sharex="col", squeeze=False, layout="constrained")
    rhos = {name: _rho_or(rec, funnel) for name, rec in runs.items()}
    known = {k: v for k, v in rhos.items() if v is not None}
    ref = next(iter(known), None)
    same = ref is not None and all(v.shape == known[ref].shape and np.allclose(v, known[ref]) for v in known.values())
    t_end = max(float(r.t[-1]) for r in runs.values())
    for i in range(n):
        rho_ss = min((float(v[:, i].min()) for v in known.values()), default=None)
        for row in (0, 1):
            ax = axes[row, i]
            if same:
                t = runs[ref].t
                ax.fill_between(t, -known[ref][:, i], known[ref][:, i], color="0.86", lw=0, label="|e| < ρ")
            for name, rec in runs.items():
                c = colour_of(name)
                ax.plot(rec.t, rec.q[:, i] - rec.q_des[:, i], color=c, lw=0.8, label=name)
                if not same and rhos[name] is not None:
                    for sgn in (-1, 1):
                        ax.plot(rec.t, sgn * rhos[name][:, i], color=c, lw=0.7, ls="--")
            if row == 1:
                if rho_ss is not None:
                    ax.set_ylim(-3 * rho_ss, 3 * rho_ss)
                ax.set_xlim(min(1.0, 0.5 * t_end), t_end)
                ax.set_xlabel("t [s]")
            ax.set_ylabel(f"e{i + 1} [rad]" + (" (zoom)" if row == 1 else ""))
        axes[0, i].set_title(f"joint {i + 1}: tracking error and funnel", fontsize=10)
    _legend_above(fig, axes[0, 0])
    return fig


def xi_figure(runs: dict, funnel=None):
    """|xi_i| = |e_i| / rho_i [-] (log scale) with the barrier |xi| = 1; runs whose funnel is
    unknown (no rho in the record, no ``funnel``) are left out and named in the title."""
    n = _joints(runs)
    fig, axes = plt.subplots(1, n, figsize=(WIDTH, ROW + 1.2), squeeze=False, layout="constrained")
    left_out = []
    for name, rec in runs.items():
        rho = _rho_or(rec, funnel)
        if rho is None:
            left_out.append(name)
            continue
        xi = np.abs(rec.q - rec.q_des) / rho
        for i, ax in enumerate(axes[0]):
            ax.semilogy(rec.t, np.maximum(xi[:, i], 1e-6), color=colour_of(name), lw=0.8, label=name)
    for i, ax in enumerate(axes[0]):
        ax.axhline(1.0, color="k", lw=1, ls="--", label="|ξ| = 1 (barrier)")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"|ξ{i + 1}| = |e{i + 1}|/ρ{i + 1} [-]")
    if left_out:
        axes[0, 0].set_title(f"no funnel known for {', '.join(left_out)} (not drawn)", fontsize=9, loc="left")
    _legend_above(fig, axes[0, 0])
    return fig


SIGNAL_LABELS = {  # axis labels of recorded signals (by signal, never by controller)
    "W_norm": "‖Ŵ_{i}‖ [-]",
    "sigma_hat": "σ̂_{i} [rad/s²]",
    "F_hat": "F̂_{i} = Ŵ_{i}ᵀΦ [rad/s²]",
    "s": "s_{i}",
    "xi": "ξ_{i} [-]",
    "rho": "ρ_{i} [rad]",
    "e": "e_{i} [rad]",
}


def _signal_label(name: str, i: int, runs: dict) -> str:
    for rec in runs.values():  # a law's own declaration in the record wins
        decl = rec.meta.get("controller", {}).get("signals")
        if isinstance(decl, dict) and isinstance(decl.get(name), dict):
            d = decl[name]
            return f"{d.get('label', name)}_{i} [{d.get('unit', '?')}]"
    return SIGNAL_LABELS.get(name, name + "_{i}").format(i=i)


def adaptation_figure(runs: dict, signals=("W_norm", "sigma_hat")):
    """Recorded signals over t [s], one row per signal in ``signals`` that some run recorded, one
    column per joint (Fig. 5b, c: ||W^_i|| and sigma^_i). A run is drawn in the rows of the signals
    it has; a series that is identically zero says so in the legend."""
    names = [s for s in signals if any(s in r.signals for r in runs.values())]
    n = _joints(runs)
    rows = max(len(names), 1)
    fig, axes = plt.subplots(
        rows, n, figsize=(WIDTH, rows * ROW + 0.9), sharex=True, squeeze=False, layout="constrained"
    )
    labelled = set()
    for r_i, sig in enumerate(names):
        for name, rec in runs.items():
            if sig not in rec.signals:
                continue
            x = np.asarray(rec.signals[sig])
            t = rec.t[: len(x)]
            zero = not np.any(x)
            for i in range(n):
                label = None
                if (name, zero) not in labelled:
                    label = name + (" (records 0: none)" if zero else "")
                    labelled.add((name, zero))
                axes[r_i, i].plot(t, x[:, i], color=colour_of(name), lw=1, ls=":" if zero else "-", label=label)
        for i in range(n):
            axes[r_i, i].set_ylabel(_signal_label(sig, i + 1, runs))
    for i in range(n):
        axes[-1, i].set_xlabel("t [s]")
    if not names:
        axes[0, 0].text(0.5, 0.5, f"no run records {', '.join(signals)}", ha="center", transform=axes[0, 0].transAxes)
    handles, labels = [], []
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if handles:
        fig.legend(handles, labels, loc="outside upper center", ncol=min(len(labels), 4), fontsize=9)
    return fig


def input_figure(runs: dict, settle: float = 0.2):
    """u_i [N m] of every run (Fig. 6), one row per run; the y range is that of t >= settle * the
    run's length (the initial transient is cut off; its extent is in the y label)."""
    n = _joints(runs)
    fig, axes = plt.subplots(
        len(runs), n, figsize=(WIDTH, ROW * len(runs) + 0.5), sharex=True, squeeze=False, layout="constrained"
    )
    for r, (name, rec) in enumerate(runs.items()):
        t0 = settle * float(rec.t[-1])
        for i in range(n):
            ax = axes[r, i]
            ax.plot(rec.t[:-1], rec.u[:, i], color=colour_of(name), lw=0.6)
            late = rec.u[rec.t[:-1] >= t0, i]
            if len(late):
                pad = max(1e-3, 0.2 * np.ptp(late))
                ax.set_ylim(late.min() - pad, late.max() + pad)
            ax.set_ylabel(f"{name}: u{i + 1} [N m]", fontsize=8)
            ax.set_title(f"y range of t ≥ {t0:.3g} s" if r == 0 else "", fontsize=8, loc="right")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return fig


def varsigma_figure(study: list[dict], title: str = "BSMC on the paper's scenario, 1 kHz"):
    """max |xi_i| [-] (log) against the boundary layer varsigma [1/s], over the whole run and after
    t = 1 s; study rows as the audit writes them (varsigma_1_s, complete, max_abs_xi,
    max_abs_xi_after_1s). A stopped run is drawn at its recorded max |xi|, which exceeds 1 because
    the run stops at the first sample past the barrier (open markers)."""
    fig, ax = plt.subplots(figsize=(WIDTH * 0.75, 3.6), layout="constrained")
    vs = np.array([s["varsigma_1_s"] for s in study], dtype=float)
    done = np.array([bool(s["complete"]) for s in study])
    n = len(study[0]["max_abs_xi"]) if study else 0
    for i in range(n):
        c = PALETTE[i % len(PALETTE)]
        for key, ls, what in (("max_abs_xi", "-", "whole run"), ("max_abs_xi_after_1s", "--", "t ≥ 1 s")):
            y = np.array([s[key][i] for s in study], dtype=float)
            ax.plot(vs, y, ls=ls, color=c, lw=1, label=f"joint {i + 1}, {what}")
            ax.plot(vs[done], y[done], "o", color=c, ms=5)
            ax.plot(vs[~done], y[~done], "o", mfc="white", mec=c, ms=6)
    ax.plot([], [], "o", mfc="white", mec="k", label="run stopped (|ξ| ≥ 1 at a sample)")
    ax.axhline(1.0, color="k", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("ς [1/s]")
    ax.set_ylabel("max |ξ| [-]")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
    return fig
