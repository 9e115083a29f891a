"""The figure fits calibrated: for each plant hypothesis (audit_hypotheses.HYPOTHESES), search the
family's free parameters within declared ranges (:data:`RANGES`) for the best fit of every printed
axis of each of Figs. 3-6 (PAPER.md §11) at once.

Family of a hypothesis: the hypothesis' plant with the adaptation gains of eqs. 28-29 scaled
(Γ_f = η_f and η_σ of every RBF law multiplied by s_f, s_σ, which set the size of Ŵ and σ̂, Figs.
5b, c, and the tracking of Figs. 3-4) and the plotted input read as u / N (a gear ratio N, Fig. 6
only; for each parameter set the best N of the range is found on a log grid). A figure *fits* at a
parameter set when every curve lies inside its printed axis and the widest curve spans at least
FILL of it: badness b = max(max_c r_c, FILL / max_c r_c) <= 1 (r_c: the curve's extent over the
axis' extent on the same side, audit_hypotheses._ratio). Windows: inputs over t >= 0.2 T (2 s of
the paper's 10 s), the other quantities over the whole run (audit_hypotheses.INPUT_WINDOW).

Search: scipy's differential evolution over (log s_f, log s_σ) minimising the sum over the figures
of log max(b, 1), :data:`BUDGET` parameter sets per hypothesis (3 runs each: SMC, FTSMC, BSMC on
the batch engine's single-run path, ``toolkit.runner.run(engine="kernels")``); each figure's best
is the least b over every evaluated set. Writes ``figure_calibration_search.csv``.
"""

from __future__ import annotations

import numpy as np
from audit_common import Context, clean, fmt, item
from audit_hypotheses import FIGURES, FILL, GEAR_RANGE, HYPOTHESES, _measure, _ratio

from toolkit.io import write_csv

RANGES = {"eta_f scale": (0.01, 10.0), "eta_sigma scale": (0.01, 10.0)}  # 1: the searched box (choice, log)
BUDGET = 48  # parameter sets per hypothesis (choice: about 3 s of runs each)
LAWS = ("smc", "ftsmc", "bsmc")
_GRID = np.geomspace(*GEAR_RANGE, 401)


def _runs(ctx: Context, changes, sf: float, ss: float) -> dict:
    from toolkit.runner import run
    from toolkit.scenario import paper_scenario

    out = {}
    for law in LAWS:
        sc = paper_scenario(law).with_changes([f"duration={ctx.duration}", *changes])
        p = sc.controller
        ch = [("controller.eta_f", [float(v.value) * sf for v in p.eta_f])]
        if hasattr(p, "eta_s"):
            ch.append(("controller.eta_s", [float(v.value) * ss for v in p.eta_s]))
        out[law] = _measure(run(sc.with_changes(ch), engine="kernels"))
    return out


PANELS = {  # calibrated figure: its panels (audit_hypotheses.FIGURES); Fig. 6's three share one gear ratio
    **{f: (f,) for f in FIGURES if not f.startswith("Fig. 6")},
    "Fig. 6 (a-c)": tuple(f for f in FIGURES if f.startswith("Fig. 6")),
}


def _badness(meas: dict) -> dict:
    """{calibrated figure: (b, worst ratio, N)} at one parameter set: b = the worst over the panels of
    max(R_p / N, FILL N / R_p) (R_p: the panel's worst ratio; N = 1 unless the figure plots inputs,
    then the N of the range minimising b, shared by the panels)."""
    out = {}
    for fig, panels in PANELS.items():
        R = []
        for p in panels:
            r = [
                _ratio(meas[run][qty][j] if meas[run][qty] else (np.nan, np.nan), axis)
                for run, j, qty, axis in FIGURES[p]
            ]
            R.append(max(r))
        R = np.array(R)
        if not np.all(np.isfinite(R)) or np.any(R <= 0):
            out[fig] = (np.inf, float(np.max(R)), None)
            continue
        grid = _GRID if FIGURES[panels[0]][0][2] == "u" else np.ones(1)
        b = np.max(np.maximum(R[None, :] / grid[:, None], FILL * grid[:, None] / R[None, :]), axis=1)
        k = int(np.argmin(b))
        out[fig] = (float(b[k]), float(np.max(R) / grid[k]), float(grid[k]) if len(grid) > 1 else None)
    return out


def calibrate(ctx: Context, changes, seed: int = 0) -> list[dict]:
    """Every evaluated parameter set of one hypothesis: {"s_f", "s_sigma", "fig": {figure: (b, ratio, N)}}."""
    from scipy.optimize import differential_evolution

    evals: list = []

    def objective(x):
        if len(evals) >= BUDGET:
            return 1e9
        sf, ss = float(np.exp(x[0])), float(np.exp(x[1]))
        fig = _badness(_runs(ctx, changes, sf, ss))
        evals.append({"s_f": sf, "s_sigma": ss, "fig": fig})
        return float(sum(np.log(max(b, 1.0)) if np.isfinite(b) else 50.0 for b, _, _ in fig.values()))

    bounds = [tuple(np.log(RANGES[k])) for k in RANGES]
    differential_evolution(
        objective, bounds, popsize=4, maxiter=BUDGET // 8, seed=seed, polish=False, init="latinhypercube", tol=0.0
    )
    return evals


def item_calibration(ctx: Context) -> dict:
    rows, best, cases = [], {}, {fig: {} for fig in PANELS}
    for h, changes in HYPOTHESES.items():
        evals = calibrate(ctx, changes)
        for fig in PANELS:
            e = min(evals, key=lambda e: e["fig"][fig][0])
            b, r, N = e["fig"][fig]
            best[(fig, h)] = {"badness": b, "ratio": r, "N": N, "s_f": e["s_f"], "s_sigma": e["s_sigma"]}
            gear = f", N = {N:.3g}" if N else ""
            label = f"{h.split()[0]} (η_f x{e['s_f']:.3g}, η_σ x{e['s_sigma']:.3g}{gear}; best ratio {r:.3g})"
            cases[fig][label] = {"badness": b}
            rows.append([fig, h, len(evals), e["s_f"], e["s_sigma"], N if N else "", r, b, b <= 1.0])
    write_csv(
        ctx.out / "figure_calibration_search.csv",
        ["figure", "hypothesis", "parameter_sets", "eta_f_scale", "eta_sigma_scale", "gear_ratio_N"]
        + ["worst_ratio_at_best", "badness_at_best", "fits"],
        rows,
    )
    return item(
        "figure fits calibrated",
        "for each plant hypothesis and Figs. 3-6, some parameters of the hypothesis' family put the figure's curves "
        f"on its printed axes (inside, the widest filling at least {FILL:g} of its axis)",
        {
            "ranges": RANGES,
            "gear_range": GEAR_RANGE,
            "budget_per_hypothesis": BUDGET,
            "best": clean({f"{f} | {h}": v for (f, h), v in best.items()}),
        },
        f"search: differential evolution over the log scales of eta_f, eta_sigma in {RANGES} with the best gear "
        f"ratio N in {GEAR_RANGE} for the input figures, {BUDGET} parameter sets per hypothesis, each of 3 runs; "
        "windows: inputs over t >= 0.2 T, the rest over the whole run; best worst-ratios: "
        + "; ".join(f"{f} {h[0]} {fmt(v['ratio'], 3)}" for (f, h), v in best.items()),
        claims=[(f"calibrated-{_slug(fig)}", {"cases": c}) for fig, c in cases.items()],
        table="figure_calibration_search.csv",
    )


def _slug(fig: str) -> str:
    return "fit-" + fig.lower().replace(" ", "").replace("(", "").replace(")", "").replace(",", "")


def variants(ctx: Context) -> list:
    """This module's runs are made by the search itself (the batch engine's single-run path)."""
    return []


ITEMS = (item_calibration,)
