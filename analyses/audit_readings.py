"""Every reading stated: eq. 41's clauses on the sign of e(0), the equation numbering
of the comparison laws, provenance of q'(0), z(0) and F_d in the records, the figure files, and
the section of toolkit/PAPER.md that lists every reading and correction (§13)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from audit_common import Context, fmt, item

from toolkit.scenario import paper_scenario
from toolkit.spec import plain

ROOT = Path(__file__).resolve().parents[1]
READINGS_DOC = "toolkit/PAPER.md"
READINGS_SECTION = "## 13. Readings and corrections"
FIGURE_FILES = {  # file stem: the figure it reproduces
    "fig3_tracking_smc_ftsmc": "Fig. 3 (a, b)",
    "fig4ab_tracking_bsmc": "Fig. 4 (a, b)",
    "fig4cd_errors": "Fig. 4 (c, d)",
    "fig5a_xi": "Fig. 5 (a)",
    "fig5bc_adaptation": "Fig. 5 (b, c)",
    "fig6_inputs": "Fig. 6 (a-c)",
}


def item_eq41_clauses(ctx: Context) -> dict:
    """Eq. 41 prints rho_1 "if e_1(0) < 0" and rho_2 "if e_2(0) >= 0"."""
    sc = paper_scenario("bsmc")
    q0 = np.array(plain(sc.initial.q))
    qd0 = np.array(plain(sc.reference.offset))  # q_d(0) = offset + A sin(0)
    e0 = q0 - qd0
    holds = [bool(e0[0] < 0), bool(e0[1] >= 0)]
    r0, rs, a = sc.funnel.arrays()
    same = bool(np.allclose(r0, r0[0]) and np.allclose(rs, rs[0]) and np.allclose(a, a[0]))
    return item(
        "eq. 41 clauses on sign e(0)",
        "eq. 41: rho_1 = (0.2 - 0.005) e^(-4t) + 0.005 if e_1(0) < 0; rho_2 = the same if e_2(0) >= 0",
        {"e0_rad": e0, "clauses_hold": holds, "same_rho_on_both_joints": same},
        f"e(0) = {fmt(e0, 3)} rad; clauses satisfied: {holds}; the clauses are those of an asymmetric "
        "prescribed-performance bound (-delta rho < e < rho for e(0) >= 0, mirrored for e(0) < 0), while the BLF "
        "of eq. 24 bounds |xi| < 1 symmetrically",
        claims=[("eq41-clauses", {"different": not same})],
    )


def item_provenance(ctx: Context) -> dict:
    """q'(0), z(0), F_d carry provenance in every record of the reproduction."""
    found = {}
    for name, rec in ctx.runs.items():
        sc = rec.meta.get("scenario") or {}
        init, dist = sc.get("initial", {}), sc.get("plant", {}).get("disturbance", {})
        found[name] = {
            "dq0": (init.get("dq") or {}).get("source"),
            "z0": (init.get("z") or {}).get("source"),
            "F_d": (dist.get("constant") or {}).get("source"),
        }
    pts = [
        {
            "point": f"{v} of {name}",
            "robustness": 1.0 if isinstance(src, str) and src.split(":")[0] in ("paper", "reading", "choice") else -1.0,
        }
        for name, f in found.items()
        for v, src in f.items()
    ]
    ex = found.get("bsmc", {})
    return item(
        "provenance of q'(0), z(0), F_d",
        "every value of the paper scenario says where it comes from",
        {"sources": found},
        f"q'(0) '{ex.get('dq0')}', z(0) '{ex.get('z0')}', F_d '{ex.get('F_d')}'",
        claims=[("provenance", {"points": pts})],
    )


def item_labels(ctx: Context) -> dict:
    """The comparison laws' equation numbers: the paper's own labels are followed."""
    laws = {n: r.meta["controller"].get("law", "") for n, r in ctx.runs.items()}
    smc_ok = "eq. 35" in laws.get("smc", "")
    return item(
        "equation numbering of SMC and FTSMC",
        "the paper labels the SMC law (35), the FTSMC surface (36), its reaching law (37), the model-based FTSMC "
        "(38) and the RBF FTSMC (39), but its text calls the SMC '(33)' and the FTSMC '(38)'",
        {"recorded_law_labels": laws},
        "the toolkit follows the printed labels: SMC eq. 35, reaching law eq. 37, RBF FTSMC eq. 39 (the text's "
        "'(33)' points at the Lyapunov bound eq. 33)",
        claims=[("smc-label", {"ok": smc_ok})],
    )


def item_figure_files(ctx: Context) -> dict:
    """Figure files named after the figure they reproduce, each from t = 0 to the run's end."""
    have = {stem: (ctx.repro / f"{stem}.png").is_file() for stem in FIGURE_FILES}
    spans = {n: [float(r.t[0]), float(r.t[-1])] for n, r in ctx.runs.items()}
    full = min(v[0] for v in spans.values()) == 0.0 and max(v[1] for v in spans.values()) >= 10.0
    pts = [{"point": f"{s}.png ({f})", "robustness": 1.0 if have[s] else -1.0} for s, f in FIGURE_FILES.items()]
    pts.append({"point": "runs span 0-10 s", "robustness": 1.0 if full else -1.0})
    return item(
        "figure files",
        "each reproduced figure is named after the paper's figure and spans the same time (0-10 s)",
        {"files": {s: {"figure": f, "present": have[s]} for s, f in FIGURE_FILES.items()}, "run_spans_s": spans},
        f"runs span {min(v[0] for v in spans.values()):g}-{max(v[1] for v in spans.values()):g} s",
        claims=[("figure-files", {"points": pts})],
    )


def readings_section() -> str | None:
    """The text of toolkit/PAPER.md's "Readings and corrections" section (None if missing)."""
    doc = ROOT / READINGS_DOC
    if not doc.is_file():
        return None
    text = doc.read_text(encoding="utf-8")
    if READINGS_SECTION not in text:
        return None
    sec = text[text.index(READINGS_SECTION) :]
    nxt = sec.find("\n## ", 1)
    return sec if nxt < 0 else sec[: nxt + 1]


# reading: a pattern its row in PAPER.md §13 carries (each such row names the alternative and its effect)
REQUIRED_READINGS = {
    "g not given (eq. 40)": r"\| eq\. 40 \| g not given",
    "Fig. 6's window t >= 2 s": r"t >= 2 s",
    "eq. 31's gamma_i |s_i| term and the undefined k_i in mu": r"\| eq\. 31 \|",
    "eq. 30's garbled inequality": r"\| eq\. 30 \|",
    "'time derivative of (10)' (it is (9))": r"time derivative of \(10\)",
    "'Considering (5), (17) can be written' (eq. 17 read as s')": r"Considering \(5\)",
    "where the Delta M_i^-1 u part of eq. 26 goes for BSMC": r"Delta M",
    "c_i of eq. 35 read as the reaching gain": r"\| eq\. 35 \| c_i",
    "FTSMC's W^ regressor and its dropped 1/(beta gamma |e'|^(gamma-1)) factor": r"regressor",
}


def item_readings_doc(ctx: Context) -> dict:
    """Each reading of :data:`REQUIRED_READINGS` has a row in PAPER.md §13 that names its alternative
    and its effect."""
    import re

    sec = readings_section() or ""
    rows = [ln for ln in sec.splitlines() if ln.startswith(("| eq", "| Section", "| Fig"))]
    pts = []
    for name, pat in REQUIRED_READINGS.items():
        row = next((r for r in rows if re.search(pat, r)), None)
        ok = row is not None and "alternative" in row and "effect" in row
        pts.append({"point": name, "robustness": 1.0 if ok else -1.0})
    readme = (ROOT / "README.md").read_text(encoding="utf-8") if (ROOT / "README.md").is_file() else ""
    pts.append({"point": "linked from README.md", "robustness": 1.0 if READINGS_DOC in readme else -1.0})
    return item(
        "readings and corrections document",
        "a document in the repository states every reading and correction, with the equation number, the "
        "alternative and its effect",
        {"path": READINGS_DOC, "section": READINGS_SECTION, "rows": len(rows), "readings": pts},
        f"{READINGS_DOC} '{READINGS_SECTION[3:]}': {len(rows)} rows; copied to results/audit/READINGS.md",
        claims=[("readings-doc", {"points": pts})],
    )


def variants(ctx: Context) -> list:
    """This module's items make no runs."""
    return []


ITEMS = (item_eq41_clauses, item_provenance, item_labels, item_figure_files, item_readings_doc)
