"""The paper's claims and their verdicts for the report page, computed from the analyses' JSON
outputs and run records (never written by hand): ``results/reproduction/metrics.json`` (+ the run
records for the estimates and input levels) and ``results/audit/audit.json``.

A claim is a dict: ``key``, ``claim`` (what the paper says or assumes), ``where`` (in the paper),
``verdict`` (one of :data:`VERDICTS`), ``number`` (the number that decides it, plain text),
``detail`` (optional longer text), ``section`` (anchor on the page), ``source`` (the file it is
computed from, relative to the results folder).

The audit's items are matched by what they measured (their ``measured`` keys), not by their
titles; an item that carries its own ``status`` ("holds", "does not hold", "depends") keeps it; an
item no rule knows is listed with the verdict "stated in the audit" and the audit's sentence.
"""

from __future__ import annotations

import re

import numpy as np

HOLDS, FAILS, DEPENDS, STATED = "holds", "does not hold", "depends on the reading", "stated in the audit"
VERDICTS = (HOLDS, FAILS, DEPENDS, STATED)
SKEW_TOL = 1e-9  # kg m^2/s: max |N + N^T| counted as skew-symmetric (choice: float64 round-off level)


def slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def _over(values: dict) -> str:
    """Verdict over the readings of one law: {reading label: bool}."""
    v = list(values.values())
    if v and all(v):
        return HOLDS
    if not any(v):
        return FAILS
    return DEPENDS


def _g(x, digits=3) -> str:
    if x is None:
        return "–"
    if isinstance(x, (list, tuple)):
        return " / ".join(_g(v, digits) for v in x)
    return f"{float(x):.{digits}g}"


def run_roles(metrics: dict, records: dict) -> dict:
    """{controller name: {run name: reading label}} from the records' meta (the metrics' names as
    fallback): which runs are the same law under another reading or form."""
    out: dict = {}
    for run in metrics.get("controllers", {}):
        meta = records[run].meta.get("controller", {}) if run in records else {}
        law = meta.get("name") or run
        reading = meta.get("reading") or meta.get("form") or meta.get("variant") or ""
        label = metrics.get("variant", {}).get(run) or (f"{law} ({reading})" if reading else law)
        out.setdefault(law, {})[run] = label
    return out


def _rms_key(joint: dict) -> str | None:
    return next((k for k in ("rms_error", "rms_error_2_10") if k in joint), None)


def reproduction_claims(metrics: dict, records: dict, src: str = "reproduction/metrics.json") -> list[dict]:
    roles = run_roles(metrics, records)
    c = metrics.get("controllers", {})
    joints = lambda run: c[run]["joints"]  # noqa: E731
    complete = metrics.get("complete", {})
    out = []

    def add(key, claim, where, verdict, number, section, detail=""):
        out.append(
            dict(
                key=key,
                claim=claim,
                where=where,
                verdict=verdict,
                number=number,
                section=section,
                source=src,
                detail=detail,
            )
        )

    bsmc, smc, ftsmc = roles.get("bsmc", {}), roles.get("smc", {}), roles.get("ftsmc", {})
    if bsmc:
        inside = {lab: complete.get(r, True) and max(j["max_abs_xi"] for j in joints(r)) < 1 for r, lab in bsmc.items()}
        add(
            "bsmc-funnel",
            "BSMC keeps every tracking error inside its funnel, |e_i| < ρ_i(t), i.e. |ξ_i| < 1",
            "Figs. 4c, d, 5a",
            _over(inside),
            "; ".join(f"{lab}: max |ξ| = {_g([j['max_abs_xi'] for j in joints(r)])}" for r, lab in bsmc.items()),
            "fig-errors",
        )
    for runs, name in ((smc, "SMC"), (ftsmc, "FTSMC")):
        if not runs:
            continue
        out_ = {lab: any(j["violation_fraction"] > 0 for j in joints(r)) for r, lab in runs.items()}
        add(
            f"{name.lower()}-leaves",
            f"{name}'s errors leave the ±ρ funnel once it narrows",
            "Figs. 4c, d",
            _over(out_),
            "; ".join(
                f"{lab}: outside {_g([100 * j['violation_fraction'] for j in joints(r)])} % of the time, first at "
                f"{_g([j['first_violation_time'] for j in joints(r)])} s"
                for r, lab in runs.items()
            ),
            "fig-errors",
        )
    if smc and ftsmc:
        r_s, r_f = next(iter(smc)), next(iter(ftsmc))
        key = _rms_key(joints(r_s)[0])
        if key:
            a = [j[key] for j in joints(r_s)]
            b = [j[key] for j in joints(r_f)]
            ok = all(x is not None and y is not None and y < x for x, y in zip(a, b, strict=True))
            win = metrics.get("rms_window") or joints(r_s)[0].get("rms_window") or [2.0, 10.0]
            add(
                "ftsmc-better",
                "FTSMC's tracking improves slightly on SMC's",
                "Fig. 3 (text)",
                HOLDS if ok else FAILS,
                f"RMS e over {_g(win[0])}–{_g(win[1])} s: FTSMC {_g([1e3 * x for x in b])} mrad, "
                f"SMC {_g([1e3 * x for x in a])} mrad (joint 1 / 2)",
                "fig-tracking",
            )
    if bsmc:
        bounded, parts = {}, []
        for r, lab in bsmc.items():
            rec = records.get(r)
            if rec is None or "W_norm" not in rec.signals:
                continue
            W = np.asarray(rec.signals["W_norm"])
            S = np.asarray(rec.signals.get("sigma_hat", np.zeros_like(W)))
            bounded[lab] = bool(complete.get(r, True) and np.all(np.isfinite(W)) and np.all(np.isfinite(S)))
            parts.append(
                f"{lab}: max ‖Ŵ‖ = {_g(W.max(axis=0).tolist())} (paper's axis 0–2), "
                f"max σ̂ = {_g(S.max(axis=0).tolist())} rad/s² (paper's axis 0–1)"
            )
        if bounded:
            add(
                "estimates-bounded",
                "BSMC's estimates Ŵ_i and σ̂_i stay bounded",
                "Figs. 5b, c",
                _over(bounded),
                "; ".join(parts),
                "fig-adaptation",
                "Bounded over the run (finite, run complete); the magnitudes are compared with the paper's axes.",
            )
            out[-1]["source"] = f"reproduction/runs/{next(iter(bsmc))}.npz"  # the signals come from the record
    if bsmc and ftsmc:
        r_f = next(iter(ftsmc))
        # the windowed total variation (after the initial transient) when the metrics have it
        key = "chatter_tv_u" if "chatter_tv_u" in joints(r_f)[0] else "total_variation_u"
        win = metrics.get("rms_window") if key == "chatter_tv_u" else None
        tv_f = [j[key] for j in joints(r_f)]
        smoother = {lab: all(j[key] < f for j, f in zip(joints(r), tv_f, strict=True)) for r, lab in bsmc.items()}
        add(
            "bsmc-smoother",
            "BSMC's inputs chatter less than FTSMC's",
            "Fig. 6",
            _over(smoother),
            "total variation of u"
            + (f" over {_g(win[0])}–{_g(win[1])} s" if win else " over the run")
            + " (joint 1 / 2): "
            + "; ".join(f"{lab} {_g([j[key] for j in joints(r)])} N m" for r, lab in bsmc.items())
            + f"; FTSMC {_g(tv_f)} N m",
            "fig-inputs",
        )
    return out


# ---- audit items, matched by what they measured ----


def _skew(m):
    p = m["skew_residual_printed_kg_m2_s"]
    return (
        "The printed C of eq. 40 makes Ṁ − 2C skew-symmetric (assumed by the proof)",
        HOLDS if p <= SKEW_TOL else FAILS,
        f"max |N + Nᵀ| = {_g(p)} kg m²/s with the printed C, {_g(m.get('skew_residual_pinocchio_kg_m2_s'))} with "
        f"Pinocchio's (tolerance {SKEW_TOL:g})",
    )


def _fig6(m):
    med, ranges = m["median_abs_u_last_80pc_N_m"], m["fig6_range_N_m"]
    ok, parts = True, []
    for key, lim in ranges.items():
        for run in key.split("/"):
            if run in med:
                level = max(med[run])
                ok &= level <= lim
                parts.append(f"{run} {_g(level)} N m vs ±{_g(lim)}")
    return (
        "Fig. 6's input ranges (about ±3 N m SMC/FTSMC, ±1.5 N m BSMC) are joint torques of this arm",
        HOLDS if ok else FAILS,
        f"G1(q = 0) = {_g(m.get('G1_at_q0_N_m'))} N m; median |u| after the transient: " + ", ".join(parts),
    )


def _readings(m):
    p, c = m["max_abs_xi_printed"], m["max_abs_xi_consistent"]
    v = _over({"printed": max(p) < 1, "consistent": max(c) < 1})
    return (
        "BSMC's funnel guarantee does not hinge on the typos of eqs. 27–28 (factor 2, missing 1/(1 − ξ²))",
        v,
        f"max |ξ| printed {_g(p)}, Lyapunov-consistent {_g(c)}; the two differ by {_g(m.get('max_abs_dq_rad'))} rad "
        f"in q and {_g(m.get('max_abs_du_N_m'))} N m in u",
    )


def _varsigma(m):
    st = m["study"]
    ok = {s["varsigma_1_s"]: bool(s["complete"]) for s in st}
    v = _over(ok)
    return (
        "The guarantee holds for any boundary layer ς > 0 (continuous-time proof), also sampled at 1 kHz",
        "depends on the reading (ς, not in the paper)" if v == DEPENDS else v,
        f"stays inside for ς = {_g([k for k, x in ok.items() if x])} 1/s, leaves for "
        f"{_g([k for k, x in ok.items() if not x]) or 'none'} 1/s",
    )


def _ftsmc_signs(m):
    p, c = m["rms_error_last_80pc_printed_rad"], m["rms_error_last_80pc_consistent_rad"]
    ok = m.get("complete_printed", True) and all(x <= y for x, y in zip(p, c, strict=True))
    return (
        "FTSMC's law eq. 39 as printed (signs) tracks as well as the sign-consistent form",
        HOLDS if ok else FAILS,
        f"RMS e printed {_g([1e3 * x for x in p])} mrad vs consistent {_g([1e3 * x for x in c])} mrad",
    )


def _smc37(m):
    p, c = m["violation_fraction_printed"], m["violation_fraction_with_c_de"]
    v = _over({"printed": any(x > 0 for x in p), "with −c e'": any(x > 0 for x in c)})
    return (
        "SMC (eq. 37) leaves the funnel, in either form of eq. 37",
        v,
        f"time outside: printed {_g([100 * x for x in p])} %, with −c e' {_g([100 * x for x in c])} %",
    )


def _objective(m):
    n = m["adapted_parameters_per_joint"]
    return (
        "Section 3.1, objective (2): the design needs no parameter estimates or intelligent approximations",
        HOLDS if n == 0 else FAILS,
        f"{n} adapted parameters per joint (RBF weights and σ̂)",
    )


def _stickslip(m):
    s = min(m["min_slope_of_g_plus_sigma2_v_N_m_s_rad"])
    return (
        "Question (not the paper's claim): LuGre with Table 1 gives stick-slip under a steady drag",
        HOLDS if s <= 0 else FAILS,
        f"min slope of the steady friction g(v) + σ2 v: {_g(s)} N m s/rad (stick-slip needs < 0)",
    )


def _bursts(m):
    f = m["fraction_of_steps_with_du_over_5_N_m"]
    return (
        "BSMC's inputs are smooth",
        HOLDS if max(f) == 0 else FAILS,
        f"steps with |Δu| > 5 N m: {_g([100 * x for x in f])} % (joint 1 / 2)",
    )


def _logblf(m):
    x, b = m["max_abs_xi_logblf"], m.get("max_abs_xi_bsmc")
    ok = m.get("complete_logblf", True) and max(x) < 1
    return (
        "Remark 1: the log-type BLF of eq. 25 (refs. [13], [16]) also keeps the errors inside the funnel",
        HOLDS if ok else FAILS,
        f"max |ξ| log-BLF {_g(x)}, BSMC {_g(b)}; RMS e log-BLF {_g(m.get('rms_error_logblf_rad'))} rad, "
        f"peak |u| {_g(m.get('max_abs_u_logblf_N_m'))} N m",
    )


def _varsigma_choice(m):
    failing = m["failing_1_s"]
    tv = m.get("tv_2_10s_sum_N_m") or {}
    tried = sorted(float(k) for k in tv) if isinstance(tv, dict) else []
    v = FAILS if tried and len(failing) >= len(tried) else (HOLDS if not failing else DEPENDS)
    return (
        "The guarantee holds for any boundary layer ς > 0 (continuous-time proof), also sampled at 1 kHz",
        "depends on the reading (ς, not in the paper)" if v == DEPENDS else v,
        f"runs leave the funnel for ς = {_g(failing) if failing else 'none'} of {_g(tried) if tried else '?'} 1/s; "
        f"chosen ς = {_g(m.get('chosen_1_s'))} 1/s",
    )


def _bools(x):
    """x as a flat list of bools, or None when it is not made of bools only."""
    if isinstance(x, bool):
        return [x]
    if isinstance(x, list) and x and all(isinstance(v, bool) for v in x):
        return x
    return None


def _claims_by_reading(table: dict) -> dict:
    """{claim label: {reading: bool}} from {reading: {claim: bool | [bool per joint] | {sub: ...}}}."""
    out: dict = {}

    def walk(reading, d, prefix):
        for k, v in d.items():
            label = f"{prefix} {k}".strip()
            b = _bools(v)
            if b is not None:
                out.setdefault(label, {})[reading] = all(b)
            elif isinstance(v, dict):
                walk(reading, v, label)

    for reading, d in table.items():
        if isinstance(d, dict):
            walk(reading, d, "")
    return out


def _reading_tables(m) -> list:
    """Claims evaluated under several readings or hypotheses ({reading: {claim: bool}} in the item's
    numbers): one claim each, holding under every reading, none, or depending on the reading."""
    out = []
    for key, table in m.items():
        if not re.search(r"claim|verdict|better|holds", key):  # tables of claims, not of other booleans
            continue
        if not (isinstance(table, dict) and len(table) > 1 and all(isinstance(v, dict) for v in table.values())):
            continue
        for label, by in _claims_by_reading(table).items():
            if len(by) < 2:
                continue
            words = label.replace("_", " ")
            out.append(
                (
                    f"{words} ({key.replace('_', ' ')})",
                    _over(by),
                    "; ".join(f"{r}: {'yes' if ok else 'no'}" for r, ok in by.items()),
                )
            )
    return out


AUDIT_RULES = (  # (measured keys that identify the item, rule)
    ({"skew_residual_printed_kg_m2_s"}, _skew),
    ({"median_abs_u_last_80pc_N_m", "fig6_range_N_m"}, _fig6),
    ({"max_abs_xi_printed", "max_abs_xi_consistent"}, _readings),
    ({"study"}, _varsigma),
    ({"failing_1_s", "chosen_1_s"}, _varsigma_choice),
    ({"rms_error_last_80pc_printed_rad", "rms_error_last_80pc_consistent_rad"}, _ftsmc_signs),
    ({"violation_fraction_printed", "violation_fraction_with_c_de"}, _smc37),
    ({"adapted_parameters_per_joint"}, _objective),
    ({"min_slope_of_g_plus_sigma2_v_N_m_s_rad"}, _stickslip),
    ({"fraction_of_steps_with_du_over_5_N_m"}, _bursts),
    ({"max_abs_xi_logblf"}, _logblf),
)
_STATUS = {"holds": HOLDS, "does not hold": FAILS, "fails": FAILS, "depends": DEPENDS}


def audit_claims(audit: dict, src: str = "audit/audit.json") -> list[dict]:
    """One claim per audit item (several for an item whose numbers evaluate claims under several
    readings); see the module docstring for how the verdict is found."""
    out = []
    for item in audit.get("items", []):
        m = item.get("measured") or {}
        rule = next((r for keys, r in AUDIT_RULES if keys <= set(m)), None)
        found = []
        if rule is not None:
            try:
                found = [rule(m)]
            except (KeyError, TypeError, ValueError, IndexError):  # a changed item: fall back
                found = []
        if not found:
            found = _reading_tables(m)
        decided = bool(found)
        if not found:
            found = [(item.get("claim", ""), STATED, item.get("verdict", ""))]
        status = str(item.get("status", "")).lower()
        sid = f"audit-{slug(item['item'])}"
        for k, (claim, verdict, number) in enumerate(found):
            out.append(
                dict(
                    key=sid if k == 0 else f"{sid}-{k}",
                    claim=claim,
                    where=f"audit item {item['item']}",
                    verdict=_STATUS.get(status, verdict),
                    number=number,
                    detail=item.get("verdict", "") if decided else "",
                    section=sid,
                    source=src,
                )
            )
    return out


def verdict_class(verdict: str) -> str:
    if verdict.startswith(HOLDS):
        return "holds"
    if verdict.startswith(FAILS):
        return "fails"
    if verdict.startswith("depends"):
        return "depends"
    return "stated"


def robustness_claims(maps: dict, src: str = "robustness/maps.json") -> list[dict]:
    """The guarantee beyond the paper's one start: from the robustness studies (analyses/robustness.py),
    each barrier law's probability of leaving the funnel at the nominal plant (Table 1's forearm mass,
    friction x 1, 1 ms, no disturbance) with the initial error drawn inside 0.95 rho(0), and its worst
    point over the mismatch axes."""
    out = []
    axes = [a for a in ("forearm_mass", "friction", "period", "disturbance") if a in maps]
    nominal = {"forearm_mass": 3.59, "friction": 1.0, "period": 0.001, "disturbance": 0.0}
    for law in ("bsmc", "logblf"):
        nom, worst = [], (0.0, None, None)
        for a in axes:
            m = maps[a]
            if law not in m:
                continue
            for v, p in zip(m["values"], m[law]["p_leave"], strict=True):
                if p is None:
                    continue
                if abs(v - nominal[a]) <= 1e-9 * max(1.0, abs(v)):
                    nom.append(p)
                if p > worst[0]:
                    worst = (p, a, v)
        if not nom:
            continue
        n = maps.get("settings", {}).get("runs_per_point")
        p_nom = max(nom)
        where = f"; under mismatch, worst {worst[0]:.2f} at {worst[1]} = {_g(worst[2])}" if worst[1] else ""
        out.append(
            dict(
                key=f"{law}-every-start",
                claim=f"{law.upper() if law == 'bsmc' else 'The log-type BLF'} keeps |ξ_i| < 1 from every start inside "
                "the funnel (eq. 8 allows any |e(0)| < ρ(0)), not only the paper's",
                where="eq. 8, Theorem 1",
                verdict=HOLDS if p_nom == 0.0 else FAILS,
                number=f"P(leave the funnel) at the nominal plant {p_nom:.2f} ({n} draws of e(0) inside 0.95 ρ(0) "
                f"per point){where}",
                section="study-robustness",
                source=src,
                detail="",
            )
        )
    return out
