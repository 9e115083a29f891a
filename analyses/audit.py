"""Audit of the paper (toolkit/PAPER.md §10 and findings of this project), each item with a numeric
verdict. Reads the reproduction's run records (run ``reproduce_paper.py`` first; they are made
here if missing) and runs only the variants it needs.

Writes ``results/audit/``: audit.json, audit.csv (item, claim, measured, verdict),
varsigma.png/svg (BSMC's max |xi| against the boundary layer varsigma).

    python analyses/audit.py [--reproduction DIR] [--out DIR]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from toolkit import ToolkitError
from toolkit.closed_form import eq40_gravity
from toolkit.consistency import consistency_check
from toolkit.controllers import PAPER_BSMC
from toolkit.friction import LuGre
from toolkit.io import write_csv, write_json
from toolkit.metrics import record_funnel, run_metrics
from toolkit.plotting import plt, save_figure
from toolkit.progress import Progress
from toolkit.record import load_record
from toolkit.runner import load_robot
from toolkit.runner import run as run_scenario
from toolkit.scenario import paper_scenario

VARSIGMAS = (0.3, 1.0, 3.0, 10.0, 30.0, 100.0)  # 1/s


def _records(repro: Path, duration: float):
    names = ("smc", "ftsmc", "bsmc", "bsmc_consistent", "logblf")
    if not all((repro / "runs" / f"{n}.npz").is_file() for n in names):
        import reproduce_paper

        reproduce_paper.run(repro, duration)
    return {n: load_record(repro / "runs" / f"{n}.npz") for n in names}


def _rms_late(rec) -> list[float]:
    """RMS of e [rad] over the last 80 % of the run (t >= 2 s for the paper's 10 s)."""
    late = rec.t >= 0.2 * rec.t[-1]
    return np.sqrt(np.mean((rec.q - rec.q_des)[late] ** 2, axis=0)).tolist()


def _late_xi(rec):
    """max |xi| after t = 1 s (after half the run if it is shorter than 2 s)."""
    t0 = min(1.0, 0.5 * rec.t[-1])
    xi = np.abs(rec.q - rec.q_des) / record_funnel(rec)(rec.t)[0]
    return xi[rec.t >= t0].max(axis=0)


def run(repro="results/reproduction", out="results/audit", duration=10.0) -> list[dict]:
    """duration [s]: of the variant runs (and of the reproduction, if its records are missing)."""
    repro, out = Path(repro), Path(out)
    robot = load_robot(paper_scenario("bsmc"))
    runs = _records(repro, duration)

    def variant(controller, *changes, label):
        sc = paper_scenario(controller).with_changes([f"duration={duration}", *changes])
        return run_scenario(sc, progress=Progress(label), robot=robot)

    items = []

    def item(key, claim, measured, verdict):
        items.append({"item": key, "claim": claim, "measured": measured, "verdict": verdict})

    rep = consistency_check(robot, n=2000, seed=0)
    item(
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

    G1 = float(eq40_gravity(np.zeros(2))[0])
    steady = {k: np.median(np.abs(r.u[r.t[:-1] >= 0.2 * r.t[-1]]), axis=0).tolist() for k, r in runs.items()}
    item(
        "10.2 G1(0) vs Fig. 6",
        "Fig. 6 plots inputs within about +-3 N m (SMC/FTSMC) and +-1.5 N m (BSMC)",
        {"G1_at_q0_N_m": G1, "median_abs_u_last_80pc_N_m": steady, "fig6_range_N_m": {"smc/ftsmc": 3.0, "bsmc": 1.5}},
        f"inconsistent: holding the arm at q = 0 takes G1 = {G1:.1f} N m with Table 1; the simulated BSMC "
        f"input u1 has median |u1| = {steady['bsmc'][0]:.1f} N m over the last 80 % of the run, "
        f"{steady['bsmc'][0] / 1.5:.0f}x Fig. 6's "
        "range: the plotted inputs cannot be joint torques of this model (a gear ratio, other units or other masses "
        "would explain it)",
    )

    b, bc = runs["bsmc"], runs["bsmc_consistent"]
    K = min(len(b.u), len(bc.u))
    mb, mc = run_metrics(b), run_metrics(bc)
    item(
        "7 factor 2 and (1 - xi^2)",
        "eq. 27 carries 2 rho s xi xi'/(1 - xi^2) and eq. 28 no 1/(1 - xi^2); the "
        "Lyapunov-consistent reading has factor 1 and s Phi/(rho (1 - xi^2))",
        {
            "max_abs_dq_rad": float(np.abs(b.q[:K] - bc.q[:K]).max()),
            "max_abs_du_N_m": float(np.abs(b.u[:K] - bc.u[:K]).max()),
            "max_abs_xi_printed": [m["max_abs_xi"] for m in mb],
            "max_abs_xi_consistent": [m["max_abs_xi"] for m in mc],
            "max_abs_xi_after_1s_printed": _late_xi(b).tolist(),
            "max_abs_xi_after_1s_consistent": _late_xi(bc).tolist(),
        },
        (
            "both readings keep |xi| < 1"
            if b.complete and bc.complete and max(m["max_abs_xi"] for m in mb + mc) < 1
            else "at least one reading leaves the funnel"
        )
        + f" on the paper's scenario; they differ by {np.abs(b.q[:K] - bc.q[:K]).max():.1e} rad in q and "
        f"{np.abs(b.u[:K] - bc.u[:K]).max():.1f} N m in u",
    )

    study = []
    for vs in VARSIGMAS:
        rec = variant("bsmc", f"controller.varsigma={vs}", label=f"varsigma = {vs:g}")
        m = run_metrics(rec)
        study.append(
            {
                "varsigma_1_s": vs,
                "complete": rec.complete,
                "stop_time_s": rec.meta["stop_time"],
                "max_abs_xi": [x["max_abs_xi"] for x in m],
                "max_abs_xi_after_1s": _late_xi(rec).tolist(),
                "total_variation_u_N_m": [x["total_variation_u"] for x in m],
            }
        )
    failing = [s["varsigma_1_s"] for s in study if not s["complete"]]
    holding = [s["varsigma_1_s"] for s in study if s["complete"]]
    item(
        "9 boundary layer varsigma",
        "the continuous-time proof holds for any varsigma > 0",
        {"study": study},
        f"sampled at 1 kHz, BSMC leaves the funnel for varsigma in {failing} 1/s (a thin boundary layer makes the "
        f"sigma^ term a switching law) and stays inside for {holding} 1/s; default "
        f"{float(PAPER_BSMC.varsigma[0]):g} 1/s",
    )
    fig, ax = plt.subplots(figsize=(7, 4))
    for i in range(2):
        y = [s["max_abs_xi"][i] if s["complete"] else 1.0 for s in study]
        ax.semilogx(VARSIGMAS, y, "o-", label=f"joint {i + 1} (1 = run stopped at |xi| = 1)")
        ax.semilogx(VARSIGMAS, [s["max_abs_xi_after_1s"][i] for s in study], "x--", label=f"joint {i + 1}, t >= 1 s")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xlabel("varsigma [1/s]")
    ax.set_ylabel("max |xi| over the run")
    ax.set_title("BSMC (as printed) on the paper's scenario, 1 kHz")
    ax.legend(fontsize=7)
    save_figure(fig, out / "varsigma")

    ft = variant("ftsmc", "controller.form=printed", label="ftsmc printed")
    rms_p, rms_c = _rms_late(ft), _rms_late(runs["ftsmc"])
    item(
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

    sp = variant("smc", "controller.form=printed", label="smc printed")
    msp, msc = run_metrics(sp), run_metrics(runs["smc"])
    item(
        "8 SMC eq. 37",
        "eq. 37 prints no -c e' term (BSMC's Theta analogue)",
        {
            "rms_error_last_80pc_printed_rad": _rms_late(sp),
            "rms_error_last_80pc_with_c_de_rad": _rms_late(runs["smc"]),
            "violation_fraction_printed": [m["violation_fraction"] for m in msp],
            "violation_fraction_with_c_de": [m["violation_fraction"] for m in msc],
        },
        "SMC leaves the funnel in both forms (violation fractions "
        f"{np.round([m['violation_fraction'] for m in msp], 3).tolist()} printed, "
        f"{np.round([m['violation_fraction'] for m in msc], 3).tolist()} with -c e'), as the paper reports"
        if all(m["violation_fraction"] > 0 for m in msp + msc)
        else "SMC stays inside the funnel in at least one form, unlike the paper's report",
    )

    units = 25
    item(
        "10.4 objective (2)",
        "Section 3.1: 'without parameter estimates or intelligent approximations'",
        {"adapted_parameters_per_joint": units + 1},
        f"contradicted: BSMC adapts an RBF network ({units} weights) and sigma^ per joint",
    )

    f = LuGre()
    v = np.linspace(1e-6, 10 * f.vs.max(), 20001)
    slope = np.array([np.gradient(f.steady_state_force(np.stack([v, v], 1))[:, i], v) for i in range(2)])
    item(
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

    Kb = len(runs["bsmc"].u)
    du = np.abs(np.diff(runs["bsmc"].u, axis=0))
    item(
        "sampled BSMC bursts",
        "BSMC's inputs are smooth (Fig. 6)",
        {
            "fraction_of_steps_with_du_over_5_N_m": (du > 5).mean(axis=0).tolist(),
            "times_of_bursts_s": sorted({round(float(runs["bsmc"].t[k]), 1) for k in np.nonzero((du > 5).any(1))[0]}),
            "steps": Kb,
        },
        f"{100 * (du > 5).any(1).mean():.1f} % of the steps jump by more than 5 N m, in short self-quenching bursts "
        "of sample-rate oscillation (fig6_inputs); likely cause, not isolated here: the adaptation gain "
        "s Phi / rho grows as rho narrows, so the sampled loop is close to its stability limit",
    )

    lb, mlb = runs["logblf"], run_metrics(runs["logblf"])
    mb = run_metrics(runs["bsmc"])
    item(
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

    write_json(out / "audit.json", {"items": items})
    write_csv(out / "audit.csv", ["item", "claim", "verdict"], [[i["item"], i["claim"], i["verdict"]] for i in items])
    return items


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--reproduction",
        default="results/reproduction",
        help="folder of reproduce_paper.py's outputs, run records under runs/ (default results/reproduction)",
    )
    p.add_argument("--out", default="results/audit", help="output folder (default results/audit)")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time of the variant runs [s] (default 10)")
    args = p.parse_args(argv)
    try:
        if not args.duration > 0:
            raise ToolkitError(f"--duration must be positive, got {args.duration}")
        items = run(args.reproduction, args.out, args.duration)
    except ToolkitError as exc:
        print(f"audit: error: {exc}", file=sys.stderr)
        return 2
    for i in items:
        print(f"- {i['item']}: {i['verdict']}")
    print(f"wrote {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
