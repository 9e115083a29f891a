"""The paper's claims on its experiment, the robustness studies' and the searches' (toolkit.claims_registry)."""

from __future__ import annotations

from ._claims_common import (
    NOMINAL,
    P_TOL,
    PAPER_RUN,
    WIN,
    _cases,
    _claim,
    _xi1,
)
from .claims import Across, Bound, Every, Flag, Less, Probability

# ---- the paper's claims on its experiment (reproduction/metrics.json, audit/plant_hypotheses.json) ----

_claim(
    "bsmc-funnel",
    "BSMC keeps every tracking error inside its funnel, |ξ_i| < 1",
    "Figs. 4c, d, 5a",
    "for all t in the run",
    f"{PAPER_RUN}, hypothesis (a), each reading of eqs. 27-28",
    "reproduction/metrics.json (runs bsmc, bsmc_consistent)",
    Across("cases", "reading", _xi1),
    _cases(printed={"max_abs_xi": [0.3, 0.3]}, consistent={"max_abs_xi": [0.3, 0.3]}),
)
_out = Bound("violation_fraction", ">", 0.0, "time outside the funnel", "%", scale=100.0)
for _law, _name in (("smc", "SMC (eq. 35)"), ("ftsmc", "FTSMC (eq. 39)")):
    _claim(
        f"{_law}-leaves",
        f"{_name}'s errors leave the ±ρ funnel once it narrows",
        "Figs. 4c, d",
        "for some t in the run, on some joint",
        f"{PAPER_RUN}, hypothesis (a), each form of the law",
        f"reproduction/metrics.json (run {_law}), audit/audit.json",
        Across("cases", "form", _out),
        _cases(consistent={"violation_fraction": [0.5, 0.4]}, printed={"violation_fraction": [0.6, 0.2]}),
    )
_claim(
    "ftsmc-better",
    "FTSMC's tracking improves on SMC's (smaller RMS error on both joints)",
    "Fig. 3 (text)",
    "on both joints",
    f"{PAPER_RUN}, RMS e {WIN}, each plant hypothesis",
    "audit/plant_hypotheses.json (rms_e_2_10s_rad), reproduction/metrics.json",
    Across("cases", "plant hypothesis", Less("ftsmc", "smc", "RMS e FTSMC", "SMC", "mrad", 1e3)),
    _cases(a={"ftsmc": [0.01, 0.02], "smc": [0.001, 0.002]}, b={"ftsmc": [1e-4, 1e-4], "smc": [1e-3, 1e-3]}),
)
_claim(
    "estimates-bounded",
    "BSMC's estimates Ŵ_i and σ̂_i stay bounded",
    "Figs. 5b, c",
    "over the run",
    f"{PAPER_RUN}, hypothesis (a), each reading",
    "reproduction/runs/bsmc*.npz (signals W_norm, sigma_hat)",
    Across("cases", "reading", Flag("finite_and_complete", "finite over a complete run")),
    _cases(printed={"finite_and_complete": True}, consistent={"finite_and_complete": True}),
)
_claim(
    "bsmc-smoother",
    "BSMC's inputs chatter less than FTSMC's",
    "Fig. 6",
    "on both joints",
    f"{PAPER_RUN}, {WIN}, each measure (toolkit.metrics) and plant hypothesis",
    "audit/chattering.csv (audit item 'chattering, three measures')",
    Across("cases", "measure and plant hypothesis", Less("bsmc", "ftsmc", "BSMC", "FTSMC")),
    _cases(tv_a={"bsmc": [1, 1], "ftsmc": [2, 2]}, hf_a={"bsmc": [2.1, 1], "ftsmc": [1.8, 2]}),
)

# ---- robustness studies (robustness/maps.json): the guarantee beyond the paper's one start ----

for _law, _name in (("bsmc", "BSMC"), ("logblf", "The log-type BLF (Remark 1)")):
    _claim(
        f"{_law}-every-start",
        f"{_name} keeps |ξ_i| < 1 from every start inside the funnel (eq. 8 allows any |e(0)| < ρ(0))",
        "eq. 8, Theorem 1",
        "for every e(0) inside 0.95 ρ(0)",
        f"{NOMINAL}, Section 4's gains, 10 s",
        "robustness/maps.json (the nominal point of every mismatch axis: random draws)",
        Every("draws", "random starts", "uniform draws of e(0)"),
        {"draws": {"k": 0, "n": 100}},
    )
    _claim(
        f"{_law}-rarely-leaves",
        f"{_name} leaves the funnel from at most {P_TOL:.0%} of the starts inside it",
        "eq. 8, Theorem 1 (a weaker, probabilistic form)",
        "over e(0) uniform inside 0.95 ρ(0)",
        f"{NOMINAL}, Section 4's gains, 10 s",
        "robustness/maps.json (the nominal point of every mismatch axis)",
        Probability("draws", "<=", P_TOL, "P(leave)", f"choice: {P_TOL:.0%} tolerance"),
        {"draws": {"k": 0, "n": 200}},
    )
    _claim(
        f"{_law}-mismatch-matters",
        f"{_name}'s P(leave) changes along the plant-model mismatch axes",
        "toolkit finding",
        "at some mismatch point: its 95 % interval disjoint from the nominal's (pooled)",
        "plant link masses x0.7-1.3 and friction x0.5-2, controller at the nominal model M_n (pinned)",
        "robustness/maps.json (axes mass_upper, mass_forearm, friction; nominal pooled)",
        Bound("gap", ">", 0.0, "largest gap between a point's interval and the nominal's", why="> 0: disjoint"),
        {"gap": 0.05},
        show=(("where", "at", ""),),
    )
    _claim(
        f"{_law}-mismatch",
        f"{_name} leaves the funnel from at most {P_TOL:.0%} of the starts under plant-model mismatch",
        "toolkit finding (the paper claims robustness to uncertainty, Section 3)",
        "over e(0) uniform inside 0.95 ρ(0), at each mismatch point",
        "plant link masses x0.7-1.3 and friction x0.5-2, controller at the nominal model M_n (pinned)",
        "robustness/maps.json (axes mass_upper, mass_forearm, friction)",
        Across("cases", "mismatch point", Probability("draws", "<=", P_TOL, "P(leave)")),
        _cases(m2_x0_7={"draws": {"k": 30, "n": 60}}, m2_x1_3={"draws": {"k": 0, "n": 60}}),
    )
for _key, _name, _dom in (
    ("bsmc-every-start-search", "BSMC", "for every e(0) inside 0.95 ρ(0)"),
    ("logblf-every-start-search", "The log-type BLF (Remark 1)", "for every e(0) inside 0.95 ρ(0)"),
    ("logblf-mismatch-search", "The log-type BLF (Remark 1)", "for every e(0) inside 0.95 ρ(0) and m1, m2 x0.7-1.3"),
):
    _claim(
        _key,
        f"{_name} keeps |ξ_i| < 1 {_dom}: worst case searched",
        "eq. 8, Theorem 1",
        _dom,
        f"{NOMINAL} (plant masses on the domain), Section 4's gains, 10 s",
        f"falsify/{_key}/runs/ (the search's runs, a study store; scipy differential_evolution on "
        "r = 1 - max_t |ξ(t)|; worst case stored as a scenario and a record)",
        Every("points", "runs of the search", "differential evolution, the declared budget"),
        {"points": [{"point": "e(0) = (0.1, -0.1) rad", "robustness": 0.3}]},
    )
