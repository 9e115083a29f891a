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
        (
            "confirmed: the printed C gives the right C q' but M' - 2C is not skew"
            if rep.skew["printed"] > 1e-6
            else "not confirmed: the printed C is skew-consistent"
        )
        + f" (residual {rep.skew['printed']:.2f} vs {rep.skew['pinocchio']:.1e} kg m^2/s for the Christoffel C)",
    )


def item_gravity_vs_fig6(ctx: Context) -> dict:
    G1 = float(eq40_gravity(np.zeros(2))[0])
    steady = {k: np.median(np.abs(r.u[r.t[:-1] >= 0.2 * r.t[-1]]), axis=0).tolist() for k, r in ctx.runs.items()}
    return item(
        "10.2 G1(0) vs Fig. 6",
        "Fig. 6 plots inputs within about +-3 N m (SMC/FTSMC) and +-1.5 N m (BSMC)",
        {"G1_at_q0_N_m": G1, "median_abs_u_last_80pc_N_m": steady, "fig6_range_N_m": {"smc/ftsmc": 3.0, "bsmc": 1.5}},
        f"inconsistent: holding the arm at q = 0 takes G1 = {G1:.1f} N m with Table 1; the simulated BSMC "
        f"input u1 has median |u1| = {steady['bsmc'][0]:.1f} N m over the last 80 % of the run, "
        f"{steady['bsmc'][0] / 1.5:.0f}x Fig. 6's "
        "range: the plotted inputs cannot be joint torques of this model (a gear ratio, other units or other masses "
        "would explain it)",
    )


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
        (
            "both readings keep |xi| < 1"
            if b.complete and bc.complete and max(m["max_abs_xi"] for m in mb + mc) < 1
            else "at least one reading leaves the funnel"
        )
        + f" on the paper's scenario; they differ by {np.abs(b.q[:K] - bc.q[:K]).max():.1e} rad in q and "
        f"{np.abs(b.u[:K] - bc.u[:K]).max():.1f} N m in u",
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
        f"printed signs: RMS error over the last 80 % of the run {np.round(rms_p, 4).tolist()} rad against "
        f"{np.round(rms_c, 4).tolist()} rad for the sign-consistent form (the feedback terms have the same sign "
        "in both; the printed feedforward and RBF terms have the wrong one)",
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
        "SMC leaves the funnel in both forms (violation fractions "
        f"{np.round([m['violation_fraction'] for m in msp], 3).tolist()} printed, "
        f"{np.round([m['violation_fraction'] for m in msc], 3).tolist()} with -c e'), as the paper reports"
        if all(m["violation_fraction"] > 0 for m in msp + msc)
        else "SMC stays inside the funnel in at least one form, unlike the paper's report",
    )


def item_objective_2(ctx: Context) -> dict:
    units = 25
    return item(
        "10.4 objective (2)",
        "Section 3.1: 'without parameter estimates or intelligent approximations'",
        {"adapted_parameters_per_joint": units + 1},
        f"contradicted: BSMC adapts an RBF network ({units} weights) and sigma^ per joint",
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
        (
            f"no: the steady-state friction g(v) + sigma2 v is increasing (min slope {slope.min():.2f} N m s/rad; "
            "sigma2 outweighs the Stribeck drop), so a steady drag slides (tests/test_simulate.py; sigma2 = 0 "
            "restores stick-slip)"
            if slope.min() > 0
            else f"yes: the steady-state friction has a negative slope ({slope.min():.2f} N m s/rad) at low rates"
        ),
    )


SETTLED = 0.5
"""choice: [s] after which a jump of u is a burst, not the start's transient (rho(t) has shrunk by 86 %)."""


def item_bsmc_bursts(ctx: Context) -> dict:
    """Steps where BSMC's u jumps by more than 5 N m, at the default varsigma and at the earlier 10 1/s."""

    def bursts(rec):
        du = np.abs(np.diff(rec.u, axis=0))
        big = (du > 5).any(1)
        settled = rec.t[1 : len(rec.u)] >= SETTLED  # the steps after the start's transient
        return {
            "fraction_of_steps_any_joint_after_transient": float(big[settled].mean()) if settled.any() else 0.0,
            "varsigma_1_s": rec.meta["controller"]["parameters"]["varsigma"]["value"],
            "fraction_of_steps_with_du_over_5_N_m": (du > 5).mean(axis=0).tolist(),
            "fraction_of_steps_any_joint": float(big.mean()),
            "times_of_bursts_s": sorted({round(float(rec.t[k]), 1) for k in np.nonzero(big)[0]}),
        }

    now = bursts(ctx.runs["bsmc"])
    old = bursts(ctx.variant("bsmc", "controller.varsigma=10.0", label="varsigma = 10").rec)
    vs = now["varsigma_1_s"][0]

    def say(b):
        f = 100 * b["fraction_of_steps_any_joint"]
        return f"{f:.2f} % of the steps jump by more than 5 N m" + (
            f" (bursts at t = {b['times_of_bursts_s'][:6]} s)" if f > 0 else ""
        )

    return item(
        "sampled BSMC bursts",
        "BSMC's inputs are smooth (Fig. 6)",
        {"default": now, "varsigma_10": old},
        f"at the default varsigma = {vs:g} 1/s {say(now)}; at varsigma = 10 1/s {say(old)}: short self-quenching "
        "bursts of sample-rate oscillation where the sigma^ term's linear-region gain sigma^/(rho varsigma) times "
        "the period is large (a thin boundary layer at 1 kHz); the chattering item has the three measures",
        status="holds" if now["fraction_of_steps_any_joint_after_transient"] == 0.0 else "does not hold",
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
        (
            "both barriers keep |xi| < 1 on the paper's scenario"
            if lb.complete and max(m["max_abs_xi"] for m in mlb + mb) < 1
            else "at least one barrier controller leaves the funnel"
        )
        + f"; RMS error log-BLF {np.round([m['rms_error'] for m in mlb], 6).tolist()} rad against BSMC "
        f"{np.round([m['rms_error'] for m in mb], 6).tolist()} rad, peak |u| "
        f"{np.round([m['max_abs_u'] for m in mlb], 1).tolist()} against "
        f"{np.round([m['max_abs_u'] for m in mb], 1).tolist()} N m",
    )


def variants(ctx: Context) -> list:
    """The runs this module's items make: (law, changes)."""
    return [("ftsmc", ("controller.form=printed",)), ("smc", ("controller.form=printed",))] + [
        ("bsmc", ("controller.varsigma=10.0",))
    ]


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
