"""The theory along the runs: V of eq. 24 with the known model against the bound of
eqs. 30-34, the full V of eq. 24 along BSMC's runs against eqs. 30, 31, 33 and 34, eq. 32 for
Section 4's gains, and the network's best weights W* for F_Lambda along the reference with their
residual (eqs. 13-15), against the adapted W^."""

from __future__ import annotations

import numpy as np
from audit_common import Context, clean, fmt, item

from toolkit import lyapunov, theory
from toolkit.controllers import PAPER_BSMC
from toolkit.io import write_csv, write_json
from toolkit.spec import plain

KNOWN_DURATION = 0.5  # s: the known-model run (s has decayed by exp(-25) by then)
KNOWN_PERIOD = 1e-4
"""s: the known-model run is sampled at 10 kHz, so that the hold's first-order error on s' (k T,
0.7 % for k = 70 1/s) is below the 5 % tolerance of the check of a continuous-time bound."""
KNOWN_CHANGES = ("plant.friction.model=none", f"duration={KNOWN_DURATION}", f"period={KNOWN_PERIOD}")


def item_known_model_V(ctx: Context) -> dict:
    """V_s = 1/2 s^2 / (1 - xi^2) (eq. 24 with W~ = sigma~ = 0) along the known-model law on a
    frictionless plant, against eq. 21's prediction and eq. 31's bound."""
    ch = KNOWN_CHANGES
    sc = ctx.scenario("known_model", ch)
    run = ctx.variant("known_model", *ch, label="known model")
    rec = run.rec
    p = sc.controller
    c, k, g = (np.array(plain(x)) for x in (p.c, p.k, p.g))
    K = len(rec.u)
    chk = theory.known_model_check(rec.t[:K], rec.signals["s"], rec.signals["xi"], c, k, g)
    s_floor = float(20.0 * np.max(g) * sc.period.value)  # 20x the chatter band g T of the sampled sgn term
    summ = chk.summary(s_floor)
    write_json(ctx.out / "theory_known_model.json", clean({"gains": {"c": c, "k": k, "g": g}, **summ}))
    gap = summ["median_relative_gap_dV_measured_vs_eq21"]
    frac = summ["fraction_dV_above_eq31_bound"]
    coinc = summ["fraction_of_exceedances_with_cross_term_positive"]
    ratio = summ["max_V_over_eq34_bound"]
    return item(
        "V of eq. 24 with the known model",
        "eqs. 30-31: V' <= -sum c s^2 / (1 - xi^2) (+ the W~, sigma~ terms, zero with the known model); eq. 34: "
        "V(t) <= V(0) e^(-C t) + mu / C",
        {
            "gains": {"c_1_s": c, "k_1_s": k, "g_1_s2": g},
            "duration_s": KNOWN_DURATION,
            "period_s": KNOWN_PERIOD,
            **summ,
        },
        f"on the {summ['samples_used']} samples with |s| >= {s_floor:g} 1/s (until t = "
        f"{fmt(summ['last_time_used_s'], 3)} s) the median relative gap between the recorded V_s' (central "
        f"difference) and eq. 21's is {fmt(gap, 3)}; max V' - bound {fmt(summ['max_excess_over_eq31_bound_1_s3'], 4)} "
        f"1/s^3; share of exceedances with a positive cross term {fmt(coinc, 3)}; the cross term "
        "s^2 xi xi'/(1 - xi^2)^2 that eq. 20 leaves (eq. 27's last term cancels it) is positive at "
        f"{fmt(100 * np.array(summ['fraction_cross_term_positive']), 1)} % of the samples. BSMC's own V (eqs. 30-34, "
        "with W~, sigma~ against W*) is the item 'V of eq. 24 along BSMC'",
        claims=[("v24-known-model", {"frac": list(np.atleast_1d(frac)), "ratio": list(np.atleast_1d(ratio))})],
    )


LOGBLF_CHANGES = ("controller.estimate=exact", *KNOWN_CHANGES)


def item_logblf_V(ctx: Context) -> dict:
    """V of the log-type BLF (eq. 25 with k_b = rho(t), law logblf, estimate exact) along a
    frictionless 10 kHz run, against V' <= -k1 e^2 / D - k2 z2^2."""
    sc = ctx.scenario("logblf", LOGBLF_CHANGES)
    rec = ctx.variant("logblf", *LOGBLF_CHANGES, label="logblf exact").rec
    p = sc.controller
    k1, k2 = np.array(plain(p.k1)), np.array(plain(p.k2))
    K = len(rec.u)
    sig = rec.signals
    res = theory.logblf_check(rec.t[:K], sig["V"], sig["e"], sig["z2"], sig["rho"], k1, k2)
    frac = res["fraction_dV_above_bound"]
    return item(
        "V of eq. 25 (log-type BLF) with the known model",
        "Remark 1's log-type BLF on the funnel (toolkit/controllers/logblf.py): V' <= -k1 e^2/D - k2 z2^2",
        {"k1_1_s": k1, "k2_1_s": k2, "duration_s": KNOWN_DURATION, "period_s": KNOWN_PERIOD, **res},
        f"{res['samples_used']} samples, 5 % tolerance of a central difference: max (V' - bound)/|bound| = "
        f"{fmt(res['max_relative_excess'], 4)}",
        claims=[("v25-logblf", {"frac": list(np.atleast_1d(frac))})],
    )


def _eq32_for_paper():
    p = PAPER_BSMC
    gains = [plain(x) for x in (p.eta_f, p.eta_f_leak, p.eta_s, p.eta_s_leak)]
    return {
        "c = k (reaching gain, toolkit reading)": theory.eq32(plain(p.k), *gains),
        "c = surface slope (70, 50)": theory.eq32(plain(p.c), *gains),
    }


def item_eq32(ctx: Context) -> dict:
    reps = _eq32_for_paper()
    lines = [
        f"with {name}: C_i = {fmt(r.C, 4)} 1/s (c = C: {fmt(r.c, 3)} vs {fmt(r.C, 4)}; eta'_f = 2C: "
        f"{fmt(r.eta_f_leak, 3)} vs {fmt(2 * r.C, 4)}; eta'_sigma = 2C: {fmt(r.eta_s_leak, 4)} vs {fmt(2 * r.C, 4)}); "
        f"eq. 33's C = {r.C_paper:.4g} 1/s, the rate eq. 31 supports (with Gamma, eta_sigma) {r.rate:.3g} 1/s"
        for name, r in reps.items()
    ]
    return item(
        "eq. 32 for Section 4's gains",
        "eq. 32: c_i = C_i, eta'_f = 2 C_i, eta'_sigma = 2 C_i with C_i = min[c_i, eta'_f, eta'_sigma]",
        {n: r.as_dict() for n, r in reps.items()},
        "; ".join(lines),
        claims=[("eq32", {"cases": {n: {"all_hold": bool(r.all_hold)} for n, r in reps.items()}})],
    )


def _fit(ctx: Context, changes=()):
    sc = ctx.scenario("bsmc", changes)
    return lyapunov.star_weights(sc, ctx.robot_for(sc))


BSMC_READINGS = (("printed", ()), ("consistent", ("controller.reading=consistent",)))
"""The BSMC runs whose V of eq. 24 is evaluated: the paper's scenario under each reading."""


FINE_PERIOD, FINE_SPAN = 1e-4, 1.0
"""s: the period and length of the printed reading's run sampled 10 times faster, whose eq. 33 count over
[0, 1 s] (the transient, where the 1 kHz run's failures lie) is set beside the 1 kHz run's over the same
stretch: whether the failures are an effect of the 1 kHz sampling and hold (choice)."""

SIGMA_STARS = ("fit", "run")
"""The two readings of sigma* (|eps| <= sigma*, eq. 22): "fit", the largest residual of the least-squares
W* along the reference (the toolkit's reading); "run", the largest |eps| = |F_Lambda - W*^T Phi| along the
run itself (eq. 22's premise then met on that run by construction; alternative)."""


def item_bsmc_V(ctx: Context) -> dict:
    """The full V of eq. 24 (W~, sigma~ against the least-squares W*, sigma*) along BSMC's runs of
    the paper's scenario, both readings: the law's state rebuilt from each record (toolkit.lyapunov),
    eqs. 30, 31, 33, 34 counted at its samples, under both readings of sigma* (:data:`SIGMA_STARS`)."""
    import dataclasses

    _, _, fit = _fit(ctx)
    rows, out, c33, c31, c30, c34 = [], {}, {}, {}, {}, {}
    late = min(lyapunov.EQ33_LATE, 0.5 * ctx.duration)
    whole, tail = f"0-{ctx.duration:g} s", f"{late:g}-{ctx.duration:g} s"
    for reading, changes in BSMC_READINGS:
        rec = ctx.variant("bsmc", *changes, label=f"bsmc {reading}").rec
        rb = lyapunov.rebuild(rec)
        ev = lyapunov.evaluate(rec, fit, rb)
        evs = {
            "fit": ev,
            "run": lyapunov.evaluate(rec, dataclasses.replace(fit, eps_max=np.abs(ev.eps).max(axis=0)), rb),
        }
        for src in SIGMA_STARS:
            summ = evs[src].summary(late=late)
            name = f"{reading}, sigma* of the {src}"
            out[name] = summ
            e33, e33l, e31 = summ["eq33"], summ["eq33_late"], summ["eq31"]
            c33[f"{name}, {whole}"] = {"holds": {"k": e33["k"], "n": e33["n"]}}
            c31[f"{name}, {whole}"] = {"holds": {"k": e31["k"], "n": e31["n"]}}
            if src == "fit":
                c33[f"{name}, {tail}"] = {"holds": {"k": e33l["k"], "n": e33l["n"]}}
                c31[f"{name}, {tail}"] = {"holds": summ["eq31_late_counts"]}
            bad30 = max(summ[k]["n"] - summ[k]["k"] for k in ("eq30_a", "eq30_b", "eq30_c"))
            c30[name] = {"samples": {"k": bad30, "n": summ["samples"]}}
            c34[name] = {"samples": {"k": summ["eq34"]["n"] - summ["eq34"]["k"], "n": summ["eq34"]["n"]}}
            rows.append(
                [reading, src, float(rec.meta["scenario"]["period"]["value"]), ctx.duration, summ["samples"]]
                + [e33["k"], e33["p"], *e33["ci"]]
                + [e33l["k"], e33l["n"], e33l["p"], *e33l["ci"]]
                + [summ["eq33_first_failure_s"], summ["eq33_last_failure_s"], summ["eq33_max_excess_1_s3"]]
                + [e31["k"], e31["p"], summ["eq30_a"]["k"], summ["eq30_b"]["k"], summ["eq30_c"]["k"]]
                + [summ["eq34"]["k"], summ["eq34"]["n"], summ["eq34_max_V_over_envelope"]]
                + [*summ["sigma_star_rad_s2"], summ["C_1_s"], summ["mu_1_s3"]]
                + [summ["V0_1_s2"], summ["V_max_1_s2"], summ["V_end_1_s2"], *summ["V_parts_end_1_s2"]]
                + [summ["eps_within_sigma_star"]["p"], summ["u_rebuilt_max_error_N_m"]]
            )
    span = min(FINE_SPAN, ctx.duration)
    fine = ("bsmc", f"period={FINE_PERIOD:g}", f"duration={span:g}")
    rec_f = ctx.variant(*fine, label="bsmc printed at 10 kHz").rec
    coarse = lyapunov.evaluate(ctx.variant("bsmc").rec, fit).until(span)
    for T, ev in ((1e-3, coarse), (FINE_PERIOD, lyapunov.evaluate(rec_f, fit))):
        summ = ev.summary(late=0.5 * span)
        e33 = summ["eq33"]
        name = f"printed, sigma* of the fit, 0-{span:g} s at {1e-3 / T:g} kHz"
        out[name] = summ
        c33[name] = {"holds": {"k": e33["k"], "n": e33["n"]}}
        rows.append(
            ["printed", "fit", T, span, summ["samples"], e33["k"], e33["p"], *e33["ci"]]
            + [None] * 5
            + [summ["eq33_first_failure_s"], summ["eq33_last_failure_s"], summ["eq33_max_excess_1_s3"]]
            + [summ["eq31"]["k"], summ["eq31"]["p"], summ["eq30_a"]["k"], summ["eq30_b"]["k"], summ["eq30_c"]["k"]]
            + [summ["eq34"]["k"], summ["eq34"]["n"], summ["eq34_max_V_over_envelope"]]
            + [*summ["sigma_star_rad_s2"], summ["C_1_s"], summ["mu_1_s3"]]
            + [summ["V0_1_s2"], summ["V_max_1_s2"], summ["V_end_1_s2"], *summ["V_parts_end_1_s2"]]
            + [summ["eps_within_sigma_star"]["p"], summ["u_rebuilt_max_error_N_m"]]
        )
    write_csv(
        ctx.out / "eq33_bsmc.csv",
        [
            "reading",
            "sigma_star_from",
            "period_s",
            "window_end_s",
            "samples",
            "eq33_holds",
            "eq33_share",
            "eq33_ci_lo",
            "eq33_ci_hi",
        ]
        + ["eq33_late_holds", "eq33_late_samples", "eq33_late_share", "eq33_late_ci_lo", "eq33_late_ci_hi"]
        + ["eq33_first_failure_s", "eq33_last_failure_s", "eq33_max_excess_1_s3"]
        + ["eq31_holds", "eq31_share", "eq30a_holds", "eq30b_holds", "eq30c_holds"]
        + ["eq34_holds", "eq34_samples", "eq34_max_V_over_envelope"]
        + ["sigma_star_1_rad_s2", "sigma_star_2_rad_s2", "C_1_s", "mu_1_s3"]
        + ["V0_1_s2", "V_max_1_s2", "V_end_1_s2", "V_s_end_1_s2", "V_W_end_1_s2", "V_sigma_end_1_s2"]
        + ["eps_within_sigma_star_share", "u_rebuilt_error_N_m"],
        rows,
    )
    write_json(ctx.out / "theory_bsmc_V.json", clean(out))
    lines = []
    for r, v in out.items():
        lines.append(
            f"{r}: mu {v['mu_1_s3']:.4g} 1/s^3, eq. 33 at {v['eq33']['k']}/{v['samples']} samples, "
            f"{v['eq33_late']['k']}/{v['eq33_late']['n']} from t = {late:g} s; failures between "
            f"{v['eq33_first_failure_s']} and {v['eq33_last_failure_s']} s, largest excess "
            f"{v['eq33_max_excess_1_s3']:.4g} 1/s^3; V(0) {v['V0_1_s2']:.4g}, max {v['V_max_1_s2']:.4g}, end "
            f"{v['V_end_1_s2']:.4g} 1/s^2 (end parts V_s, V_W, V_sigma {fmt(v['V_parts_end_1_s2'], 4)}); "
            f"|eps| <= sigma* at {v['eps_within_sigma_star']['p']:.4f} of the samples and at "
            f"{v['eps_within_sigma_star_where_eq33_fails']['k']}/{v['eps_within_sigma_star_where_eq33_fails']['n']} "
            "of those where eq. 33 fails; rebuilt u within "
            f"{v['u_rebuilt_max_error_N_m']:.2g} N m of the record"
        )
    v0 = next(iter(out.values()))
    return item(
        "V of eq. 24 along BSMC",
        "eq. 33: V' <= -C V + mu for V = sum_i V_i (eqs. 23-24, W~ = W* - W^, sigma~ = sigma* - sigma^), C = "
        "min_i 2 C_i (eq. 32), mu of eq. 31; eq. 31's bound, eq. 30's inequalities and eq. 34's envelope at the "
        "same samples",
        {"W_star_norm": v0["W_star_norm"], **out},
        f"C = {v0['C_1_s']:.4g} 1/s (k_i of mu = the reaching gain k, rho = rho_ss); " + "; ".join(lines),
        claims=[
            ("eq33-bsmc", {"cases": c33}),
            ("eq31-bsmc", {"cases": c31}),
            ("eq30-bsmc", {"cases": c30}),
            ("eq34-bsmc", {"cases": c34}),
        ],
        table="eq33_bsmc.csv",
    )


def item_network_fit(ctx: Context) -> dict:
    out, rows = {}, []
    for h, changes in (("a printed (vertical plane)", ()), ("b horizontal plane", ("plant.gravity=0",))):
        phi, F, fit = _fit(ctx, changes)
        W_hat = ctx.variant("bsmc", *changes, label=f"{h[0]}: bsmc").W_hat
        cmp = fit.compare(phi, F, W_hat)
        out[h] = {**fit.as_dict(), **cmp}
        for j in range(2):
            rows.append(
                [h, j + 1, fit.F_rms[j], fit.W_norm[j], fit.eps_max[j], fit.eps_rms[j], fit.rank[j]]
                + [cmp["W_hat_norm"][j], cmp["distance_W_hat_to_W_star"][j], cmp["rms_output_error_W_hat_rad_s2"][j]]
            )
    write_csv(
        ctx.out / "network_fit.csv",
        ["hypothesis", "joint", "F_rms_rad_s2", "W_star_norm", "eps_max_rad_s2", "eps_rms_rad_s2", "rank"]
        + ["W_hat_norm_final", "W_hat_minus_W_star_norm", "rms_W_hat_output_error_rad_s2"],
        rows,
    )
    lines = [
        f"{h[0]}: F_Lambda RMS {fmt(v['F_rms_rad_s2'], 2)} rad/s^2, ||W*|| {fmt(v['W_star_norm'], 2)}, residual "
        f"eps max {fmt(v['eps_max_rad_s2'], 3)} / RMS {fmt(v['eps_rms_rad_s2'], 3)} rad/s^2; final ||W^|| "
        f"{fmt(v['W_hat_norm'], 2)}, ||W^ - W*|| {fmt(v['distance_W_hat_to_W_star'], 2)}, RMS of Phi W^ - F "
        f"{fmt(v['rms_output_error_W_hat_rad_s2'], 3)} rad/s^2"
        for h, v in out.items()
    ]
    return item(
        "network residual (eqs. 13-15)",
        "F_Lambda = W*^T Phi + eps with |eps| <= sigma* (eqs. 13-15, 22); least-squares W* along the reference "
        "(e = 0: F = q_d'' - u*/M^, u* the inverse dynamics with steady LuGre)",
        out,
        "; ".join(lines),
        claims=[
            (
                "network-residual",
                {
                    "cases": {
                        h.split()[0]: {"rel": (np.array(v["eps_rms_rad_s2"]) / np.array(v["F_rms_rad_s2"])).tolist()}
                        for h, v in out.items()
                    }
                },
            )
        ],
        table="network_fit.csv",
    )


def variants(ctx: Context) -> list:
    """The runs this module's items make: (law, changes)."""
    return [
        ("known_model", KNOWN_CHANGES),
        ("logblf", LOGBLF_CHANGES),
        ("bsmc", ()),
        ("bsmc", ("plant.gravity=0",)),
        *(("bsmc", ch) for _, ch in BSMC_READINGS),
        ("bsmc", (f"period={FINE_PERIOD:g}", f"duration={min(FINE_SPAN, ctx.duration):g}")),
    ]


ITEMS = (item_known_model_V, item_logblf_V, item_bsmc_V, item_eq32, item_network_fit)
