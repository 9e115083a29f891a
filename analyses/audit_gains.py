"""The gain readings of Section 4 side by side, the SMC/FTSMC gain rules, and the boundary layer
varsigma of eq. 27 chosen by a stated criterion.

Readings of the garbled list "c11 = 70, c12 = 2, c21 = 50, c22 = 2" (c: surface slope of eq. 9,
k: gain of the -k rho s term of eq. 27, per joint):

* ``toolkit`` (first index = joint, second = which gain): c = (70, 50), k = (2, 2) 1/s;
* ``k = c`` (eq. 27 reuses the symbol c_i for the reaching gain): c = k = (70, 50) 1/s;
* ``transposed`` (first index = which gain, second = joint): c = (70, 2), k = (50, 2) 1/s.

SMC takes BSMC's c and k under each reading (its rule: the two differ only by the error
transformation); FTSMC's gains follow its rule (toolkit/controllers/ftsmc.py) from the same c, k:
beta = rho_ss^(1-gamma) / c^gamma, K1 = k c, K2 = K1 rho_ss^(1-zeta).
"""

from __future__ import annotations

import numpy as np
from audit_common import Context, clean, fmt, item, late_xi

from toolkit import theory
from toolkit.controllers import PAPER_BSMC
from toolkit.io import write_csv, write_json
from toolkit.metrics import run_metrics
from toolkit.plotting import save_figure, varsigma_figure
from toolkit.spec import plain
from toolkit.stats import fraction

READINGS = {
    "toolkit": ((70.0, 50.0), (2.0, 2.0)),
    "k = c": ((70.0, 50.0), (70.0, 50.0)),
    "transposed": ((70.0, 2.0), (50.0, 2.0)),
}
RHO_SS, GAMMA, ZETA = 0.005, 1.5, 0.5  # rad, 1, 1: the FTSMC rule's constants

VARSIGMAS = (0.3, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0, 30.0, 100.0)  # 1/s
XI_MARGIN = 0.5
"""choice: the criterion's margin, late max |xi| (t >= 1 s) <= 0.5: half the funnel in reserve."""
CRITERION = (
    "the varsigma of the sweep with the smallest chattering TV(u) over 2-10 s (sum of the joints) among the "
    f"runs that complete with late max |xi| (t >= 1 s) <= {XI_MARGIN}, whose next smaller sweep value also "
    "meets the margin (not at the edge of the failing range)"
)


def _ftsmc_changes(c, k):
    c, k = np.array(c), np.array(k)
    beta = RHO_SS ** (1 - GAMMA) / c**GAMMA
    K1 = k * c
    K2 = K1 * RHO_SS ** (1 - ZETA)
    return tuple(f"controller.{n}={list(map(float, v))}" for n, v in (("beta", beta), ("K1", K1), ("K2", K2)))


def _changes(law, c, k):
    if law == "ftsmc":
        return _ftsmc_changes(c, k)
    return (f"controller.c={list(c)}", f"controller.k={list(k)}")


def item_gain_readings(ctx: Context) -> dict:
    """Each reading run with SMC, FTSMC and BSMC (as printed): funnel, error and eq. 32."""
    rows, res = [], {}
    for name, (c, k) in READINGS.items():
        res[name] = {}
        for law in ("smc", "ftsmc", "bsmc"):
            if name == "toolkit":
                rec = ctx.runs[law]
            else:
                rec = ctx.variant(law, *_changes(law, c, k), label=f"{name}: {law}").rec
            m = run_metrics(rec)
            res[name][law] = {
                "complete": rec.complete,
                "max_abs_xi": [x["max_abs_xi"] for x in m],
                "violation_fraction": [x["violation_fraction"] for x in m],
                "rms_e_2_10s_rad": [x["rms_error"] for x in m],
            }
            for j in range(2):
                rows.append(
                    [name, law, j + 1, c[j], k[j], rec.complete, m[j]["max_abs_xi"], m[j]["violation_fraction"]]
                    + [m[j]["rms_error"], m[j]["chatter_tv_u"]]
                )
        p = PAPER_BSMC
        e32 = theory.eq32(k, plain(p.eta_f), plain(p.eta_f_leak), plain(p.eta_s), plain(p.eta_s_leak))
        res[name]["eq32"] = e32.as_dict()
    write_csv(
        ctx.out / "gain_readings.csv",
        ["reading", "law", "joint", "c_1_s", "k_1_s", "complete", "max_abs_xi", "violation_fraction"]
        + ["rms_e_2_10s_rad", "chatter_tv_u_2_10s_N_m"],
        rows,
    )
    claims = {
        n: {
            "bsmc_inside": r["bsmc"]["complete"] and max(r["bsmc"]["max_abs_xi"]) < 1,
            "smc_leaves": min(r["smc"]["violation_fraction"]) > 0,
            "ftsmc_leaves": min(r["ftsmc"]["violation_fraction"]) > 0,
        }
        for n, r in res.items()
    }
    parts = [
        f"{n}: BSMC max|xi| {fmt(r['bsmc']['max_abs_xi'], 3)}{'' if r['bsmc']['complete'] else ' (stopped)'}, "
        f"SMC outside {fmt(r['smc']['violation_fraction'], 3)}, "
        f"FTSMC outside {fmt(r['ftsmc']['violation_fraction'], 3)}"
        for n, r in res.items()
    ]
    return item(
        "gain readings of Section 4",
        "Figs. 4(c, d), 5(a): with Section 4's gains BSMC stays inside the funnel, SMC and FTSMC leave it on "
        "both links",
        {"readings": {n: {"c_1_s": c, "k_1_s": k} for n, (c, k) in READINGS.items()}, "results": res, "claims": claims},
        "; ".join(parts),
        claims=[("gain-readings", {"cases": claims})],
        table="gain_readings.csv",
    )


def item_gain_rules(ctx: Context) -> dict:
    """The SMC and FTSMC gain rules: both give the linearised error loop the stiffness k c of
    BSMC's reaching gain times its slope, so the comparison is at equal stiffness."""
    smc = ctx.runs["smc"].meta["controller"]["parameters"]
    ft = ctx.runs["ftsmc"].meta["controller"]["parameters"]
    c, k = np.array(smc["c"]["value"]), np.array(smc["k"]["value"])
    K1 = np.array(ft["K1"]["value"])
    rel = float(np.max(np.abs(K1 - k * c) / (k * c)))
    return item(
        "SMC and FTSMC gain rules",
        "the paper gives no SMC or FTSMC gains; the toolkit's rules make the comparison fair",
        {"smc_c_1_s": c, "smc_k_1_s": k, "smc_stiffness_kc_1_s2": k * c, "ftsmc_K1_1_s2": K1},
        "SMC's -k s - c e' (s = e' + c e) gives e'' = -(k + c) e' - k c e: stiffness k c = "
        f"{fmt(k * c, 1)} 1/s^2; FTSMC's K1 = {fmt(K1, 1)} 1/s^2; what this stiffness does to FTSMC under gravity "
        "is the FTSMC droop item's claims",
        claims=[("gain-rules-stiffness", {"rel": rel})],
    )


def varsigma_study(ctx: Context) -> list[dict]:
    """BSMC (as printed) for each varsigma of :data:`VARSIGMAS` [1/s] (the reproduction's run reused
    where it has that varsigma and the audit's duration)."""
    rec0 = ctx.runs["bsmc"]
    vs0 = float(rec0.meta["controller"]["parameters"]["varsigma"]["value"][0])
    study = []
    for vs in VARSIGMAS:
        if vs == vs0 and float(rec0.meta["duration"]) == ctx.duration:
            rec = rec0
        else:
            rec = ctx.variant("bsmc", f"controller.varsigma={vs}", label=f"varsigma = {vs:g}").rec
        m = run_metrics(rec)
        study.append(
            {
                "varsigma_1_s": vs,
                "complete": rec.complete,
                "stop_time_s": rec.meta["stop_time"],
                "max_abs_xi": [x["max_abs_xi"] for x in m],
                "max_abs_xi_after_1s": late_xi(rec).tolist(),
                "total_variation_u_N_m": [x["total_variation_u"] for x in m],
                "chatter_tv_u_2_10s_N_m": [x["chatter_tv_u"] for x in m],
                "chatter_hf_rms_u_2_10s_N_m": [x["chatter_hf_rms_u"] for x in m],
                "final_sigma_hat": [x["final_sigma_hat"] for x in m],
            }
        )
    return study


def choose_varsigma(study: list[dict]) -> float | None:
    """The criterion (:data:`CRITERION`) applied to the study rows."""
    ok = [s["complete"] and max(s["max_abs_xi_after_1s"]) <= XI_MARGIN for s in study]
    cand = [i for i in range(len(study)) if ok[i] and i > 0 and ok[i - 1]]
    if not cand:
        return None
    best = min(cand, key=lambda i: sum(study[i]["chatter_tv_u_2_10s_N_m"]))
    return study[best]["varsigma_1_s"]


ROBUST_DRAWS = 40
"""choice: initial errors per varsigma in the robustness check (uniform in +-0.95 rho(0) per joint, seed 0)."""


def varsigma_robustness(varsigmas=VARSIGMAS, draws: int = ROBUST_DRAWS, duration: float = 10.0) -> list[dict]:
    """P(leave the funnel) of BSMC (as printed) per varsigma [1/s] over ``draws`` initial errors drawn
    uniformly inside +-0.95 rho_i(0) (eq. 8 allows any |e(0)| < rho(0)), through the batch engine
    (toolkit.study_engine; equal to run(scenario) to 1e-12 rad): the guarantee is for every start
    inside the funnel, the criterion above looks at the paper's start only."""
    from toolkit.scenario import paper_scenario
    from toolkit.study_engine import run_scenarios

    base = paper_scenario("bsmc").set("duration", duration, "choice: the audit's duration")
    rho0 = np.array([p.value for p in base.funnel.rho_0])
    q0 = np.random.default_rng(0).uniform(-0.95, 0.95, (draws, 2)) * rho0
    out = []
    for vs in varsigmas:
        scs = [base.with_changes([("controller.varsigma", vs), ("initial.q", q.tolist())]) for q in q0]
        res = run_scenarios(scs)
        leave = np.array(
            [(not r[0]) or max(x if x is not None else np.inf for x in r[4]["max_abs_xi"]) >= 1.0 for r in res]
        )
        xi0 = np.max(np.abs(q0) / rho0, axis=1)
        small, large = xi0 < 0.5, xi0 >= 0.8
        out.append(
            {
                "varsigma_1_s": vs,
                "draws": draws,
                "leave": fraction(int(leave.sum()), draws).as_dict(),
                "leave_xi0_below_0.5": fraction(int(leave[small].sum()), int(small.sum())).as_dict(),
                "leave_xi0_0.8_to_0.95": fraction(int(leave[large].sum()), int(large.sum())).as_dict(),
            }
        )
    return out


def item_varsigma(ctx: Context) -> dict:
    study = varsigma_study(ctx)
    chosen = choose_varsigma(study)
    robust = varsigma_robustness(duration=ctx.duration)
    write_json(ctx.out / "varsigma_robustness.json", clean({"draws": ROBUST_DRAWS, "rows": robust}))
    p_at = {r["varsigma_1_s"]: fraction(r["leave"]["k"], r["leave"]["n"]).text() for r in robust}
    default = float(PAPER_BSMC.varsigma[0])
    write_json(ctx.out / "varsigma.json", clean({"criterion": CRITERION, "chosen_1_s": chosen, "study": study}))
    write_csv(
        ctx.out / "varsigma.csv",
        ["varsigma_1_s", "complete", "joint", "max_abs_xi", "max_abs_xi_after_1s", "chatter_tv_u_2_10s_N_m"]
        + ["chatter_hf_rms_u_2_10s_N_m", "final_sigma_hat_rad_s2"],
        [
            [s["varsigma_1_s"], s["complete"], j + 1, s["max_abs_xi"][j], s["max_abs_xi_after_1s"][j]]
            + [s["chatter_tv_u_2_10s_N_m"][j], s["chatter_hf_rms_u_2_10s_N_m"][j], s["final_sigma_hat"][j]]
            for s in study
            for j in range(2)
        ],
    )
    save_figure(varsigma_figure(study, "BSMC (as printed) on the paper's scenario, 1 kHz"), ctx.out / "varsigma")
    at10 = next((s for s in study if s["varsigma_1_s"] == 10.0), None)
    rule_q = [sg / (RHO_SS * 10.0) * 1e-3 for sg in at10["final_sigma_hat"]] if at10 and at10["complete"] else None
    failing = [s["varsigma_1_s"] for s in study if not s["complete"]]
    tv = {s["varsigma_1_s"]: round(sum(s["chatter_tv_u_2_10s_N_m"]), 1) for s in study if s["complete"]}
    sweep = [
        {
            "point": f"ς = {s['varsigma_1_s']:g} 1/s",
            "robustness": (1.0 - max(s["max_abs_xi"])) if s["complete"] else min(0.0, 1.0 - max(s["max_abs_xi"])),
        }
        for s in study
    ]
    at = next((r for r in robust if r["varsigma_1_s"] == chosen), None) or next(
        (r for r in robust if r["varsigma_1_s"] == default), robust[0]
    )
    return item(
        "varsigma chosen from evidence",
        f"criterion: {CRITERION}",
        {
            "criterion": CRITERION,
            "chosen_1_s": chosen,
            "default_1_s": default,
            "old_rule_quantity_at_10": rule_q,
            "failing_1_s": failing,
            "tv_2_10s_sum_N_m": tv,
            "leave_over_initial_errors": p_at,
            "robustness": robust,
        },
        f"TV(u) 2-10 s summed over joints {tv} N m; the old rule's sigma^ / (rho_ss varsigma) T at varsigma = 10 is "
        f"{fmt(rule_q, 2) if rule_q else 'n/a'} (premise sigma^ ~ 5 rad/s^2 gave 0.1); P(leave) over {ROBUST_DRAWS} "
        f"starts inside 0.95 rho(0) per varsigma [1/s]: {p_at}",
        claims=[
            ("varsigma-any", {"sweep": sweep}),
            ("varsigma-chosen-every-start", {"draws": at["leave"]}),
            ("varsigma-criterion-default", {"same": chosen == default, "chosen": chosen, "default": default}),
        ],
        table="varsigma.csv",
    )


def variants(ctx: Context) -> list:
    """The runs this module's items make: (law, changes)."""
    out = [
        (law, _changes(law, c, k))
        for n, (c, k) in READINGS.items()
        if n != "toolkit"
        for law in ("smc", "ftsmc", "bsmc")
    ]
    rec0 = ctx.runs["bsmc"]
    vs0 = float(rec0.meta["controller"]["parameters"]["varsigma"]["value"][0])
    reuse = float(rec0.meta["duration"]) == ctx.duration
    return out + [("bsmc", (f"controller.varsigma={vs}",)) for vs in VARSIGMAS if not (reuse and vs == vs0)]


ITEMS = (item_gain_readings, item_gain_rules, item_varsigma)
