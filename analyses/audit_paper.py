"""Items of the audit on the paper itself (PAPER.md §10 and earlier findings): the printed C,
G1(0) against Fig. 6, the two BSMC readings, the printed FTSMC and SMC forms, objective (2),
LuGre stick-slip, BSMC's sampled bursts, the log-type BLF of Remark 1. Each item is a function
of the audit context returning its verdict (analyses/audit.py)."""

from __future__ import annotations

import numpy as np
from audit_common import Context, item, late_xi

from toolkit.closed_form import eq40_gravity
from toolkit.consistency import consistency_check
from toolkit.friction import LuGre
from toolkit.metrics import run_metrics


def _rms_late(rec) -> list[float]:
    """RMS of e [rad] over the last 80 % of the run (t >= 2 s for the paper's 10 s)."""
    late = rec.t >= 0.2 * rec.t[-1]
    return np.sqrt(np.mean((rec.q - rec.q_des)[late] ** 2, axis=0)).tolist()


def item_printed_C(ctx: Context) -> dict:
    rep = consistency_check(ctx.robot, n=2000, seed=0)
    return item(
        "10.1 printed C",
        "the paper assumes M' - 2C skew-symmetric for its printed C (eq. 40)",
        {
            "skew_residual_printed_kg_m2_s": rep.skew["printed"],
            "skew_residual_pinocchio_kg_m2_s": rep.skew["pinocchio"],
            "C_dq_difference_N_m": rep.row("C dq (RNEA)", "printed C dq, eq. 40").max_abs,
        },
        f"max |C q' (printed) - C q' (RNEA)| = {rep.row('C dq (RNEA)', 'printed C dq, eq. 40').max_abs:.1e} N m",
        claims=[("printed-c-skew", {"skew": rep.skew["printed"], "skew_pinocchio": rep.skew["pinocchio"]})],
    )


FIG6_HALF_RANGE = {"smc": 3.0, "ftsmc": 3.0, "bsmc": 1.5}  # N m: Fig. 6's axes, about +-3 and +-1.5 (PAPER.md §11)


def item_gravity_vs_fig6(ctx: Context) -> dict:
    G1 = float(eq40_gravity(np.zeros(2))[0])
    steady = {k: np.median(np.abs(r.u[r.t[:-1] >= 0.2 * r.t[-1]]), axis=0).tolist() for k, r in ctx.runs.items()}
    return item(
        "10.2 G1(0) vs Fig. 6",
        "Fig. 6 plots inputs within about +-3 N m (SMC/FTSMC) and +-1.5 N m (BSMC)",
        {"G1_at_q0_N_m": G1, "median_abs_u_last_80pc_N_m": steady, "fig6_range_N_m": FIG6_HALF_RANGE},
        f"G1(q = 0) = {G1:.1f} N m with Table 1; median |u1| over the last 80 % of the run: "
        + ", ".join(f"{r} {steady[r][0]:.1f} N m" for r in FIG6_HALF_RANGE)
        + "; the plant hypotheses item and the motor-side item decide what the axes could be",
        claims=[
            (
                "fig6-joint-torques",
                {"ratio": max(max(steady[r]) / lim for r, lim in FIG6_HALF_RANGE.items()), "G1": G1},
            )
        ],
    )


def _xi_or_stop(rec, m) -> list:
    """max |xi| per joint [1]; a run stopped at the barrier counts as at least 1 on every joint."""
    return [x["max_abs_xi"] if rec.complete else max(1.0, x["max_abs_xi"] or 1.0) for x in m]


def item_bsmc_readings(ctx: Context) -> dict:
    b, bc = ctx.runs["bsmc"], ctx.runs["bsmc_consistent"]
    K = min(len(b.u), len(bc.u))
    mb, mc = run_metrics(b), run_metrics(bc)
    return item(
        "7 factor 2 and (1 - xi^2)",
        "eq. 27 carries 2 rho s xi xi'/(1 - xi^2) and eq. 28 no 1/(1 - xi^2); the "
        "Lyapunov-consistent reading has factor 1 and s Phi/(rho (1 - xi^2))",
        {
            "max_abs_dq_rad": float(np.abs(b.q[:K] - bc.q[:K]).max()),
            "max_abs_du_N_m": float(np.abs(b.u[:K] - bc.u[:K]).max()),
            "max_abs_xi_printed": [m["max_abs_xi"] for m in mb],
            "max_abs_xi_consistent": [m["max_abs_xi"] for m in mc],
            "max_abs_xi_after_1s_printed": late_xi(b).tolist(),
            "max_abs_xi_after_1s_consistent": late_xi(bc).tolist(),
        },
        f"the readings differ by {np.abs(b.q[:K] - bc.q[:K]).max():.1e} rad in q and "
        f"{np.abs(b.u[:K] - bc.u[:K]).max():.1f} N m in u",
        claims=[
            (
                "bsmc-readings",
                {
                    "cases": {
                        "printed": {"max_abs_xi": _xi_or_stop(b, mb)},
                        "consistent": {"max_abs_xi": _xi_or_stop(bc, mc)},
                    }
                },
            )
        ],
    )


def item_ftsmc_signs(ctx: Context) -> dict:
    ft = ctx.variant("ftsmc", "controller.form=printed", label="ftsmc printed").rec
    rms_p, rms_c = _rms_late(ft), _rms_late(ctx.runs["ftsmc"])
    return item(
        "8 FTSMC signs",
        "eq. 39 as printed: u = W^T Phi - M_n [q_d'' + ...] (feedforward -M_n q_d'', +W^T Phi)",
        {
            "complete_printed": ft.complete,
            "stop_reason_printed": ft.meta["stop_reason"],
            "rms_error_last_80pc_printed_rad": rms_p,
            "rms_error_last_80pc_consistent_rad": rms_c,
        },
        f"stop reason of the printed form: {ft.meta['stop_reason'] or 'none'}",
        claims=[("ftsmc-printed-signs", {"complete": ft.complete, "printed": rms_p, "consistent": rms_c})],
    )


def item_smc_printed(ctx: Context) -> dict:
    sp = ctx.variant("smc", "controller.form=printed", label="smc printed").rec
    msp, msc = run_metrics(sp), run_metrics(ctx.runs["smc"])
    return item(
        "8 SMC eq. 35",
        "eq. 35 prints no -c e' term (BSMC's Theta analogue)",
        {
            "rms_error_last_80pc_printed_rad": _rms_late(sp),
            "rms_error_last_80pc_with_c_de_rad": _rms_late(ctx.runs["smc"]),
            "violation_fraction_printed": [m["violation_fraction"] for m in msp],
            "violation_fraction_with_c_de": [m["violation_fraction"] for m in msc],
        },
        claims=[
            (
                "smc-leaves",
                {
                    "cases": {
                        "printed": {"violation_fraction": [m["violation_fraction"] for m in msp]},
                        "with -c e'": {"violation_fraction": [m["violation_fraction"] for m in msc]},
                    }
                },
            )
        ],
    )


def item_objective_2(ctx: Context) -> dict:
    """The adapted parameters per joint follow the network design of BSMC's record (grid^2 units)."""
    grid = int(ctx.runs["bsmc"].meta["scenario"]["controller"]["rbf"]["grid"]["value"])
    units = grid * grid
    return item(
        "10.4 objective (2)",
        "Section 3.1: 'without parameter estimates or intelligent approximations'",
        {"adapted_parameters_per_joint": units + 1, "rbf_grid": grid, "rbf_units": units},
        f"BSMC adapts {units} RBF weights ({grid} x {grid} lattice) and sigma^ per joint",
        claims=[("objective-2", {"adapted": units + 1})],
    )


def item_lugre_stick_slip(ctx: Context) -> dict:
    f = LuGre()
    v = np.linspace(1e-6, 10 * f.vs.max(), 20001)
    slope = np.array([np.gradient(f.steady_state_force(np.stack([v, v], 1))[:, i], v) for i in range(2)])
    return item(
        "LuGre stick-slip",
        "question (not the paper's claim): can LuGre with Table 1 produce stick-slip from a steady drag?",
        {
            "min_slope_of_g_plus_sigma2_v_N_m_s_rad": slope.min(axis=1).tolist(),
            "max_stribeck_drop_slope_N_m_s_rad": ((f.Fs - f.Fc) * np.sqrt(2 / np.e) / f.vs).tolist(),
            "sigma2_N_m_s_rad": f.s2.tolist(),
        },
        f"Stribeck drop slope {np.round((f.Fs - f.Fc) * np.sqrt(2 / np.e) / f.vs, 2).tolist()} N m s/rad against "
        f"sigma2 {f.s2.tolist()} N m s/rad",
        claims=[("lugre-stick-slip", {"slope": slope.min(axis=1).tolist()})],
    )


SETTLED = 0.5
"""choice: [s] after which a jump of u is a burst, not the start's transient (rho(t) has shrunk by 86 %)."""
JUMPS = (5.0, 1.0)  # N m: the jump thresholds of the smoothness claim (choice; 1 N m is toolkit.metrics')
WINDOWS = (SETTLED, 0.0)  # s: the windows t >= t0 over which steps are counted


def _bursts(rec, jump: float, t0: float) -> dict:
    """Steps of u with |du| > jump [N m] on any joint, counted over t >= t0 [s]: {"k", "n"}."""
    du = np.abs(np.diff(rec.u, axis=0))
    big = (du > jump).any(1)
    win = rec.t[1 : len(rec.u)] >= t0
    return {"k": int(big[win].sum()), "n": int(win.sum())}


def item_bsmc_bursts(ctx: Context) -> dict:
    """Steps where BSMC's u jumps, per threshold, window and plant hypothesis (and at varsigma = 10)."""
    from audit_hypotheses import HYPOTHESES

    cases, times = {}, {}
    for h, changes in HYPOTHESES.items():
        rec = ctx.runs["bsmc"] if not changes else ctx.variant("bsmc", *changes, label=f"{h[0]}: bsmc").rec
        for jump in JUMPS:
            for t0 in WINDOWS:
                cases[f"({h[0]}), |du| > {jump:g} N m, t >= {t0:g} s"] = {"steps": _bursts(rec, jump, t0)}
        big = (np.abs(np.diff(rec.u, axis=0)) > JUMPS[0]).any(1)
        times[h] = sorted({round(float(rec.t[k]), 1) for k in np.nonzero(big)[0]})[:12]
    old = ctx.variant("bsmc", "controller.varsigma=10.0", label="varsigma = 10").rec
    vs = ctx.runs["bsmc"].meta["controller"]["parameters"]["varsigma"]["value"][0]
    return item(
        "sampled BSMC bursts",
        "BSMC's inputs are smooth (Fig. 6)",
        {"cases": cases, "times_of_bursts_over_5_N_m_s": times, "varsigma_1_s": vs},
        f"default varsigma = {vs:g} 1/s; at varsigma = 10 1/s, steps with |du| > 5 N m after {SETTLED:g} s: "
        f"{_bursts(old, JUMPS[0], SETTLED)}; burst times (|du| > 5 N m) per hypothesis: {times} s; the chattering "
        "item compares the three measures with FTSMC",
        claims=[("bsmc-smooth", {"cases": cases})],
    )


def item_log_blf(ctx: Context) -> dict:
    lb, mlb = ctx.runs["logblf"], run_metrics(ctx.runs["logblf"])
    mb = run_metrics(ctx.runs["bsmc"])
    return item(
        "Remark 1 log-type BLF",
        "Remark 1: the paper's BLF (eq. 24) is contrasted with the log-type BLF of eq. 25 (its ref. [13], [16])",
        {
            "complete_logblf": lb.complete,
            "max_abs_xi_logblf": [m["max_abs_xi"] for m in mlb],
            "max_abs_xi_bsmc": [m["max_abs_xi"] for m in mb],
            "rms_error_logblf_rad": [m["rms_error"] for m in mlb],
            "rms_error_bsmc_rad": [m["rms_error"] for m in mb],
            "max_abs_u_logblf_N_m": [m["max_abs_u"] for m in mlb],
            "max_abs_u_bsmc_N_m": [m["max_abs_u"] for m in mb],
            "rms_window_s": mb[0]["rms_window"],
        },
        f"RMS error log-BLF {np.round([m['rms_error'] for m in mlb], 6).tolist()} rad against BSMC "
        f"{np.round([m['rms_error'] for m in mb], 6).tolist()} rad, peak |u| "
        f"{np.round([m['max_abs_u'] for m in mlb], 1).tolist()} against "
        f"{np.round([m['max_abs_u'] for m in mb], 1).tolist()} N m",
        claims=[("logblf-funnel", {"complete": lb.complete, "max_abs_xi": _xi_or_stop(lb, mlb)})],
    )


def variants(ctx: Context) -> list:
    """The runs this module's items make: (law, changes)."""
    from audit_hypotheses import HYPOTHESES

    return (
        [("ftsmc", ("controller.form=printed",)), ("smc", ("controller.form=printed",))]
        + [("bsmc", ("controller.varsigma=10.0",))]
        + [("bsmc", ch) for ch in HYPOTHESES.values() if ch]
    )


ITEMS = (
    item_printed_C,
    item_gravity_vs_fig6,
    item_bsmc_readings,
    item_ftsmc_signs,
    item_smc_printed,
    item_objective_2,
    item_lugre_stick_slip,
    item_bsmc_bursts,
    item_log_blf,
)
