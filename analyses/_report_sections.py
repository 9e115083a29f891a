"""The report's sections on the paper (private to ``analyses/report.py``): the reproduction beside the
paper's figures, the replay, and the audit. Each reads the files one analysis wrote and returns its
HTML ("" when the files are missing)."""

from __future__ import annotations

import json
from pathlib import Path

import _report_claims as claims_mod
from _report_html import Page, _badge, _esc, _fmt, _json, _table

from toolkit.io import write_text

REPLAY_RUNS = ("smc", "ftsmc", "bsmc")  # the paper's three controllers (Figs. 3-6)


# What the paper's figures show (PAPER.md §11: axes read off the paper's text layer; claims from its text),
# matched to the reproduction's figures by the words in their file names (first match wins)
PAPER_FIGURES = (
    (
        ("tracking", "bsmc"),
        "fig-tracking-bsmc",
        "Fig. 4 (a), (b): q_1, q_2 of BSMC against q_d, axis ±0.15 rad.",
        [],
    ),
    (
        ("tracking",),
        "fig-tracking",
        "Fig. 3 (a), (b): q_1, q_2 of SMC (dashed) and FTSMC (solid) against q_d, axis ±0.15 rad. Claim: FTSMC "
        "tracks slightly better than SMC.",
        ["ftsmc-better"],
    ),
    (
        ("error",),
        "fig-errors",
        "Fig. 4 (c), (d): e_1, e_2 of SMC, FTSMC, BSMC with ±ρ_i(t) from t = 0, axis ±0.25 rad. Claim: SMC and "
        "FTSMC leave the funnel once it narrows, BSMC stays inside.",
        ["bsmc-funnel", "smc-leaves", "ftsmc-leaves"],
    ),
    (
        ("xi",),
        "fig-xi",
        "Fig. 5 (a): |ξ_1| (solid), |ξ_2| (dashed) of BSMC, axis 0 to 1.2. Claim: |ξ_i| < 1.",
        ["bsmc-funnel"],
    ),
    (
        ("adaptation",),
        "fig-adaptation",
        "Fig. 5 (b), (c): Ŵ_f1, Ŵ_f2 (axis 0 to 2.0) and σ̂_1, σ̂_2 (axis 0 to 1.0). Claim: the estimates stay bounded.",
        ["estimates-bounded"],
    ),
    (
        ("input",),
        "fig-inputs",
        "Fig. 6: u_1, u_2 of SMC and FTSMC (axes −2 to 3 and −3 to 2 N m) and of BSMC (±1.5 N m). Claim: BSMC's "
        "inputs are smoother than FTSMC's.",
        ["bsmc-smoother"],
    ),
)


METRIC_HEADERS = {  # metrics.json key -> (header with unit, scale)
    "max_abs_xi": ("max |ξ| [-]", 1.0),
    "violation_fraction": ("samples outside the funnel, k/n = share [95 % Wilson]", 1.0),
    "first_violation_time": ("first exit [s]", 1.0),
    "rms_error": ("RMS e over {win} [mrad]", 1e3),
    "rms_error_2_10": ("RMS e over 2–10 s [mrad]", 1e3),
    "max_abs_u": ("max |u| [N m]", 1.0),
    "total_variation_u": ("total variation of u [N m]", 1.0),
    "final_W_norm": ("final ‖Ŵ‖ [-]", 1.0),
    "final_sigma_hat": ("final σ̂ [rad/s²]", 1.0),
    "chatter_tv_u": ("total variation of u over {win} [N m]", 1.0),
    "chatter_hf_rms_u": ("high-frequency RMS of u [N m]", 1.0),
    "chatter_jump_fraction": ("steps over {win} with |Δu| > 1 N m, k/n = share [95 % Wilson]", 1.0),
}


COUNTED = ("violation_fraction", "chatter_jump_fraction")  # shares shown with their count and interval


def _header(key: str, unit: str) -> str:
    """A metric without a header of its own: its name in words and the unit before any explanation."""
    short = unit.split(" (", 1)[0].strip()
    return f"{key.replace('_', ' ')} [{'-' if short in ('1', '') else short}]"


def _our_ranges(anchor: str, stem: str, records: dict) -> str:
    """The reproduction's ranges of what a figure draws, to set beside the paper's axes (from the records
    of the runs the figure's name lists, else of all runs)."""
    import numpy as np

    named = {n: r for n, r in records.items() if n in stem.split("_")}
    runs = named or records
    if not runs:
        return ""
    lim = lambda x: f"[{np.min(x):.3g}, {np.max(x):.3g}]"  # noqa: E731
    if anchor.startswith("fig-tracking"):
        return "; ".join(
            f"{n}: " + ", ".join(f"q{i + 1} ∈ {lim(r.q[:, i])}" for i in range(r.q.shape[1])) + " rad"
            for n, r in runs.items()
        )
    if anchor == "fig-errors":
        return "max |e| [mrad] over the run: " + "; ".join(
            f"{n} " + " / ".join(f"{1e3 * v:.3g}" for v in np.abs(r.q - r.q_des).max(axis=0)) for n, r in runs.items()
        )
    if anchor == "fig-inputs":
        out = []
        for n, r in runs.items():
            late = r.u[r.t[:-1] >= 0.2 * r.t[-1]]
            if len(late):
                out.append(f"{n}: " + ", ".join(f"u{i + 1} ∈ {lim(late[:, i])}" for i in range(late.shape[1])))
        return "over t ≥ 20 % of the run [N m]: " + "; ".join(out) if out else ""
    return ""


def _counted(key: str, value, rec) -> str:
    """A share of samples or steps as k/n = p [95 % Wilson] (n from the run's record)."""
    from toolkit.metrics import rms_window
    from toolkit.stats import fraction

    if value is None or rec is None:
        return _fmt(value)
    if key == "violation_fraction":
        n = len(rec.t)
    else:
        lo, hi = rms_window(rec)
        n = max(int(((rec.t[: len(rec.u)] >= lo - 1e-12) & (rec.t[: len(rec.u)] <= hi + 1e-12)).sum()) - 1, 0)
    return _esc(fraction(round(value * n), n).text())


def reproduction_section(page: Page, metrics: dict, records: dict, claims: list[dict]) -> str:
    roles = claims_mod.run_roles(metrics, records)
    label = {r: lab for law in roles.values() for r, lab in law.items()}
    win = metrics.get("rms_window")
    keys = [k for k in metrics.get("units", {})]
    header = ["run (law, reading)", "joint"]
    scales = []
    for k in keys:
        h, s = METRIC_HEADERS.get(k, (_header(k, metrics["units"][k]), 1.0))
        header.append(_esc(h.format(win=f"{win[0]:g}–{win[1]:g} s" if win else "the window")))
        scales.append(s)
    header.append("inside the funnel")
    rows = []
    for run, c in metrics.get("controllers", {}).items():
        for i, j in enumerate(c["joints"]):
            inside = j.get("max_abs_xi", 2) < 1
            rows.append(
                [
                    f"<b>{_esc(run)}</b><br><span class='src'>{_esc(label.get(run, run))}</span>",
                    _esc(metrics["joints"][i]),
                ]
                + [
                    _counted(k, j.get(k), records.get(run)) if k in COUNTED else _fmt(j.get(k), s)
                    for k, s in zip(keys, scales, strict=True)
                ]
                + [f'<span class="{"pass" if inside else "fail"}">{"yes" if inside else "no"}</span>']
            )
    by_key = {c["key"]: c for c in claims}
    parts = [
        '<section id="reproduction"><h2>Reproduction of Figs. 3–6</h2>',
        "<p>The paper's experiment (Section 4): q_d = 0.1 sin(2.5132 t) rad, q(0) = (−0.05, 0.05) rad, funnel of "
        "eq. 41, 1 kHz. Runs of the same law under another reading of the paper are listed apart (e.g. "
        "<i>bsmc_consistent</i>: BSMC with the Lyapunov-consistent reading of eqs. 27–28, PAPER.md §7). "
        "Every parameter of every run is in <a href='#parameters'>Parameters</a>. A share of samples or steps is "
        "shown as k/n = share [95 % Wilson interval]; the interval treats the samples as independent draws, which "
        "successive samples of one run are not, so it understates the uncertainty of a time share.</p>",
        '<div class="wide">' + _table(header, rows, numeric=set(range(2, 2 + len(keys)))) + "</div>",
        "<details><summary>what each column measures (metrics.json's units)</summary><ul>"
        + "".join(f"<li><code>{_esc(k)}</code>: {_esc(v)}</li>" for k, v in metrics.get("units", {}).items())
        + "</ul></details>",
        page.sources("reproduction/metrics.csv", "reproduction/metrics.json")
        + '<p class="src">runs: '
        + " · ".join(page.link(f"reproduction/runs/{r}.npz") for r in metrics.get("controllers", {}))
        + "</p>",
    ]
    used = set()
    for png in sorted((page.results / "reproduction").glob("*.png")):
        stem = png.stem
        match = next((f for f in PAPER_FIGURES if all(w in stem for w in f[0]) and f[1] not in used), None)
        anchor, note, keys_ = match[1:] if match else (f"fig-{claims_mod.slug(stem)}", "", [])
        used.add(anchor)
        fig = page.figure(f"reproduction/{stem}", f"reproduced: {stem}")
        verdicts = "".join(
            f"<p>{_badge(by_key[k]['verdict'])} {_esc(by_key[k]['claim'])}: {_esc(by_key[k]['number'])}</p>"
            for k in keys_
            if k in by_key
        )
        paper = f"<b>The paper shows</b> {_esc(note)}<br>" if note else "<b>No figure of the paper matched.</b><br>"
        ranges = _our_ranges(anchor, stem, records)
        parts.append(
            f'<div class="figrow" id="{anchor}">{fig}<div class="note">{paper}'
            + (f"<b>Our ranges</b> {_esc(ranges)}<br>" if ranges else "")
            + f"<b>Here</b>{verdicts or ' (no claim decided by this figure)'}</div></div>"
        )
    return "\n".join(parts) + "</section>"


def write_replay(results: Path, fps: float, records: dict) -> dict | None:
    from toolkit.replay import replay_html

    if not all(n in records for n in REPLAY_RUNS):
        return None
    page, info = replay_html(
        {n: records[n] for n in REPLAY_RUNS}, fps=fps, title="Scorbot: SMC, FTSMC and BSMC on the paper's scenario"
    )
    write_text(results / "replay" / "replay.html", page)
    return {"size_bytes": len(page.encode("utf-8")), "duration": info.duration, "mode": info.mode}


def replay_section(page: Page, rp: dict | None) -> str:
    if not rp:
        return ""
    bench = _json(page.results / "bench" / "bench_replay.json") or {}
    load = (
        f", loads in {bench['load_s_median']:.2f} s (median, {page.link('bench/bench_replay.json')})"
        if ("load_s_median" in bench)
        else ""
    )
    return (
        '<section id="replay"><h2>Replay</h2>'
        f"<p>{page.link('replay/replay.html')} — {rp['size_bytes'] / 1e6:.2f} MB, {rp['duration']:.1f} s, offline "
        f"(no server, no network){load}. Play/pause and the time slider are under the 3-D view; the plot beside it "
        f"shows {'ξ_i = e_i/ρ_i' if rp['mode'] == 'xi' else 'e_i with ±ρ_i'} with a cursor at the shown time. "
        "Ghost arms follow q_d; the black segment joins each tip to its desired tip.</p>"
        "<iframe src='replay/replay.html' title='replay' style='width:100%;height:640px;border:1px solid #ccc'>"
        "</iframe></section>"
    )


def _study_of(page: Page, audit: dict):
    """The varsigma sweep (rows with varsigma_1_s): in an audit item's numbers or in a JSON file of the audit."""
    for it in audit.get("items", []):
        st = it.get("measured", {}).get("study")
        if isinstance(st, list) and st and isinstance(st[0], dict) and "varsigma_1_s" in st[0]:
            return st, "audit/audit.json"
    for p in sorted((page.results / "audit").glob("*.json")):
        d = _json(p)
        st = d.get("study") if isinstance(d, dict) else None
        if isinstance(st, list) and st and isinstance(st[0], dict) and "varsigma_1_s" in st[0]:
            return st, p.relative_to(page.results).as_posix()
    return None, None


def audit_section(page: Page, audit: dict, claims: list[dict]) -> str:
    by: dict = {}
    for c in claims:
        by.setdefault(c["section"], []).append(c)
    rows = []
    for it in audit.get("items", []):
        sid = f"audit-{claims_mod.slug(it['item'])}"
        cs = by.get(sid, [])
        measured = json.dumps(it.get("measured", {}), indent=1)
        tables = [t.strip() for t in str(it.get("table") or "").split(",") if t.strip()]
        files = " · ".join(page.link(f"audit/{t}") for t in tables)
        rows.append(
            [
                f'<span id="{sid}"><b>{_esc(it["item"])}</b></span>',
                f"<span class='src'>audit: {_esc(it.get('claim', ''))}</span>",
                "<br>".join(_badge(c["verdict"]) + f" {_esc(c['claim'])}: {_esc(c['number'])}" for c in cs),
                _esc(it.get("verdict", "")),
                (f"<span class='src'>{files}</span>" if files else "")
                + "<details><summary>numbers</summary><pre style='font-size:11px;white-space:pre-wrap'>"
                f"{_esc(measured)}</pre></details>",
            ]
        )
    audit_dir = page.results / "audit"
    others = sorted(
        p.relative_to(page.results).as_posix()
        for p in audit_dir.iterdir()
        if p.is_file() and p.suffix not in (".png", ".svg") and not p.name.startswith(".")
    )
    parts = [
        '<section id="audit"><h2>Audit of the paper</h2>',
        "<p>Each item: what it checks, the claims it decides (each verdict computed by the claim's rule in "
        "toolkit/claims_registry.py from the numbers the item stored), the sentences and further numbers the audit "
        "wrote, and its tables and numbers (PAPER.md §10).</p>",
        '<div class="wide">'
        + _table(["item", "checks", "claims decided, with their numbers", "the audit's sentences", "data"], rows)
        + "</div>",
        page.sources(*others),
    ]
    study, study_src = _study_of(page, audit)
    own = page.has("audit/varsigma.png")
    for png in sorted(audit_dir.glob("*.png")):
        if not (study and png.stem == "varsigma"):  # (the varsigma figure gets its note below)
            parts.append(
                page.figure(png.with_suffix("").relative_to(page.results).as_posix(), f"audit: {png.stem}", "fig half")
            )
    if study:
        stem = "audit/varsigma"
        if not own:  # the audit drew none: draw it from the study's numbers
            from toolkit.plotting import save_figure, varsigma_figure

            save_figure(varsigma_figure(study), page.results / "report" / "varsigma")
            stem = "report/varsigma"
        stopped = [s for s in study if not s.get("complete")]
        peaks = [max(s["max_abs_xi"]) for s in stopped]
        which = ", ".join(f"{s['varsigma_1_s']:g}" for s in stopped)
        where = f"(here {min(peaks):.3g} to {max(peaks):.3g} for ς = {which} 1/s)" if stopped else "(none stopped)"
        note = (
            "<b>Reading the axis.</b> A run stops at the first sample with |ξ| ≥ 1, and its error there is already "
            f"past the barrier, so a stopped run's recorded max |ξ| exceeds 1 {where}: a stopped run drawn at 1 on "
            "one line and at its recorded value on another makes one line look clipped at 1 while the other goes "
            "past it. toolkit.plotting.varsigma_figure draws every point at its recorded value on a log axis, with "
            f"open markers for the stopped runs. Numbers: {page.link(study_src)}."
        )
        fig = page.figure(stem, f"max |ξ| against ς ({stem}.svg)")
        parts.append(f'<div class="figrow" id="varsigma">{fig}<div class="note">{note}</div></div>')
    return "\n".join(parts) + "</section>"


def robustness_table(maps: dict, claims: list[dict]) -> str:
    """P(leave the funnel) per law and point of every map, as k/n = p [95 % Wilson], the nominal
    points pooled, and the robustness claims' verdicts (the maps of analyses/robustness.py)."""
    from toolkit.stats import fraction

    laws = [k for k in ("smc", "ftsmc", "bsmc", "logblf") if any(k in m for m in maps.values() if isinstance(m, dict))]
    rows = []
    for m in maps.values():
        if not (isinstance(m, dict) and "values" in m):
            continue
        for k, v in enumerate(m["values"]):
            cells = [fraction(m[law]["leave"][k]["k"], m[law]["leave"][k]["n"]).text() for law in laws if law in m]
            mark = " (nominal)" if v == m.get("nominal_value") else ""
            kind = "mismatch" if m.get("mismatch") else "operating condition"
            rows.append([_esc(f"{m['label']} = {v:g} {m['unit']}{mark}"), _esc(kind)] + [_esc(c) for c in cells])
    pooled = maps.get("nominal", {})
    rows.append(
        ["<b>nominal, pooled over the mismatch axes</b>", ""]
        + [_esc(fraction(pooled[law]["k"], pooled[law]["n"]).text()) if law in pooled else "–" for law in laws]
    )
    verdicts = "".join(
        f"<p>{_badge(c['verdict'])} {_esc(c['claim'])}: {_esc(c['number'][:400])}</p>"
        for c in claims
        if c.get("source", "").startswith("robustness")
    )
    M_n = maps.get("controller_M_n_kg_m2")
    return (
        f"<p>P(leave the funnel) = k/n [95 % Wilson] per point; controller M_n pinned at {_esc(M_n)} kg m² (the "
        "nominal model's M_ii(q = 0)), so a mass axis is a plant-model mismatch; e(0) uniform inside 0.95 ρ(0).</p>"
        + '<div class="wide">'
        + _table(["point", "axis kind", *[f"P(leave) {law}" for law in laws]], rows)
        + "</div>"
        + verdicts
    )
