"""The findings of the report page, decided by the claim machinery (toolkit.claims, the claims declared
in toolkit.claims_registry) from the analyses' JSON outputs and run records; nothing here writes a
verdict: it gathers each claim's evidence and asks the registry.

Evidence: ``results/reproduction/metrics.json`` and the run records (the paper's claims on its
experiment), ``results/audit/audit.json`` (every item carries the claims it decides with their
numbers; they are decided again here from the file), ``results/robustness/maps.json`` (the
probabilities, as counts), ``results/falsify/*/search.json`` (worst cases found by a search).

A finding is a dict: ``key``, ``claim``, ``where``, ``quantifier``, ``domain``, ``evidence``, ``rule``,
``verdict``, ``number`` (the numbers against the thresholds), ``sentence``, ``section`` (anchor on the
page) and ``source`` (the file it is decided from, relative to the results folder).
"""

from __future__ import annotations

import re

import numpy as np

from toolkit.claims import FAILS, HOLDS, UNDECIDED
from toolkit.claims import verdict_class as _vclass
from toolkit.claims_registry import REGISTRY, SKEW_TOL, decide_key
from toolkit.stats import fraction

__all__ = ["VERDICTS", "SKEW_TOL", "verdict_class", "reproduction_claims", "audit_claims", "robustness_claims"]

VERDICTS = (HOLDS, FAILS, "depends on", UNDECIDED)  # every verdict starts with one of these


def verdict_class(verdict: str) -> str:
    return _vclass(verdict)


def slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def _finding(key: str, numbers: dict, section: str, source: str, where: str | None = None) -> dict:
    f = decide_key(key, numbers).as_dict()
    f.update(section=section, source=source)
    if where:
        f["where"] = where
    return f


def decide_claim(key: str, numbers: dict) -> dict:
    """A registry claim decided on ``numbers`` (as a finding dict)."""
    return decide_key(key, numbers).as_dict()


def run_roles(metrics: dict, records: dict) -> dict:
    """{controller name: {run name: reading label}} from the records' meta (the metrics' names as
    fallback): which runs are the same law under another reading or form."""
    out: dict = {}
    for run in metrics.get("controllers", {}):
        meta = records[run].meta.get("controller", {}) if run in records else {}
        law = meta.get("name") or run
        reading = meta.get("reading") or meta.get("form") or meta.get("variant") or ""
        out.setdefault(law, {})[run] = reading or law
    return out


def _xi(j: dict, complete: bool) -> float | None:
    """max |xi| of a joint [1]; a run stopped at the barrier counts as >= 1."""
    x = j.get("max_abs_xi")
    return x if complete else max(1.0, x if x is not None else 1.0)


def reproduction_claims(metrics: dict, records: dict, src: str = "reproduction/metrics.json") -> list[dict]:
    """The paper's claims on its experiment, on hypothesis (a) from the reproduction (the audit
    decides the same claims under every hypothesis; :func:`merge` prefers those)."""
    roles = run_roles(metrics, records)
    c = metrics.get("controllers", {})
    complete = metrics.get("complete", {})
    joints = lambda run: c[run]["joints"]  # noqa: E731
    out = []
    bsmc, smc, ftsmc = roles.get("bsmc", {}), roles.get("smc", {}), roles.get("ftsmc", {})
    if bsmc:
        cases = {lab: {"max_abs_xi": [_xi(j, complete.get(r, True)) for j in joints(r)]} for r, lab in bsmc.items()}
        out.append(_finding("bsmc-funnel", {"cases": cases}, "fig-errors", src))
    for runs, key in ((smc, "smc-leaves"), (ftsmc, "ftsmc-leaves")):
        if runs:
            cases = {
                lab: {"violation_fraction": [j["violation_fraction"] for j in joints(r)]} for r, lab in runs.items()
            }
            out.append(_finding(key, {"cases": cases}, "fig-errors", src))
    if smc and ftsmc:
        r_s, r_f = next(iter(smc)), next(iter(ftsmc))
        key = "rms_error" if "rms_error" in joints(r_s)[0] else "rms_error_2_10"
        case = {"ftsmc": [j[key] for j in joints(r_f)], "smc": [j[key] for j in joints(r_s)]}
        out.append(_finding("ftsmc-better", {"cases": {"a": case}}, "fig-tracking", src))
    if bsmc:
        cases, shown = {}, {}
        for r, lab in bsmc.items():
            rec = records.get(r)
            if rec is None or "W_norm" not in rec.signals:
                continue
            W = np.asarray(rec.signals["W_norm"])
            S = np.asarray(rec.signals.get("sigma_hat", np.zeros_like(W)))
            ok = bool(complete.get(r, True) and np.all(np.isfinite(W)) and np.all(np.isfinite(S)))
            cases[lab] = {"finite_and_complete": ok}
            shown[lab] = (W.max(axis=0).tolist(), S.max(axis=0).tolist())
        if cases:
            f = _finding(
                "estimates-bounded", {"cases": cases}, "fig-adaptation", f"reproduction/runs/{next(iter(bsmc))}.npz"
            )
            f["number"] += "; " + "; ".join(
                f"{lab}: max ‖Ŵ‖ {np.round(w, 3).tolist()} (paper's axis 0-2), max σ̂ {np.round(s, 3).tolist()} rad/s² "
                "(paper's axis 0-1)"
                for lab, (w, s) in shown.items()
            )
            out.append(f)
    if bsmc and ftsmc:
        r_b, r_f = next(iter(bsmc)), next(iter(ftsmc))
        key = "chatter_tv_u" if "chatter_tv_u" in joints(r_f)[0] else "total_variation_u"
        case = {"bsmc": [j[key] for j in joints(r_b)], "ftsmc": [j[key] for j in joints(r_f)]}
        out.append(_finding("bsmc-smoother", {"cases": {f"{key} [N m], (a)": case}}, "fig-inputs", src))
    return out


def audit_claims(audit: dict, src: str = "audit/audit.json") -> list[dict]:
    """Every claim an audit item decides, decided again from the numbers the item stored."""
    out = []
    for it in audit.get("items", []):
        sid = f"audit-{slug(it['item'])}"
        for c in it.get("claims", []):
            if c.get("key") in REGISTRY:
                out.append(_finding(c["key"], c["numbers"], sid, src, where=f"audit item {it['item']}"))
    return out


def merge(paper: list[dict], audit: list[dict]) -> list[dict]:
    """The paper's claims, each replaced by the audit's decision of the same claim where the audit
    has it (more cases: every plant hypothesis or form), keeping the reproduction's section."""
    by = {c["key"]: c for c in audit}
    out = []
    for c in paper:
        a = by.get(c["key"])
        out.append(dict(a, section=c["section"], where=c["where"]) if a else c)
    return out


def robustness_claims(maps: dict, src: str = "robustness/maps.json") -> list[dict]:
    """The guarantee beyond the paper's one start (analyses/robustness.py): per barrier law, the
    draws that leave the funnel at the nominal plant (pooled over the mismatch axes' nominal
    points) and at each mismatch point, as counts."""
    out = []
    for law in ("bsmc", "logblf"):
        nominal = maps.get("nominal", {}).get(law)
        if not nominal:
            continue
        draws = {"k": int(nominal["k"]), "n": int(nominal["n"])}
        out.append(_finding(f"{law}-every-start", {"draws": draws}, "study-robustness", src))
        out.append(_finding(f"{law}-rarely-leaves", {"draws": draws}, "study-robustness", src))
        cases = {}
        for m in maps.values():
            if not isinstance(m, dict) or not m.get("mismatch") or "leave" not in m.get(law, {}):
                continue
            for v, fr in zip(m["values"], m[law]["leave"], strict=True):
                if fr and fr["n"] and not m.get("nominal_value") == v:
                    cases[f"{m['label']} = {v:g}"] = {"draws": {"k": fr["k"], "n": fr["n"]}}
        if cases:
            out.append(_finding(f"{law}-mismatch", {"cases": cases}, "study-robustness", src))
            nom = fraction(draws["k"], draws["n"])
            gaps = {}
            for c, d in cases.items():
                f = fraction(d["draws"]["k"], d["draws"]["n"])
                gaps[c] = max(f.lo - nom.hi, nom.lo - f.hi)
            where = max(gaps, key=gaps.get)
            out.append(
                _finding(f"{law}-mismatch-matters", {"gap": gaps[where], "where": where}, "study-robustness", src)
            )
    return out


def falsify_claims(searches: dict) -> list[dict]:
    """Universal claims decided by a search for their worst case ({source: search.json})."""
    out = []
    for src, s in searches.items():
        key = s.get("claim")
        if key in REGISTRY and "points" in s:
            f = _finding(key, {"points": s["points"]}, "study-falsify", src)
            f["number"] += f"; worst case replayable: {s.get('worst_scenario', '')}"
            out.append(f)
    return out
