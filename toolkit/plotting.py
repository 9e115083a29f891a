"""Figures (matplotlib, Agg backend). The only toolkit module besides replay/cli that draws."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .io import atomic_write  # noqa: E402

__all__ = ["plt", "save_figure", "model_check_figure"]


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
