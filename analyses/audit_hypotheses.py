"""Plant hypotheses against the paper's Figs. 3-6, and the FTSMC droop.

Hypotheses (each run with every law: smc, ftsmc, bsmc in both readings, logblf):

* (a) ``printed``: eq. 40 as printed, the arm in a vertical plane (the default scenario);
* (b) ``horizontal``: the same arm in a horizontal plane (``plant.gravity=0``);
* (c) ``compensated``: gravity compensated outside the controller, the recorded (plotted) input
  is u - G(q) (``plant.gravity_compensation=true``);
* (d) ``motor side``: Fig. 2's DC motor drive behind a gear; the paper states no ratio, motor
  constant or amplifier gain, so it is evaluated as the pure scale u / N that it would be, on
  the runs of (a), not simulated.

Each figure's printed axis (PAPER.md §11) is compared with the measured range; a hypothesis
*fits* a figure when every measured range of the figure lies inside the printed axis (ratio
<= 1, the ratio being the measured extent over the axis' extent on the same side). Input ranges
are measured over t >= INPUT_WINDOW T = 2 s (after the initial transient; with the first 2 s
Fig. 6's inputs peak at 68-73 N m, 24x the axis), the others over the whole run.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from audit_common import LAWS, Context, clean, fmt, item, late

from toolkit.io import write_csv, write_json

INPUT_WINDOW = 0.2  # 1: Fig. 6's inputs are read over t >= 0.2 T (2 s of the paper's 10 s; a reading, stated)
HYPOTHESES = {
    "a printed (vertical plane)": (),
    "b horizontal plane": ("plant.gravity=0",),
    "c gravity compensated outside": ("plant.gravity_compensation=true",),
}

# Figure: [(run, joint, quantity, (lo, hi))]: every curve the figure draws (q_d and +-rho too); quantities of _measure
FIGURES = {
    "Fig. 3 (a, b)": [(r, j, "q", (-0.15, 0.15)) for r in ("smc", "ftsmc") for j in (0, 1)]
    + [("smc", j, "q_d", (-0.15, 0.15)) for j in (0, 1)],
    "Fig. 4 (c, d)": [(r, j, "e", (-0.25, 0.25)) for r in ("smc", "ftsmc", "bsmc") for j in (0, 1)]
    + [("bsmc", j, "rho", (-0.25, 0.25)) for j in (0, 1)],
    "Fig. 5 (b)": [("bsmc", j, "W", (0.0, 2.0)) for j in (0, 1)],
    "Fig. 5 (c)": [("bsmc", j, "sigma", (0.0, 1.0)) for j in (0, 1)],
    "Fig. 6 (a)": [(r, 0, "u", (-2.0, 3.0)) for r in ("smc", "ftsmc")],
    "Fig. 6 (b)": [(r, 1, "u", (-3.0, 2.0)) for r in ("smc", "ftsmc")],
    "Fig. 6 (c)": [("bsmc", j, "u", (-1.5, 1.5)) for j in (0, 1)],
}


def hypothesis_runs(ctx: Context) -> dict:
    """{hypothesis: {run name: record}}; (a) is the reproduction's records."""
    out = {}
    for h, changes in HYPOTHESES.items():
        if not changes:
            out[h] = dict(ctx.runs)
            continue
        out[h] = {
            name: ctx.variant(law, *var, *changes, label=f"{h[0]}: {name}").rec for name, (law, var) in LAWS.items()
        }
    return out


def _measure(rec) -> dict:
    """Ranges of one run, per joint: q, e (whole run) [rad], u over t >= 2 s [N m], ||W^||, sigma^
    (whole run), RMS and mean of e over t >= 2 s [rad]."""
    w, wu = late(rec)
    e = rec.q - rec.q_des
    out = {
        "q": [(float(rec.q[:, j].min()), float(rec.q[:, j].max())) for j in range(2)],
        "e": [(float(e[:, j].min()), float(e[:, j].max())) for j in range(2)],
        "u": [
            (float(rec.u[wu, j].min()), float(rec.u[wu, j].max())) if wu.any() else (np.nan, np.nan) for j in range(2)
        ],
        "u_whole": [(float(rec.u[:, j].min()), float(rec.u[:, j].max())) for j in range(2)],
        "q_d": [(float(rec.q_des[:, j].min()), float(rec.q_des[:, j].max())) for j in range(2)],
        "rho": [(-float(r), float(r)) for r in _rho(rec).max(axis=0)],
        "rms_e": np.sqrt(np.mean(e[w] ** 2, axis=0)).tolist(),
        "mean_e": e[w].mean(axis=0).tolist(),
        "complete": rec.complete,
    }
    for key, sig in (("W", "W_norm"), ("sigma", "sigma_hat")):
        x = rec.signals.get(sig)
        out[key] = [(float(np.nanmin(x[:, j])), float(np.nanmax(x[:, j]))) for j in range(2)] if x is not None else None
    return out


def _ratio(rng, axis) -> float:
    """Measured extent over the printed axis' extent on the same side (<= 1: inside)."""
    mn, mx = rng
    lo, hi = axis
    r = []
    if mx > 0:
        r.append(mx / hi if hi > 0 else np.inf)
    if mn < 0:
        r.append(mn / lo if lo < 0 else np.inf)
    return max(r, default=0.0)


def item_plant_hypotheses(ctx: Context) -> dict:
    """One table (results/audit/plant_hypotheses.csv): every hypothesis, law and joint, measured
    ranges against the printed axes; which hypothesis fits each figure, and Fig. 3's claim."""
    runs = hypothesis_runs(ctx)
    meas = {h: {n: _measure(r) for n, r in rr.items()} for h, rr in runs.items()}
    rows = []
    for h, mm in meas.items():
        for n, m in mm.items():
            for j in range(2):
                rows.append(
                    [
                        h,
                        n,
                        j + 1,
                        m["complete"],
                        *m["q"][j],
                        *m["e"][j],
                        m["rms_e"][j],
                        m["mean_e"][j],
                        *m["u"][j],
                        *m["u_whole"][j],
                        *(m["W"][j] if m["W"] else ("", "")),
                        *(m["sigma"][j] if m["sigma"] else ("", "")),
                    ]
                )
    header = [
        "hypothesis",
        "run",
        "joint",
        "complete",
        "q_min_rad",
        "q_max_rad",
        "e_min_rad",
        "e_max_rad",
        "rms_e_2_10s_rad",
        "mean_e_2_10s_rad",
        "u_min_2_10s_N_m",
        "u_max_2_10s_N_m",
        "u_min_whole_N_m",
        "u_max_whole_N_m",
        "W_norm_min",
        "W_norm_max",
        "sigma_hat_min_rad_s2",
        "sigma_hat_max_rad_s2",
    ]
    write_csv(ctx.out / "plant_hypotheses.csv", header, [["" if v is None else v for v in r] for r in rows])

    fits, fig_rows = {}, []
    for fig, checks in FIGURES.items():
        per_h = {}
        for h, mm in meas.items():
            ratios = []
            for run, j, qty, axis in checks:
                rng = mm[run][qty][j] if mm[run][qty] else (np.nan, np.nan)
                ratios.append(_ratio(rng, axis))
                fig_rows.append([fig, h, run, j + 1, qty, *axis, *rng, ratios[-1]])
            per_h[h] = max(ratios)
        inside = [h for h, r in per_h.items() if r <= 1.0]
        best = min(per_h, key=per_h.get)
        fits[fig] = {"worst_ratio_per_hypothesis": per_h, "fitting": inside, "closest": best}
    write_csv(
        ctx.out / "figure_fits.csv",
        [
            "figure",
            "hypothesis",
            "run",
            "joint",
            "quantity",
            "axis_lo",
            "axis_hi",
            "measured_min",
            "measured_max",
            "ratio",
        ],
        fig_rows,
    )
    hs = list(meas)
    write_csv(
        ctx.out / "figure_fit_summary.csv",
        ["figure", *[f"worst_ratio_{h.split()[0]}" for h in hs], "fitting_hypotheses", "closest_hypothesis"],
        [
            [fig, *[f["worst_ratio_per_hypothesis"][h] for h in hs], "; ".join(f["fitting"]) or "none", f["closest"]]
            for fig, f in fits.items()
        ],
    )
    claim3 = {h: [mm["ftsmc"]["rms_e"][j] < mm["smc"]["rms_e"][j] for j in range(2)] for h, mm in meas.items()}
    rms3 = {h: {"smc": mm["smc"]["rms_e"], "ftsmc": mm["ftsmc"]["rms_e"]} for h, mm in meas.items()}
    funnel_claim = {
        h: {
            "bsmc_inside": bool(runs[h]["bsmc"].complete),
            "smc_leaves": bool(np.any(np.abs(runs[h]["smc"].q - runs[h]["smc"].q_des) >= _rho(runs[h]["smc"]))),
            "ftsmc_leaves": bool(np.any(np.abs(runs[h]["ftsmc"].q - runs[h]["ftsmc"].q_des) >= _rho(runs[h]["ftsmc"]))),
        }
        for h in runs
    }
    cal = calibrate_fig6(fits)
    write_csv(
        ctx.out / "figure_calibration.csv",
        ["figure", "hypothesis", "parameter", "range", "best_value", "worst_ratio_at_best", "fill_at_best"]
        + [f"ratio_{f.split()[-1].strip('()')}" for f in FIG6],
        [
            ["Fig. 6 (a-c) at once", h, "gear ratio N (u / N)", f"{GEAR_RANGE[0]:g}-{GEAR_RANGE[1]:g}", c["N"]]
            + [c["worst"], c["fill"], *c["ratios"]]
            for h, c in cal.items()
        ],
    )
    write_json(
        ctx.out / "plant_hypotheses.json",
        clean({"figures": fits, "fig6_calibration": cal, "fig3_ftsmc_better": claim3, "rms_e_2_10s_rad": rms3}),
    )
    rec = runs[next(iter(runs))]["bsmc"]
    s2 = np.array(rec.meta["scenario"]["plant"]["friction"]["sigma2"]["value"], dtype=float)
    floor = s2 * np.abs(rec.dq_des).max(axis=0)  # viscous torque at the reference's peak rate [N m]
    note = (
        f"windows: inputs over t >= {INPUT_WINDOW * float(rec.t[-1]):g} s, "
        "the other quantities over the whole run; Table 1's viscous "
        f"friction alone needs sigma2 |q_d'|max = {fmt(floor, 2)} N m at the reference's peak rate (Fig. 6(c)'s "
        "half-range: 1.5 N m)"
    )
    fit_claims = [
        (
            "fit-" + fig.lower().replace(" ", "").replace("(", "").replace(")", "").replace(",", ""),
            {"cases": {h.split()[0]: {"ratio": v} for h, v in f["worst_ratio_per_hypothesis"].items()}},
        )
        for fig, f in fits.items()
    ]
    return item(
        "plant hypotheses vs Figs. 3-6",
        "the paper's axes (Fig. 3 +-0.15 rad, Fig. 5b 0-2, 5c 0-1, Fig. 6 about +-3 and +-1.5 N m) and claims "
        "fit one plant hypothesis",
        {
            "figures": fits,
            "fig3_ftsmc_better_per_joint": claim3,
            "rms_e_2_10s_rad": rms3,
            "funnel_claims": funnel_claim,
        },
        note,
        claims=fit_claims
        + [
            ("funnel-claims-by-hypothesis", {"cases": {h.split()[0]: c for h, c in funnel_claim.items()}}),
            (
                "fit-fig6-gear",
                {"cases": {f"{h.split()[0]} (best N = {c['N']:.3g})": c for h, c in cal.items()}},
            ),
            (
                "ftsmc-better",
                {"cases": {h.split()[0]: {"ftsmc": v["ftsmc"], "smc": v["smc"]} for h, v in rms3.items()}},
            ),
        ],
        table="plant_hypotheses.csv, figure_fits.csv, figure_fit_summary.csv, figure_calibration.csv",
    )


GEAR_RANGE = (1.0, 100.0)  # 1: the gear ratio N searched for Fig. 6 (choice: a plausible servo gear)
FILL = 0.5  # 1: a printed axis "holds" a panel when its widest curve spans at least half of it (choice)
FIG6 = ("Fig. 6 (a)", "Fig. 6 (b)", "Fig. 6 (c)")


def calibrate_fig6(fits: dict) -> dict:
    """Per hypothesis, the gear ratio N in GEAR_RANGE (inputs read as u / N) that puts Fig. 6 (a)-(c)
    on their printed axes at once: N minimising the worst of max(R_p / N, FILL N / R_p) over the
    panels (R_p: the panel's worst ratio at N = 1), on a log grid of 2001 points; returns
    {hypothesis: {"N", "worst" (max_p R_p / N), "fill" (min_p R_p / N), "ratios"}}."""
    grid = np.geomspace(*GEAR_RANGE, 2001)
    out = {}
    for h in next(iter(fits.values()))["worst_ratio_per_hypothesis"]:
        R = np.array([fits[f]["worst_ratio_per_hypothesis"][h] for f in FIG6])
        bad = np.max(np.maximum(R[None, :] / grid[:, None], FILL * grid[:, None] / R[None, :]), axis=1)
        N = float(grid[int(np.argmin(bad))])
        out[h] = {"N": N, "worst": float(np.max(R / N)), "fill": float(np.min(R / N)), "ratios": (R / N).tolist()}
    return out


def _rho(rec):
    from toolkit.metrics import record_funnel

    return record_funnel(rec)(rec.t)[0]


def item_motor_side(ctx: Context) -> dict:
    """(d) Fig. 2's DC motor drive: the scale u / N that would bring (a)'s inputs onto Fig. 6's
    axes, and why a scale cannot."""
    axes = {"smc": (3.0, 2.0), "ftsmc": (3.0, 2.0), "bsmc": (1.5, 1.5)}
    N, signs, ripple = {}, {}, {}
    for r, ax in axes.items():
        rec = ctx.runs[r]
        _, wu = late(rec)
        u = rec.u[wu]
        N[r] = (np.abs(u).max(axis=0) / np.array(ax)).tolist()
        signs[r] = {"u_min_2_10s_N_m": u.min(axis=0).tolist(), "u_max_2_10s_N_m": u.max(axis=0).tolist()}
        ripple[r] = (0.5 * np.ptp(u, axis=0) / np.maximum(np.abs(u.mean(axis=0)), 1e-12)).tolist()
    two_sided = all(signs[r]["u_min_2_10s_N_m"][0] < 0 < signs[r]["u_max_2_10s_N_m"][0] for r in axes)
    n1 = [N[r][0] for r in axes]
    return item(
        "(d) motor-side hypothesis",
        "Fig. 2: the controller drives DC servo motors through a servo drive (a gear and motor constants)",
        {"scale_N_to_fit_axis": N, "ranges": signs, "u_half_range_over_abs_mean": ripple, "u1_two_sided": two_sided},
        "Fig. 2 names a DC motor drive, D/A and A/D converters and a rotary encoder but no gear ratio, motor "
        f"constant or amplifier gain; as a pure scale u / N the ratio bringing u1 onto Fig. 6 is N = {fmt(n1, 1)} "
        "(SMC, FTSMC, BSMC); a scale keeps the sign and the half-range/|mean| of u1: "
        f"{fmt([ripple[r][0] for r in axes], 2)}",
        claims=[
            ("motor-one-ratio", {"spread": max(n1) / min(n1), "N": n1}),
            ("motor-two-sided", {"two_sided": two_sided}),
        ],
    )


def item_ftsmc_droop(ctx: Context) -> dict:
    """FTSMC's steady offset: predicted from the static balance of eq. 39 (no sigma^ term, W^
    slow) M_n (K1 S + K2 sig(S)^zeta) = -G, against the mean error over 2-10 s; and the same law
    without the gravity load (hypothesis b)."""
    rec = ctx.runs["ftsmc"]
    w, _ = late(rec)
    model = ctx.robot.model
    data = model.createData()
    G = np.mean([pin.computeGeneralizedGravity(model, data, q) for q in rec.q[w]], axis=0)
    ctrl = rec.meta["controller"]["parameters"]
    M_n = np.array(ctrl["M_n"]["value"])
    K1, K2, zeta = (np.array(ctrl[k]["value"]) for k in ("K1", "K2", "zeta"))
    pred_k1 = -G / (M_n * K1)
    pred = []
    for i in range(2):  # solve K1 S + K2 sig(S)^zeta = -G / M_n (monotone in S)
        target = -G[i] / M_n[i]
        lo, hi = -1.0, 1.0
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            f = K1[i] * mid + K2[i] * np.sign(mid) * abs(mid) ** zeta[i] - target
            lo, hi = (lo, mid) if f > 0 else (mid, hi)
        pred.append(0.5 * (lo + hi))
    measured = (rec.q - rec.q_des)[w].mean(axis=0)
    flat = ctx.variant("ftsmc", "plant.gravity=0", label="b: ftsmc").rec
    wf, _ = late(flat)
    measured_flat = (flat.q - flat.q_des)[wf].mean(axis=0)
    rms_flat = np.sqrt(np.mean((flat.q - flat.q_des)[wf] ** 2, axis=0))
    smc_rms = ctx.runs["smc"]
    ws, _ = late(smc_rms)
    rs = np.sqrt(np.mean((smc_rms.q - smc_rms.q_des)[ws] ** 2, axis=0))
    return item(
        "FTSMC droop (Fig. 3)",
        "Fig. 3: FTSMC tracks slightly better than SMC",
        {
            "mean_G_2_10s_N_m": G,
            "M_n_kg_m2": M_n,
            "K1_1_s2": K1,
            "predicted_offset_K1_only_rad": pred_k1,
            "predicted_offset_K1_K2_rad": pred,
            "measured_mean_e_2_10s_rad": measured,
            "horizontal_mean_e_2_10s_rad": measured_flat,
            "horizontal_rms_e_2_10s_rad": rms_flat,
            "smc_rms_e_2_10s_rad": rs,
        },
        f"static balance of eq. 39 with W^ ~ 0: predicted mean e {fmt(pred, 3)} rad (K1 alone -G/(M_n K1) = "
        f"{fmt(pred_k1, 3)} rad), measured {fmt(measured, 3)} rad over 2-10 s; horizontal plane: mean e "
        f"{fmt(measured_flat, 4)} rad, RMS e {fmt(rms_flat, 4)} rad (SMC vertical: {fmt(rs, 4)} rad)",
        claims=[
            (
                "ftsmc-droop-static",
                {"gap": (np.abs(np.array(pred) - measured) / np.maximum(np.abs(measured), 1e-12)).tolist()},
            ),
            ("ftsmc-droop-gravity", {"ratio": (np.abs(measured_flat) / np.maximum(np.abs(measured), 1e-12)).tolist()}),
        ],
    )


def variants(ctx: Context) -> list:
    """The runs this module's items make: (law, changes)."""
    return [(law, (*var, *ch)) for ch in HYPOTHESES.values() if ch for law, var in LAWS.values()]


ITEMS = (item_plant_hypotheses, item_motor_side, item_ftsmc_droop)
