"""Figures (matplotlib, Agg backend). The only toolkit module besides replay/cli that draws."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .io import atomic_write  # noqa: E402

__all__ = [
    "plt",
    "save_figure",
    "model_check_figure",
    "coupling_time_figure",
    "coupling_sweep_figure",
    "nominal_figure",
]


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
    h = m2 L1 L2 sin q2 [kg m^2]."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    floor = 1e-18
    bins = np.linspace(-18, -11, 57)
    for r in report.rows:
        if r.expect != "equal" or r.per_state is None:
            continue
        ax1.hist(
            np.log10(np.maximum(r.per_state, floor)),
            bins=bins,
            histtype="step",
            label=f"{r.quantity} vs {r.reference} [{r.unit}]",
        )
    ax1.set_xlabel("log10 of max |Pinocchio - reference| per state (SI units of each quantity)")
    ax1.set_ylabel(f"states (of {report.n_states})")
    ax1.set_title("Pinocchio against the closed form and itself")
    ax1.legend(fontsize=6, loc="upper left")
    order = np.argsort(q2)
    ax2.plot(q2[order], -h[order], label="(C_printed - C)_11 / dq2 = -h(q2)")
    ax2.plot(q2[order], h[order], label="(C_printed - C)_12 / dq1 = +h(q2)")
    ax2.axhline(0, color="k", lw=0.5)
    ax2.set_xlabel("q2 [rad]")
    ax2.set_ylabel("[kg m^2]")
    ax2.set_title("printed C of eq. 40 minus Pinocchio's (Christoffel) C")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    return fig


def coupling_time_figure(report, joint: int, name: str):
    """tau_i, R_i and R_i's four parts over time along one reference [N m]."""
    res, t = report.result, report.t
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    ax1.plot(t, res.tau[:, joint], label="tau_i (inverse dynamics)")
    ax1.plot(t, res.R[:, joint], label="R_i")
    ax1.set_ylabel("[N m]")
    ax1.legend(fontsize=8)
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
    ax2.legend(fontsize=8, ncol=5)
    fig.tight_layout()
    return fig


def coupling_sweep_figure(sweep, joint_names):
    """Per joint: peak |R_i| / peak |tau_i| (log colour) and the dominant part over (A, f)."""
    from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm

    parts = ("inertial", "mismatch", "velocity", "gravity")
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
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
            ax.plot([0.4], [0.1], "w*", ms=12, mec="k", label="paper's reference")
            ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(
        f"q_d = A sin(2π f t) on both joints, {sweep.duration:g} s at {sweep.rate:g} Hz; "
        f"split {sweep.split.kind}, q̄ = {tuple(sweep.split.nominal)} rad, {sweep.split.coriolis} C"
    )
    fig.tight_layout()
    return fig


def nominal_figure(ns, joint_names):
    """Peak |R_i| [N m] on the paper's reference against the nominal configuration q̄."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for i, name in enumerate(joint_names):
        ax = axes[i]
        m = ax.pcolormesh(ns["grid2"], ns["grid1"], ns["peak_R"][..., i], shading="nearest")
        fig.colorbar(m, ax=ax, label="peak |R_i| [N m]")
        ax.plot([0], [0], "w*", ms=12, mec="k")
        ax.set_xlabel("q̄2 [rad]")
        ax.set_ylabel("q̄1 [rad]")
        ax.set_title(f"{name}: coupling vs nominal configuration (frozen split)")
    fig.tight_layout()
    return fig


COLORS = {"smc": "tab:blue", "ftsmc": "tab:green", "bsmc": "tab:red", "bsmc_consistent": "tab:purple"}


def tracking_figure(runs: dict, title: str):
    """q_i and q_di [rad] over t [s] for each run (Figs. 3-4)."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    first = next(iter(runs.values()))
    for i, ax in enumerate(axes):
        ax.plot(first.t, first.q_des[:, i], "k--", lw=1, label="q_d")
        for name, rec in runs.items():
            ax.plot(rec.t, rec.q[:, i], color=COLORS.get(name), lw=1, label=name.upper())
        ax.set_ylabel(f"q{i + 1} [rad]")
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(title)
    fig.tight_layout()
    return fig


def error_funnel_figure(runs: dict, funnel):
    """e_i [rad] of every run against +-rho_i (Fig. 5a); a zoomed lower row for t >= 1 s."""
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex="col")
    first = next(iter(runs.values()))
    rho = funnel(first.t)[0]
    for i in range(2):
        for row, ylim in ((0, None), (1, 3 * funnel.arrays()[1][i])):
            ax = axes[row, i]
            ax.fill_between(first.t, -rho[:, i], rho[:, i], color="0.85", label="|e| < rho")
            for name, rec in runs.items():
                ax.plot(rec.t, rec.q[:, i] - rec.q_des[:, i], color=COLORS.get(name), lw=0.8, label=name.upper())
            if ylim:
                ax.set_ylim(-ylim, ylim)
                ax.set_xlim(1.0, first.t[-1])
            ax.set_ylabel(f"e{i + 1} [rad]")
        axes[0, i].legend(fontsize=7)
        axes[1, i].set_xlabel("t [s]")
        axes[0, i].set_title(f"joint {i + 1}: tracking error and funnel (eq. 41)")
    fig.tight_layout()
    return fig


def xi_figure(runs: dict, funnel):
    """|xi_i| = |e_i| / rho_i [-] (log scale) with the barrier |xi| = 1."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    for i, ax in enumerate(axes):
        for name, rec in runs.items():
            xi = np.abs(rec.q[:, i] - rec.q_des[:, i]) / funnel(rec.t)[0][:, i]
            ax.semilogy(rec.t, np.maximum(xi, 1e-6), color=COLORS.get(name), lw=0.8, label=name.upper())
        ax.axhline(1.0, color="k", lw=1, label="|xi| = 1")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"|xi{i + 1}|")
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def adaptation_figure(runs: dict):
    """||W^_i|| and sigma^_i over t (Fig. 5b, c)."""
    fig, axes = plt.subplots(2, 2, figsize=(12, 6), sharex=True)
    for name, rec in runs.items():
        t = rec.t[: len(rec.signals["W_norm"])]
        for i in range(2):
            axes[0, i].plot(t, rec.signals["W_norm"][:, i], color=COLORS.get(name), lw=1, label=name.upper())
            if name != "ftsmc":
                axes[1, i].plot(t, rec.signals["sigma_hat"][:, i], color=COLORS.get(name), lw=1, label=name.upper())
    for i in range(2):
        axes[0, i].set_ylabel(f"||W^_{i + 1}|| [-]")
        axes[1, i].set_ylabel(f"sigma^_{i + 1}")
        axes[1, i].set_xlabel("t [s]")
        axes[0, i].legend(fontsize=7)
        axes[1, i].legend(fontsize=7)
    fig.tight_layout()
    return fig


def input_figure(runs: dict):
    """u_i [N m] of every run (Fig. 6), full range and around the steady level."""
    fig, axes = plt.subplots(len(runs), 2, figsize=(12, 2.6 * len(runs)), sharex=True, squeeze=False)
    for r, (name, rec) in enumerate(runs.items()):
        for i in range(2):
            ax = axes[r, i]
            ax.plot(rec.t[:-1], rec.u[:, i], color=COLORS.get(name), lw=0.6)
            late = rec.u[len(rec.u) // 5 :, i]
            if len(late):
                pad = max(1e-3, 0.2 * np.ptp(late))
                ax.set_ylim(late.min() - pad, late.max() + pad)
            ax.set_ylabel(f"{name.upper()} u{i + 1} [N m]", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s] (y range: t >= 2 s)")
    fig.tight_layout()
    return fig
