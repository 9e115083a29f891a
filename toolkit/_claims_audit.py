"""The claims the audit's items decide (toolkit.claims_registry)."""

from __future__ import annotations

from ._claims_common import (
    DROOP_GAP,
    PAPER_RUN,
    RATIO_TOL,
    RESIDUAL_TOL,
    SAMPLE_SHARE,
    SKEW_TOL,
    WIN,
    _cases,
    _claim,
    _xi1,
)
from .claims import Across, AllOf, Bound, Every, Flag, Less, Probability

# ---- the audit (audit/audit.json): each item's claims ----

_claim(
    "printed-c-skew",
    "The printed C of eq. 40 makes Ṁ − 2C skew-symmetric (assumed by the proof)",
    "eq. 40, Section 2",
    "at every state",
    "2000 random states of the bundled model",
    "audit item '10.1 printed C' (toolkit.consistency)",
    Bound("skew", "<=", SKEW_TOL, "max |N + Nᵀ|, printed C", "kg m²/s", why="float64 round-off level"),
    {"skew": 2.3},
    show=(("skew_pinocchio", "with Pinocchio's C", "kg m²/s"),),
)
_claim(
    "fig6-joint-torques",
    "Fig. 6's input axes (about ±3 N m SMC/FTSMC, ±1.5 N m BSMC) hold joint torques of this arm",
    "Fig. 6, Table 1",
    "for each law",
    f"{PAPER_RUN}, hypothesis (a), median |u| over t >= 2 s",
    "audit item '10.2 G1(0) vs Fig. 6'",
    Bound("ratio", "<=", 1.0, "median |u| / the axis' half-range, worst law"),
    {"ratio": 30.0},
    show=(("G1", "G1(q = 0)", "N m"),),
)
_claim(
    "bsmc-readings",
    "BSMC's funnel guarantee does not hinge on the typos of eqs. 27-28 (factor 2, missing 1/(1 − ξ²))",
    "eqs. 26-28",
    "for all t in the run",
    f"{PAPER_RUN}, hypothesis (a)",
    "audit item '7 factor 2 and (1 - xi^2)'",
    Across("cases", "reading", _xi1),
    _cases(printed={"max_abs_xi": [0.3, 0.3]}, consistent={"max_abs_xi": [0.3, 0.3]}),
)
_claim(
    "varsigma-any",
    "The guarantee holds for any boundary layer ς > 0 (continuous-time proof), also sampled at 1 kHz",
    "eq. 27, Theorem 1",
    "for every ς in the sweep 0.3-100 1/s",
    f"{PAPER_RUN}, BSMC as printed, 1 kHz",
    "audit/varsigma.json (the sweep); robustness 1 - max |ξ|",
    Every("sweep", "values of ς", "the audit's sweep"),
    {"sweep": [{"point": "ς = 0.3 1/s", "robustness": -0.1}, {"point": "ς = 5 1/s", "robustness": 0.7}]},
)
_claim(
    "varsigma-chosen-every-start",
    "At the chosen ς, BSMC keeps |ξ_i| < 1 from every start inside the funnel",
    "eq. 8, eq. 27",
    "for every e(0) inside 0.95 ρ(0)",
    "BSMC as printed at the ς the audit's criterion selects, hypothesis (a)",
    "audit/varsigma_robustness.json (random draws of e(0), batch engine)",
    Every("draws", "random starts", "uniform draws, seed 0"),
    {"draws": {"k": 22, "n": 40}},
)
_claim(
    "varsigma-criterion-default",
    "The ς the criterion selects is the toolkit's default",
    "toolkit finding (ς is not in the paper)",
    "the sweep's values",
    f"{PAPER_RUN}; criterion: audit_gains.CRITERION",
    "audit item 'varsigma chosen from evidence'",
    Flag("same", "chosen equals default"),
    {"same": True},
    show=(("chosen", "chosen", "1/s"), ("default", "default", "1/s")),
)
_claim(
    "ftsmc-printed-signs",
    "FTSMC's law eq. 39 as printed (signs) tracks as well as the sign-consistent form",
    "eq. 39",
    "on both joints",
    f"{PAPER_RUN}, RMS e {WIN}",
    "audit item '8 FTSMC signs'",
    AllOf(
        (
            Flag("complete", "the printed form's run completes"),
            Less("printed", "consistent", "printed", "consistent", "mrad", 1e3),
        )
    ),
    {"complete": False, "printed": [1.0, 1.0], "consistent": [0.01, 0.01]},
)
_claim(
    "objective-2",
    "Section 3.1, objective (2): the design needs no parameter estimates or intelligent approximations",
    "Section 3.1",
    "per joint",
    "the network design of the scenario (controller.rbf.grid)",
    "audit item '10.4 objective (2)'",
    Bound("adapted", "<=", 0, "adapted parameters per joint (grid² RBF weights + σ̂)"),
    {"adapted": 26},
)
_claim(
    "lugre-stick-slip",
    "Question (not the paper's claim): LuGre with Table 1 gives stick-slip under a steady drag",
    "Table 1, ref. [26]",
    "at some rate",
    "rates 1e-6 to 10 v_s",
    "audit item 'LuGre stick-slip'",
    Bound(
        "slope", "<", 0.0, "min slope of g(v) + σ2 v", "N m s/rad", agg="min", why="stick-slip needs a falling branch"
    ),
    {"slope": [9.0, 10.0]},
)
_claim(
    "bsmc-smooth",
    "BSMC's inputs are smooth: no step jumps by more than the threshold",
    "Fig. 6",
    "for every step in the window",
    f"{PAPER_RUN}, each jump threshold, window and plant hypothesis",
    "audit item 'sampled BSMC bursts'",
    Across("cases", "threshold, window and plant hypothesis", Every("steps", "steps", "every step of the run")),
    _cases(a_5Nm_t05={"steps": {"k": 0, "n": 9500}}, b_5Nm_t05={"steps": {"k": 44, "n": 9500}}),
)
_claim(
    "logblf-funnel",
    "Remark 1: the log-type BLF of eq. 25 (refs. [13], [16]) keeps the errors inside the funnel",
    "Remark 1, eq. 25",
    "for all t in the run",
    f"{PAPER_RUN}, hypothesis (a)",
    "audit item 'Remark 1 log-type BLF'",
    AllOf((Flag("complete", "run complete"), _xi1)),
    {"complete": True, "max_abs_xi": [0.25, 0.25]},
)
FIGURES = ("Fig. 3 (a, b)", "Fig. 4 (c, d)", "Fig. 5 (b)", "Fig. 5 (c)", "Fig. 6 (a)", "Fig. 6 (b)", "Fig. 6 (c)")
for _fig in FIGURES:
    _claim(
        "fit-" + _fig.lower().replace(" ", "").replace("(", "").replace(")", "").replace(",", ""),
        f"{_fig}'s printed axes hold the simulated curves",
        _fig,
        "for every curve of the figure",
        f"{PAPER_RUN}, the toolkit's choices for what the paper leaves open (no parameter fitted); inputs over "
        "t >= 2 s, the rest over the whole run",
        "audit/figure_fit_summary.csv (worst ratio measured extent / printed axis)",
        Across("cases", "plant hypothesis", Bound("ratio", "<=", 1.0, "worst extent / axis")),
        _cases(a={"ratio": 20.0}, b={"ratio": 0.8}),
    )
for _fig in (*FIGURES[:4], "Fig. 6 (a-c)"):
    _claim(
        "calibrated-fit-" + _fig.lower().replace(" ", "").replace("(", "").replace(")", "").replace(",", ""),
        f"Some parameters of each plant hypothesis' family put {_fig}'s curves on its printed axes (every curve "
        "inside, the widest filling at least half)",
        _fig,
        "for some parameters of the family: gravity scale 0.5-1.5 (hypothesis a), friction scale 0.25-4 (log), "
        "RBF grid 3-9 and width scale 0.25-4 (log), eta_f, eta_sigma scales 0.01-10 (log), one gear ratio N 1-100 "
        "on the inputs",
        f"{PAPER_RUN}; inputs over t >= 0.2 T (2 s of 10 s), the rest over the whole run; each plant hypothesis",
        "audit/figure_calibration_search.csv (audit_calibrate: differential evolution, the declared budget)",
        Across(
            "cases",
            "plant hypothesis",
            Bound("badness", "<=", 1.0, "least badness max(worst ratio, 0.5 / worst ratio) found"),
        ),
        _cases(a={"badness": 8.0}, b={"badness": 0.9}),
    )
_claim(
    "fit-fig6-gear",
    "Some gear ratio N in 1-100 (inputs read as u / N) puts Fig. 6 (a)-(c) on their printed axes at once, each "
    "panel's widest curve filling at least half its axis",
    "Figs. 2, 6",
    "for the best N of the range (log grid of 2001 values)",
    f"{PAPER_RUN}; inputs over t >= 2 s; each plant hypothesis",
    "audit/figure_calibration.csv (audit_hypotheses.calibrate_fig6)",
    Across(
        "cases",
        "plant hypothesis",
        AllOf(
            (
                Bound("worst", "<=", 1.0, "worst extent / axis at the best N"),
                Bound("fill", ">=", 0.5, "least panel fill at the best N", why="choice: half the axis"),
            )
        ),
    ),
    _cases(a={"worst": 2.2, "fill": 0.45, "N": 19.0}, b={"worst": 3.2, "fill": 0.21, "N": 6.6}),
    show=(),
)
_claim(
    "funnel-claims-by-hypothesis",
    "The paper's funnel claims (BSMC inside, SMC and FTSMC leave) hold together",
    "Figs. 4c, d, 5a",
    "on the paper's run",
    f"{PAPER_RUN}, each plant hypothesis",
    "audit item 'plant hypotheses vs Figs. 3-6'",
    Across(
        "cases",
        "plant hypothesis",
        AllOf(
            (Flag("bsmc_inside", "BSMC inside"), Flag("smc_leaves", "SMC leaves"), Flag("ftsmc_leaves", "FTSMC leaves"))
        ),
    ),
    _cases(a={"bsmc_inside": True, "smc_leaves": True, "ftsmc_leaves": True}),
)
_claim(
    "motor-one-ratio",
    "One gear ratio N maps every law's inputs of hypothesis (a) onto Fig. 6's axes",
    "Fig. 2, Fig. 6",
    "for SMC, FTSMC and BSMC at once",
    f"{PAPER_RUN}, hypothesis (a), max |u1| over t >= 2 s",
    "audit item '(d) motor-side hypothesis'",
    Bound("spread", "<=", RATIO_TOL, "max N / min N over the laws", why="choice: one gear within 25 %"),
    {"spread": 2.0},
    show=(("N", "N per law (SMC, FTSMC, BSMC)", ""),),
)
_claim(
    "motor-two-sided",
    "A pure scale u / N of hypothesis (a)'s u1 gives Fig. 6's two-sided axes",
    "Fig. 6",
    "for each law",
    f"{PAPER_RUN}, hypothesis (a), t >= 2 s",
    "audit item '(d) motor-side hypothesis'",
    Flag("two_sided", "u1 takes both signs for every law"),
    {"two_sided": False},
)
_claim(
    "ftsmc-droop-static",
    "FTSMC's mean error is the static gravity balance of eq. 39 (no σ̂ term; Ŵ slow)",
    "eq. 39 (toolkit finding)",
    "on both joints",
    f"{PAPER_RUN}, hypothesis (a), mean e {WIN}",
    "audit item 'FTSMC droop (Fig. 3)'",
    Bound("gap", "<=", DROOP_GAP, "|predicted − measured| / |measured|", why=f"choice: within {DROOP_GAP:.0%}"),
    {"gap": [0.1, 0.1]},
)
_claim(
    "ftsmc-droop-gravity",
    "Without gravity (hypothesis b) FTSMC's mean error falls below a tenth of its value under (a)",
    "eq. 39 (toolkit finding)",
    "on both joints",
    f"{PAPER_RUN}, mean e {WIN}",
    "audit item 'FTSMC droop (Fig. 3)'",
    Bound("ratio", "<=", 0.1, "|mean e (b)| / |mean e (a)|"),
    {"ratio": [0.01, 0.01]},
)
_claim(
    "gain-readings",
    "With Section 4's gains BSMC stays inside the funnel while SMC and FTSMC leave it on both links",
    "Section 4, Figs. 4c, d, 5a",
    "on the paper's run",
    f"{PAPER_RUN}, hypothesis (a), each reading of the garbled gain list",
    "audit/gain_readings.csv",
    Across(
        "cases",
        "gain reading",
        AllOf(
            (
                Flag("bsmc_inside", "BSMC inside"),
                Flag("smc_leaves", "SMC leaves on both"),
                Flag("ftsmc_leaves", "FTSMC leaves on both"),
            )
        ),
    ),
    _cases(toolkit={"bsmc_inside": True, "smc_leaves": True, "ftsmc_leaves": False}),
)
_claim(
    "gain-rules-stiffness",
    "The toolkit's SMC and FTSMC gain rules compare the laws at BSMC's stiffness k c",
    "toolkit choice (no SMC/FTSMC gains in the paper)",
    "per joint",
    "the gain rules of toolkit/controllers/smc.py, ftsmc.py",
    "audit item 'SMC and FTSMC gain rules'",
    Bound("rel", "<=", 1e-9, "max |K1 − k c| / (k c)"),
    {"rel": 0.0},
)
_claim(
    "v24-known-model",
    "Eq. 31's bound on V_s = ½ s²/(1 − ξ²) (eq. 24 with W̃ = σ̃ = 0) and eq. 34's envelope hold along the "
    "known-model law of eq. 20 (an oracle, not BSMC's proof of eqs. 30-34)",
    "eqs. 20-21, 24, 31, 34",
    "at every sample with |s| above the sampled chatter band",
    "the known-model law eq. 20, no friction, 10 kHz, 0.5 s, the paper's start",
    "audit/theory_known_model.json (audit item 'V of eq. 24 with the known model')",
    AllOf(
        (
            Bound("frac", "<=", 0.0, "share of samples with V' above eq. 31's bound (> 5 %)", "%", scale=100.0),
            Bound("ratio", "<=", 1.0 + 1e-9, "max V / eq. 34's envelope"),
        )
    ),
    {"frac": [0.0, 0.0], "ratio": [0.9, 0.9]},
)
_BSMC_V = (
    "BSMC (eqs. 27-29) on the paper's scenario, 1 kHz, 10 s; V of eq. 24 with the least-squares W* along the "
    "reference; sigma* the fit's largest residual (the toolkit's reading) or the largest |eps| along the run "
    "(alternative); C, mu of eqs. 31-33 as the toolkit reads them (toolkit.lyapunov)"
)
_SHARE = f"choice: {SAMPLE_SHARE:.0%} of the samples"
_claim(
    "eq33-bsmc",
    "V' <= -C V + mu (eq. 33) holds along BSMC's runs",
    "eq. 33",
    "at the interior samples of the run (V' by central differences)",
    _BSMC_V,
    "audit/eq33_bsmc.csv (audit item 'V of eq. 24 along BSMC')",
    Across(
        "cases",
        "reading, sigma* and window",
        Probability("holds", ">=", SAMPLE_SHARE, "share of samples with V' <= -C V + mu", _SHARE),
    ),
    {
        "cases": {
            "printed, sigma* of the fit, 0-10 s": {"holds": {"k": 9610, "n": 9998}},
            "printed, sigma* of the fit, 2-10 s": {"holds": {"k": 7999, "n": 7999}},
        }
    },
)
_claim(
    "eq31-bsmc",
    "V' <= -sum c s²/(1 - ξ²) - sum η'_f W̃ᵀW̃/2 - sum η'_σ σ̃²/2 + mu (eq. 31) holds along BSMC's runs",
    "eq. 31",
    "at the interior samples of the run (V' by central differences)",
    _BSMC_V,
    "audit/eq33_bsmc.csv (audit item 'V of eq. 24 along BSMC')",
    Across(
        "cases",
        "reading, sigma* and window",
        Probability("holds", ">=", SAMPLE_SHARE, "share of samples with V' below eq. 31's bound", _SHARE),
    ),
    {
        "cases": {
            "printed, sigma* of the fit, 0-10 s": {"holds": {"k": 9470, "n": 9998}},
            "printed, sigma* of the fit, 2-10 s": {"holds": {"k": 7999, "n": 7999}},
        }
    },
)
_claim(
    "eq30-bsmc",
    "The three inequalities of eq. 30 hold along BSMC's runs",
    "eq. 30",
    "at every interior sample and joint",
    _BSMC_V + "; eq. 30's first inequality in the toolkit's reading",
    "audit/eq33_bsmc.csv (audit item 'V of eq. 24 along BSMC')",
    Across("cases", "reading and sigma*", Every("samples", "samples", "every interior sample of the run")),
    {"cases": {"printed, sigma* of the fit": {"samples": {"k": 0, "n": 9998}}}},
)
_claim(
    "eq34-bsmc",
    "V(t) <= (V(0) - mu/C) exp(-C t) + mu/C (eq. 34) holds along BSMC's runs",
    "eq. 34",
    "at every sample of the run",
    _BSMC_V,
    "audit/eq33_bsmc.csv (audit item 'V of eq. 24 along BSMC')",
    Across("cases", "reading and sigma*", Every("samples", "samples", "every sample of the run")),
    {
        "cases": {
            "printed, sigma* of the fit": {"samples": {"k": 460, "n": 10000}},
            "printed, sigma* of the run": {"samples": {"k": 0, "n": 10000}},
        }
    },
)
_claim(
    "v25-logblf",
    "V' <= -k1 e²/D - k2 z2² holds along the log-type BLF law with the known model",
    "Remark 1, eq. 25",
    "at every sample used",
    "law logblf (estimate exact), no friction, 10 kHz, 0.5 s",
    "audit item 'V of eq. 25 (log-type BLF) with the known model'",
    Bound("frac", "<=", 0.0, "share of samples with V' above the bound (> 5 %)", "%", scale=100.0),
    {"frac": [0.0, 0.0]},
)
_claim(
    "eq32",
    "Eq. 32's conditions (c_i = C_i, η'_f = 2C_i, η'_σ = 2C_i) hold for Section 4's gains",
    "eq. 32",
    "per joint",
    "Section 4's gains",
    "audit item 'eq. 32 for Section 4's gains' (toolkit.theory.eq32)",
    Across("cases", "reading of c", Flag("all_hold", "every condition of eq. 32")),
    _cases(reaching={"all_hold": False}, slope={"all_hold": False}),
)
_claim(
    "network-residual",
    "F_Λ = W*ᵀΦ + ε with a small residual ε (eqs. 13-15) for the toolkit's network",
    "eqs. 13-15, 22",
    "along the reference (e = 0)",
    "the toolkit's RBF design (5 x 5 lattice), least-squares W*",
    "audit/network_fit.csv",
    Across(
        "cases",
        "plant hypothesis",
        Bound("rel", "<=", RESIDUAL_TOL, "ε_RMS / F_Λ RMS", why=f"choice: {RESIDUAL_TOL:.0%}"),
    ),
    _cases(a={"rel": [0.01, 0.02]}, b={"rel": [0.2, 0.01]}),
)
_claim(
    "eq41-clauses",
    "Eq. 41's clauses on the sign of e(0) select different funnels for the paper's start",
    "eq. 41",
    "per joint",
    "the paper's start",
    "audit item 'eq. 41 clauses on sign e(0)'",
    Flag("different", "the two printed funnels differ"),
    {"different": False},
)
for _key, _st, _ev, _lab in (
    ("provenance", "Every value of the paper scenario says where it comes from", "audit item 'provenance'", "values"),
    ("figure-files", "Each reproduced figure is present and spans 0-10 s", "audit item 'figure files'", "figures"),
    (
        "readings-doc",
        "toolkit/PAPER.md states every reading the toolkit makes, with its alternative",
        "audit item 'readings and corrections document' (a pattern per reading)",
        "readings",
    ),
):
    _claim(
        _key,
        _st,
        "toolkit finding",
        f"for every one of the {_lab}",
        "the reproduction's records and the shipped toolkit/PAPER.md",
        _ev,
        Every("points", _lab, "the declared list"),
        {"points": [{"point": "q'(0)", "robustness": 1.0}]},
    )
_claim(
    "smc-label",
    "The recorded SMC law is labelled eq. 35 (the paper's label)",
    "eq. 35",
    "in the reproduction's record",
    "the SMC run's meta",
    "audit item 'equation numbering of SMC and FTSMC'",
    Flag("ok", "label uses eq. 35"),
    {"ok": True},
)

_claim(
    "model-check",
    "Pinocchio's M, C q', G equal the closed form (eq. 40) and its own identities, and the printed C differs",
    "eq. 40, Section 2",
    "at every sampled state, for every row of the check",
    "random states of the bundled model (analyses/model_check.py)",
    "model_check/consistency.json; each row's margin to its tolerance (analyses/_report_data.py)",
    Every("points", "rows of the model check", "the check's rows"),
    {"points": [{"point": "M vs eq. 40", "robustness": 0.9}]},
)
