"""The figure fits calibrated: for each plant hypothesis (audit_hypotheses.HYPOTHESES), search the
family's free parameters within declared ranges (:data:`FREE`) for the best fit of every printed
axis of each of Figs. 3-6 (PAPER.md §11) at once.

Family of a hypothesis (:data:`FAMILY`): the hypothesis' plant and the paper's laws with

* the gravity scale s_g (plant.gravity = 9.81 s_g m/s^2, hypothesis (a) only: (b) fixes the
  plane, horizontal, g = 0; (c) cancels G(q) outside the controller, so g does not enter);
* the friction scale s_F (plant.friction.scale: every LuGre torque parameter x s_F);
* the RBF lattice n (controller.rbf.grid: n x n units per joint) and width scale s_w (the input
  scales q_scale = 0.2 s_w rad, dq_scale = 0.5 s_w rad/s, so a unit's width is 2 s_w q_scale / (n - 1)
  in q);
* the adaptation gains of eqs. 28-29 scaled (Γ_f = η_f and η_σ of every RBF law multiplied by s_f,
  s_σ, which set the size of Ŵ and σ̂, Figs. 5b, c, and the tracking of Figs. 3-4);
* the plotted input read as u / N (a gear ratio N, Fig. 6 only; for each parameter set the best N
  of the range is found on a log grid).

A figure *fits* at a parameter set when every curve lies inside its printed axis and the widest
curve spans at least FILL of it: badness b = max(max_c r_c, FILL / max_c r_c) <= 1 (r_c: the
curve's extent over the axis' extent on the same side, audit_hypotheses._ratio). Windows: inputs
over t >= 0.2 T (2 s of the paper's 10 s), the other quantities over the whole run
(audit_hypotheses.INPUT_WINDOW).

Search: scipy's differential evolution (the lattice n an integer axis, the scales on log axes; the
first population holds the nominal set and, in the default search, :data:`SEEDS`, the best set of
each figure found by ``--full``, run again here) minimising the sum over the figures of log max(b, 1),
:data:`BUDGET` parameter sets per hypothesis (``audit.py --full``: :data:`BUDGET_FULL`), 3 runs
each (SMC, FTSMC, BSMC on the batch engine's single-run path, ``toolkit.runner.run(engine=
"kernels")``); each figure's best is the least b over every evaluated set. Measured on a shared
2-core machine (one core, compiled kernels cached): 0.05-0.07 s per set (the lattice n = 3-9), so
5.8 s of CPU for the default 3 x 40 sets (the former 3 x 48 sets of two gain scales: 5.9 s) and
76 s of CPU (about 3 min of wall time there) for --full's 3 x 480. Writes
``figure_calibration_search.csv`` (each figure and hypothesis: its best set and badness) and
``figure_calibration_sets.csv`` (every evaluated set).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from audit_common import Context, clean, fmt, item, late
from audit_hypotheses import FIGURES, FILL, GEAR_RANGE, HYPOTHESES, _ratio

from toolkit.io import write_csv


@dataclass(frozen=True)
class Free:
    """One free parameter of a family: its range [unit], the axis it is searched on ("log",
    "linear" or "int"), its nominal value (the paper's or the toolkit's choice) and provenance."""

    lo: float
    hi: float
    unit: str
    axis: str
    nominal: float
    source: str


_C = "choice: "
FREE = {  # the searched box; every range a choice (the paper states none of these)
    "gravity scale": Free(
        0.5, 1.5, "1", "linear", 1.0, _C + "G(q)'s masses and lever arms +-50 % (g = 9.81 s_g m/s^2)"
    ),
    "friction scale": Free(0.25, 4.0, "1", "log", 1.0, _C + "Table 1's LuGre torques /4 to x4"),
    "RBF grid": Free(3, 9, "1", "int", 5, _C + "3 x 3 to 9 x 9 units per joint around the 5 x 5 design"),
    "RBF width scale": Free(0.25, 4.0, "1", "log", 1.0, _C + "input scales (0.2 rad, 0.5 rad/s) /4 to x4"),
    "eta_f scale": Free(0.01, 10.0, "1", "log", 1.0, _C + "Gamma_f = eta_f of eq. 28 over three decades"),
    "eta_sigma scale": Free(0.01, 10.0, "1", "log", 1.0, _C + "eta_sigma of eq. 29 over three decades"),
}
_COMMON = ("friction scale", "RBF grid", "RBF width scale", "eta_f scale", "eta_sigma scale")
FAMILY = {  # hypothesis: its free parameters (with the gear ratio N of Fig. 6, GEAR_RANGE)
    "a printed (vertical plane)": ("gravity scale", *_COMMON),
    "b horizontal plane": _COMMON,
    "c gravity compensated outside": _COMMON,
}
RANGES = {k: (f.lo, f.hi) for k, f in FREE.items()}  # 1: the searched box (FREE, with units and provenance)
BUDGET = 40  # parameter sets per hypothesis (choice: `make run` within the former 2-parameter search's time)
BUDGET_FULL = 480  # parameter sets per hypothesis with audit.py --full (choice: about 25 s of CPU each)
POPSIZE = 4  # differential evolution's population per free parameter (scipy's popsize)
LAWS = ("smc", "ftsmc", "bsmc")
G = 9.81  # m/s^2: the scenario's gravity (reading: PAPER.md)
_GRID = np.geomspace(*GEAR_RANGE, 401)
_S = ("friction scale", "RBF grid", "RBF width scale", "eta_f scale", "eta_sigma scale")
# The default search's first population holds, beside the nominal set, the best set of each figure
# found by ``audit.py --full`` (480 sets per hypothesis, seed 0; inputs of the search, re-run here:
# every verdict comes from the runs made here). Exact: a fit of Fig. 5 (c) is lost when a value is
# rounded to 6 digits (sigma^'s extent 0.86 -> 2.3 of its axis under (a)).
SEEDS = {
    "a printed (vertical plane)": [
        dict(zip(("gravity scale", *_S), v, strict=True))
        for v in (
            (
                0.5034578268860105,
                2.1234516017358045,
                6,
                0.8410449413137137,
                6.054255372068042,
                2.328009371012414,
            ),  # Fig. 3 (a, b)
            (
                0.8913901760097009,
                0.36477630067071837,
                4,
                2.26182596997881,
                0.0250045075475499,
                0.4213642516389165,
            ),  # Fig. 4 (c, d)
            (
                0.6106537508831614,
                1.9727199350866809,
                5,
                0.26010683931725725,
                0.03098484075811814,
                6.581622473627566,
            ),  # Fig. 5 (b)
            (
                0.6458479627042423,
                0.7593926940787934,
                5,
                0.5507069246655942,
                9.963191534036422,
                0.018027386476022013,
            ),  # Fig. 5 (c)
            (
                0.5054675375130423,
                2.807293725336659,
                3,
                3.3036502747646668,
                0.4937186267031569,
                0.04314053445395323,
            ),  # Fig. 6 (a-c)
        )
    ],
    "b horizontal plane": [
        dict(zip(_S, v, strict=True))
        for v in (
            (0.6998342109906788, 8, 0.9142801655541747, 0.37127680291644793, 0.053492027461577586),  # Fig. 3 (a, b)
            (0.27819000207693645, 8, 1.0, 0.015594258253869295, 1.0),  # Fig. 5 (b)
            (0.6951422014659467, 6, 0.5751155799618972, 4.816816534725449, 0.01276695440176415),  # Fig. 5 (c)
            (1.4289488497271912, 4, 0.4355712687565838, 0.45463037509759785, 1.0739726683699886),  # Fig. 6 (a-c)
        )
    ],
    "c gravity compensated outside": [
        dict(zip(_S, v, strict=True))
        for v in (
            (0.6998342109906788, 8, 0.9142801655541747, 0.37127680291644793, 0.053492027461577586),  # Fig. 3 (a, b)
            (0.27819000207693645, 8, 1.0, 0.015594258253869295, 1.0),  # Fig. 5 (b)
            (0.2667820610872805, 6, 0.8848273706908842, 0.010384445684979976, 0.04705225064747066),  # Fig. 5 (c)
            (1.4289488497271912, 4, 0.4355712687565838, 0.45463037509759785, 1.0739726683699886),  # Fig. 6 (a-c)
        )
    ],
}
_COLS = {  # CSV column of each free parameter
    "gravity scale": "gravity_scale",
    "friction scale": "friction_scale",
    "RBF grid": "rbf_grid",
    "RBF width scale": "rbf_width_scale",
    "eta_f scale": "eta_f_scale",
    "eta_sigma scale": "eta_sigma_scale",
}


def changes_of(law: str, params: dict) -> list:
    """The scenario changes of one parameter set ({free parameter: value}) for ``law`` (a parameter
    the set does not name keeps the hypothesis' value)."""
    from toolkit.scenario import paper_scenario

    p = paper_scenario(law).controller
    ch = []
    if "gravity scale" in params:
        ch.append(("plant.gravity", G * params["gravity scale"]))
    if "friction scale" in params:
        ch.append(("plant.friction.scale", params["friction scale"]))
    if "RBF grid" in params:
        ch.append(("controller.rbf.grid", int(params["RBF grid"])))
    if "RBF width scale" in params:
        w = params["RBF width scale"]
        ch += [
            ("controller.rbf.q_scale", float(p.rbf.q_scale) * w),
            ("controller.rbf.dq_scale", float(p.rbf.dq_scale) * w),
        ]
    if "eta_f scale" in params:
        ch.append(("controller.eta_f", [float(v.value) * params["eta_f scale"] for v in p.eta_f]))
    if "eta_sigma scale" in params and hasattr(p, "eta_s"):
        ch.append(("controller.eta_s", [float(v.value) * params["eta_sigma scale"] for v in p.eta_s]))
    return ch


def _runs(ctx: Context, changes, params: dict) -> dict:
    from toolkit.runner import run
    from toolkit.scenario import paper_scenario

    out = {}
    for law in LAWS:
        sc = paper_scenario(law).with_changes([f"duration={ctx.duration}", *changes])
        out[law] = _measure(run(sc.with_changes(changes_of(law, params)), engine="kernels"))
    return out


def _measure(rec) -> dict:
    """The ranges FIGURES reads of one run, per joint (audit_hypotheses._measure's, only these): q,
    q_d, e [rad], rho [rad], ||W^|| [1], sigma^ [rad/s^2] over the whole run, u over t >= 0.2 T [N m]."""
    from toolkit.metrics import record_funnel

    _, wu = late(rec)
    e = rec.q - rec.q_des
    rho = record_funnel(rec)(rec.t)[0].max(axis=0)
    u = [(float(rec.u[wu, j].min()), float(rec.u[wu, j].max())) if wu.any() else (np.nan, np.nan) for j in range(2)]
    out = {"q": list(zip(rec.q.min(axis=0).tolist(), rec.q.max(axis=0).tolist(), strict=True)),
           "q_d": list(zip(rec.q_des.min(axis=0).tolist(), rec.q_des.max(axis=0).tolist(), strict=True)),
           "e": list(zip(e.min(axis=0).tolist(), e.max(axis=0).tolist(), strict=True)),
           "rho": [(-float(r), float(r)) for r in rho], "u": u}  # fmt: skip
    for key, sig in (("W", "W_norm"), ("sigma", "sigma_hat")):
        x = rec.signals.get(sig)
        out[key] = (
            list(zip(np.nanmin(x, axis=0).tolist(), np.nanmax(x, axis=0).tolist(), strict=True))
            if x is not None
            else None
        )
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


def _to_axis(name: str, v: float) -> float:
    return float(np.log(v)) if FREE[name].axis == "log" else float(v)


def _from_axis(name: str, x: float) -> float:
    f = FREE[name]
    if f.axis == "log":
        return float(np.exp(x))
    return float(int(round(x))) if f.axis == "int" else float(x)


def calibrate(ctx: Context, changes, names, budget: int = BUDGET, seed: int = 0, seeds=()) -> list[dict]:
    """Every evaluated parameter set of one hypothesis (free parameters ``names``), in order:
    {"params": {name: value}, "fig": {figure: (b, ratio, N)}}; at most ``budget`` sets. The first
    population: the nominal set, then ``seeds`` ({name: value} each), then Latin-hypercube draws."""
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    evals: list = []
    given = [{n: float(FREE[n].nominal) for n in names}] + [{n: float(s[n]) for n in names} for s in seeds]

    def objective(x):
        if len(evals) >= budget:
            return 1e9
        params = {n: _from_axis(n, v) for n, v in zip(names, x, strict=True)}
        for s in given:  # a given set is run as given (the optimiser's scaling moves it by an ulp)
            if all(abs(_to_axis(n, s[n]) - v) <= 1e-9 * (1.0 + abs(v)) for n, v in zip(names, x, strict=True)):
                params = dict(s)
                break
        fig = _badness(_runs(ctx, changes, params))
        evals.append({"params": params, "fig": fig})
        return float(sum(np.log(max(b, 1.0)) if np.isfinite(b) else 50.0 for b, _, _ in fig.values()))

    bounds = [(_to_axis(n, FREE[n].lo), _to_axis(n, FREE[n].hi)) for n in names]
    pop = POPSIZE * len(names)
    init = qmc.LatinHypercube(d=len(names), seed=seed).random(pop)
    lo, hi = np.array(bounds).T
    init = lo + init * (hi - lo)
    first = [[_to_axis(n, s[n]) for n in names] for s in given]  # the nominal set first, then the seeds
    init[: min(len(first), pop)] = first[:pop]
    differential_evolution(
        objective, bounds, popsize=POPSIZE, maxiter=max(0, -(-budget // pop) - 1), seed=seed, polish=False, init=init,
        tol=0.0, integrality=[FREE[n].axis == "int" for n in names],
    )  # fmt: skip
    return evals


def _label(h: str, e: dict, N) -> str:
    short = {"gravity scale": "g", "friction scale": "F", "RBF grid": "n", "RBF width scale": "w",
             "eta_f scale": "η_f", "eta_sigma scale": "η_σ"}  # fmt: skip
    parts = [f"n = {int(v)}" if k == "RBF grid" else f"{short[k]} x{v:.3g}" for k, v in e["params"].items()]
    if N:
        parts.append(f"N = {N:.3g}")
    return f"{h.split()[0]} ({', '.join(parts)})"


def item_calibration(ctx: Context) -> dict:
    full = bool(getattr(ctx, "full", False))
    budget = BUDGET_FULL if full else BUDGET
    rows, sets, best, cases = [], [], {}, {fig: {} for fig in PANELS}
    names_all = list(FREE)
    for h, changes in HYPOTHESES.items():
        evals = calibrate(ctx, changes, FAMILY[h], budget, seeds=() if full else SEEDS[h])
        for i, e in enumerate(evals):
            sets.append([h, i, *[e["params"].get(n, "") for n in names_all]] + [e["fig"][f][0] for f in PANELS])
        for fig in PANELS:
            e = min(evals, key=lambda e: e["fig"][fig][0])
            b, r, N = e["fig"][fig]
            best[(fig, h)] = {"badness": b, "ratio": r, "N": N, "params": e["params"]}
            label = f"{_label(h, e, N)}; best ratio {r:.3g}"
            cases[fig][label] = {"badness": b, "ratio": r}
            p = e["params"]
            g = G * p.get("gravity scale", 1.0) if h.startswith("a") else (0.0 if h.startswith("b") else G)
            n, w = int(p["RBF grid"]), p["RBF width scale"]
            rows.append(
                [
                    fig,
                    h,
                    len(evals),
                    *[p.get(k, "") for k in names_all],
                    g,
                    2 * 0.2 * w / (n - 1),
                    2 * 0.5 * w / (n - 1),
                ]
                + [N if N else "", r, b, b <= 1.0]
            )
    write_csv(
        ctx.out / "figure_calibration_search.csv",
        ["figure", "hypothesis", "parameter_sets", *[_COLS[k] for k in names_all], "gravity_m_s2"]
        + ["rbf_width_q_rad", "rbf_width_dq_rad_s", "gear_ratio_N", "worst_ratio_at_best", "badness_at_best", "fits"],
        rows,
    )
    write_csv(
        ctx.out / "figure_calibration_sets.csv",
        ["hypothesis", "set", *[_COLS[k] for k in names_all], *[f"badness {f}" for f in PANELS]],
        sets,
    )
    family = {k: {"range": [f.lo, f.hi], "unit": f.unit, "axis": f.axis, "nominal": f.nominal, "source": f.source}
              for k, f in FREE.items()}  # fmt: skip
    return item(
        "figure fits calibrated",
        "for each plant hypothesis and Figs. 3-6, some parameters of the hypothesis' family put the figure's curves "
        f"on its printed axes (inside, the widest filling at least {FILL:g} of its axis)",
        {
            "free_parameters": family,
            "family": {h: list(v) for h, v in FAMILY.items()},
            "gear_range": GEAR_RANGE,
            "budget_per_hypothesis": budget,
            "best": clean({f"{f} | {h}": v for (f, h), v in best.items()}),
        },
        "search: differential evolution over "
        + ", ".join(f"{k} {f.lo:g}-{f.hi:g} ({f.axis})" for k, f in FREE.items())
        + f" (gravity scale under (a) only) with the best gear ratio N in {GEAR_RANGE} for the input figures, "
        f"{budget} parameter sets per hypothesis, each of 3 runs; windows: inputs over t >= 0.2 T, the rest over "
        "the whole run; best worst-ratios: "
        + "; ".join(f"{f} {h[0]} {fmt(v['ratio'], 3)}" for (f, h), v in best.items()),
        claims=[(f"calibrated-{_slug(fig)}", {"cases": c}) for fig, c in cases.items()],
        table="figure_calibration_search.csv, figure_calibration_sets.csv",
    )


def _slug(fig: str) -> str:
    return "fit-" + fig.lower().replace(" ", "").replace("(", "").replace(")", "").replace(",", "")


def variants(ctx: Context) -> list:
    """This module's runs are made by the search itself (the batch engine's single-run path)."""
    return []


ITEMS = (item_calibration,)
