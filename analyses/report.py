"""The one-page report of the main job: ``results/index.html``. Findings first (the paper's claims,
each with its verdict and the number that decides it, computed from the analyses' JSON outputs by
``_report_claims``), then the reproduction of Figs. 3-6 beside what the paper's figures show, the
replay of the paper's three controllers (``results/replay/replay.html``, written here), the audit,
the parameters and gains of every run with their provenance, the model check with tolerances, the
coupling term and the bounds of eqs. 4-5, any study or other output folder found under the
results (shown from its files), the benchmarks if they ran, and an index of every file. Every
table links the file it came from; a figure opens its SVG. Reads what the other analyses wrote;
a section whose files are missing is left out.

    python analyses/report.py [--results DIR] [--fps N]
"""

from __future__ import annotations

import argparse
import datetime as _dt
import html
import json
import platform
import re
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import _report_claims as claims_mod

from toolkit import ToolkitError, __version__
from toolkit.io import write_text
from toolkit.record import load_record

KNOWN_DIRS = {"model_check", "coupling", "reproduction", "audit", "replay", "bench", "report"}
REPLAY_RUNS = ("smc", "ftsmc", "bsmc")  # the paper's three controllers (Figs. 3-6)
EQUAL_RTOL = 1e-9  # model check: an "equal" row passes when max relative error <= this (choice)
DIFFER_RTOL = 1e-6  # model check: a "differ" row passes when max relative error >= this (choice)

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
    "violation_fraction": ("time outside the funnel [%]", 100.0),
    "first_violation_time": ("first exit [s]", 1.0),
    "rms_error": ("RMS e over {win} [mrad]", 1e3),
    "rms_error_2_10": ("RMS e over 2–10 s [mrad]", 1e3),
    "max_abs_u": ("max |u| [N m]", 1.0),
    "total_variation_u": ("total variation of u [N m]", 1.0),
    "final_W_norm": ("final ‖Ŵ‖ [-]", 1.0),
    "final_sigma_hat": ("final σ̂ [rad/s²]", 1.0),
    "chatter_tv_u": ("total variation of u over {win} [N m]", 1.0),
    "chatter_hf_rms_u": ("high-frequency RMS of u [N m]", 1.0),
    "chatter_jump_fraction": ("steps with a jump of u [%]", 100.0),
}


def _header(key: str, unit: str) -> str:
    """A metric without a header of its own: its name in words and the unit before any explanation."""
    short = unit.split(" (", 1)[0].strip()
    return f"{key.replace('_', ' ')} [{'-' if short in ('1', '') else short}]"


CSS = """
body{font-family:system-ui,sans-serif;max-width:1120px;margin:auto;padding:0 1.2em 2em;color:#222;line-height:1.4}
h1{font-size:1.55em;margin:.6em 0 .2em}h2{font-size:1.25em;margin-top:1.8em;border-bottom:2px solid #ddd}
h3{font-size:1.05em;margin:1.2em 0 .3em}
table{border-collapse:collapse;font-size:13px;margin:.5em 0}td,th{border:1px solid #d6d6d6;padding:3px 7px;
vertical-align:top}th{background:#f3f3f3;text-align:left}td.num{text-align:right;font-variant-numeric:tabular-nums}
.verdict{display:inline-block;padding:1px 8px;border-radius:10px;font-weight:600;font-size:12px;white-space:nowrap}
.verdict.holds{background:#d9f2dd;color:#135c1f}.verdict.fails{background:#fbdcdc;color:#8a1414}
.verdict.depends{background:#fff0c8;color:#7a5400}.verdict.stated{background:#e6e6e6;color:#333}
.pass{color:#135c1f;font-weight:600}.fail{color:#8a1414;font-weight:600}
.src{font-size:12px;color:#555}.src a{color:#2456a6}
.figrow{display:grid;grid-template-columns:minmax(0,2.1fr) minmax(0,1fr);gap:14px;align-items:start;margin:1em 0}
.figrow img,.fig img{width:100%;border:1px solid #e3e3e3}.note{font-size:13px;background:#f7f7f7;padding:8px 10px;
border-left:3px solid #bbb}.fig{margin:1em 0}.fig.half{display:inline-block;width:49%;vertical-align:top}
figcaption{font-size:12px;color:#444}details summary{cursor:pointer;color:#2456a6}
.prov{font-size:11px;padding:0 4px;border-radius:3px}.prov.paper{background:#d9f2dd}.prov.reading{background:#fff0c8}
.prov.choice{background:#e3e8f8}footer{margin-top:3em;font-size:12px;color:#444;border-top:1px solid #ccc}
#summary p{margin:.3em 0}nav a{margin-right:.8em}.wide{overflow-x:auto}.small{font-size:12px}.wide table{font-size:12px}
"""


def _esc(x) -> str:
    return html.escape(str(x))


def _fmt(x, scale: float = 1.0) -> str:
    if x is None or x == "":
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)):
        v = x * scale
        return f"{v:.4g}" if v != 0 else "0"
    if isinstance(x, list) and all(isinstance(v, (int, float)) for v in x):
        return ", ".join(_fmt(v, scale) for v in x)
    return _esc(x)


def _table(header, rows, numeric=None) -> str:
    head = "".join(f"<th>{h}</th>" for h in header)
    body = []
    for row in rows:
        cells = []
        for k, c in enumerate(row):
            cls = ' class="num"' if numeric and k in numeric else ""
            cells.append(f"<td{cls}>{c}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


class Page:
    """Links only to files that exist under the results folder (relative paths)."""

    def __init__(self, results: Path):
        self.results = results

    def has(self, rel: str) -> bool:
        return (self.results / rel).is_file()

    def link(self, rel: str, text: str | None = None) -> str:
        if not self.has(rel):
            return _esc(text or rel)
        return f'<a href="{_esc(rel)}">{_esc(text or Path(rel).name)}</a>'

    def sources(self, *rels: str) -> str:
        found = [self.link(r) for r in rels if self.has(r)]
        return f'<p class="src">data: {" · ".join(found)}</p>' if found else ""

    def figure(self, stem: str, caption: str, cls: str = "fig") -> str:
        png, svg = f"{stem}.png", f"{stem}.svg"
        if not self.has(png):
            return ""
        target = svg if self.has(svg) else png
        return (
            f'<figure class="{cls}"><a href="{_esc(target)}"><img src="{_esc(png)}" alt="{_esc(caption)}"></a>'
            f"<figcaption>{_esc(caption)} (click: {_esc(Path(target).suffix[1:].upper())})</figcaption></figure>"
        )


def _json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _badge(verdict: str) -> str:
    return f'<span class="verdict {claims_mod.verdict_class(verdict)}">{_esc(verdict)}</span>'


# ---------------------------------------------------------------- sections


def findings_section(claims: list[dict]) -> str:
    """The paper's claims on its experiment, one row each; then the audit, one row per item (with a
    verdict per claim the item decides)."""
    if not claims:
        return '<section id="summary"><h2>Findings</h2><p>No analysis output found.</p></section>'
    counts: dict = {}
    for c in claims:
        k = claims_mod.verdict_class(c["verdict"])
        counts[k] = counts.get(k, 0) + 1
    words = {  # (one, several)
        "holds": ("holds", "hold"),
        "fails": ("does not hold", "do not hold"),
        "depends": ("depends on a reading", "depend on a reading"),
        "stated": ("is only stated", "are only stated"),
    }
    summary = ", ".join(f"{n} {words[k][n != 1]}" for k, n in counts.items())
    src = lambda c: f'<a href="{_esc(c["source"])}">{_esc(Path(c["source"]).name)}</a>'  # noqa: E731
    paper = [c for c in claims if not c["source"].startswith("audit")]
    rows = [
        [
            f'<a href="#{_esc(c["section"])}">{_esc(c["claim"])}</a><br><span class="src">{_esc(c["where"])}</span>',
            _badge(c["verdict"]),
            _esc(c["number"]),
            src(c),
        ]
        for c in paper
    ]
    items: dict = {}
    for c in claims:
        if c["source"].startswith("audit"):
            items.setdefault(c["section"], []).append(c)
    arows = []
    for sid, cs in items.items():
        first = cs[0]
        title = first["where"].removeprefix("audit item ")
        if len(cs) == 1:
            text = first["number"] if len(first["number"]) <= 240 else first["number"][:237] + "…"
            claim, verdicts, number = _esc(first["claim"]), _badge(first["verdict"]), _esc(text)
        else:
            claim = _esc(title)
            verdicts = "".join(_badge(c["verdict"]) + "<br>" for c in cs)
            number = "".join(f"{_esc(c['claim'])}: {_esc(c['number'])}<br>" for c in cs)
        arows.append(
            [
                f'<a href="#{_esc(sid)}">{claim}</a><br><span class="src">audit item {_esc(title)}</span>',
                verdicts,
                f'<span class="small">{number}</span>',
                src(first),
            ]
        )
    head = ["claim", "verdict", "deciding number", "from"]
    return (
        '<section id="summary"><h2>Findings</h2>'
        f"<p><b>{len(claims)} claims checked: {summary}.</b> Each verdict is computed from the numbers in the "
        "file of the last column; a claim links to the section that shows it.</p>"
        + (
            "<h3>The paper's claims on its experiment (Figs. 3–6)</h3>"
            + _table(head, rows).replace("<table>", '<table class="claims">')
            if rows
            else ""
        )
        + (
            f"<h3>The audit ({len(arows)} items)</h3>"
            + _table(head, arows).replace("<table>", '<table class="claims">')
            if arows
            else ""
        )
        + "</section>"
    )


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
                + [_fmt(j.get(k), s) for k, s in zip(keys, scales, strict=True)]
                + [f'<span class="{"pass" if inside else "fail"}">{"yes" if inside else "no"}</span>']
            )
    by_key = {c["key"]: c for c in claims}
    parts = [
        '<section id="reproduction"><h2>Reproduction of Figs. 3–6</h2>',
        "<p>The paper's experiment (Section 4): q_d = 0.1 sin(2.5132 t) rad, q(0) = (−0.05, 0.05) rad, funnel of "
        "eq. 41, 1 kHz. Runs of the same law under another reading of the paper are listed apart (e.g. "
        "<i>bsmc_consistent</i>: BSMC with the Lyapunov-consistent reading of eqs. 27–28, PAPER.md §7). "
        "Every parameter of every run is in <a href='#parameters'>Parameters</a>.</p>",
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
                "".join(f"{_esc(c['claim'])}<br>" for c in cs if c["claim"] != it.get("claim"))
                + f"<span class='src'>audit: {_esc(it.get('claim', ''))}</span>",
                "<br>".join(
                    _badge(c["verdict"]) + ("" if c["verdict"] == claims_mod.STATED else f" {_esc(c['number'])}")
                    for c in cs
                ),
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
        "<p>Each item: the claim checked (in the audit's words below it), the verdict the report computes from "
        "the item's numbers with the number that decides it (a claim the item evaluates under several readings "
        "holds under all, none, or depends on the reading), the audit's own sentence, and its tables and "
        "numbers (PAPER.md §10).</p>",
        '<div class="wide">'
        + _table(["item", "claim checked", "verdict and deciding number", "the audit says", "data"], rows)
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


def _flatten(d, prefix=""):
    """(dotted key, value, unit, source) leaves of a meta tree; a {"value", "unit", "source"} dict or
    a list of them (per joint) is one leaf."""
    if isinstance(d, dict) and "value" in d and ("source" in d or "unit" in d):
        yield prefix, d["value"], d.get("unit", ""), d.get("source", "")
    elif isinstance(d, list) and d and all(isinstance(x, dict) and "value" in x for x in d):
        srcs = list(dict.fromkeys(x.get("source", "") for x in d))
        yield prefix, [x["value"] for x in d], d[0].get("unit", ""), "; ".join(s for s in srcs if s)
    elif isinstance(d, dict):
        for k, v in d.items():
            yield from _flatten(v, f"{prefix}.{k}" if prefix else str(k))
    else:
        yield prefix, d, "", ""


SKIP_META = {"schema_version", "toolkit_version", "complete", "stop_reason", "stop_time", "wall_time", "steps"}


def _params(meta: dict) -> dict:
    tree = meta["scenario"] if isinstance(meta.get("scenario"), dict) else {k: v for k, v in meta.items()}
    return {k: (v, u, s) for k, v, u, s in _flatten({k: v for k, v in tree.items() if k not in SKIP_META})}


def _prov(source: str) -> str:
    kind = source.split(":", 1)[0].strip().lower() if ":" in source else ""
    if kind not in ("paper", "reading", "choice"):
        return _esc(source)
    return f'<span class="prov {kind}">{_esc(kind)}</span> ' + _esc(source.split(":", 1)[1].strip())


def _value(v) -> str:
    if isinstance(v, (list, tuple)) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        return _fmt(list(v)) if len(v) <= 12 else _fmt(list(v[:12])) + ", …"
    if isinstance(v, (list, tuple)) and len(v) > 12:
        return _esc(json.dumps(v[:12])[:-1] + ", …]")
    if isinstance(v, (list, dict)):
        return _esc(json.dumps(v, ensure_ascii=False))
    return _fmt(v)


def parameters_section(page: Page, records: dict) -> str:
    if not records:
        return ""
    per = {name: _params(rec.meta) for name, rec in records.items()}
    keys = list(dict.fromkeys(k for p in per.values() for k in p))
    common, differ = [], []
    for k in keys:
        vals = [per[n].get(k) for n in per]
        if all(v is not None for v in vals) and all(
            json.dumps(v, default=str) == json.dumps(vals[0], default=str) for v in vals
        ):
            common.append(k)
        else:
            differ.append(k)
    rows_c = [
        [
            _esc(k),
            _value(per[next(iter(per))][k][0]),
            _esc(per[next(iter(per))][k][1]),
            _prov(str(per[next(iter(per))][k][2])),
        ]
        for k in common
    ]
    rows_d = []
    for name in per:
        for k in differ:
            if k in per[name]:
                v, u, s = per[name][k]
                rows_d.append([f"<b>{_esc(name)}</b>", _esc(k), _value(v), _esc(u), _prov(str(s))])
    runs = " · ".join(page.link(f"reproduction/runs/{n}.npz") for n in records)
    return (
        '<section id="parameters"><h2>Parameters and gains, with provenance</h2>'
        "<p>From each run record's metadata (the scenario it ran): <span class='prov paper'>paper</span> taken from "
        "the paper, <span class='prov reading'>reading</span> interpreted from it, <span class='prov choice'>choice"
        f"</span> not in the paper. Records: {runs}.</p>"
        f"<h3>Per run ({len(rows_d)} values that differ between runs)</h3>"
        + _table(["run", "parameter", "value (per joint)", "unit", "provenance"], rows_d)
        + f"<details><summary>Common to all runs ({len(rows_c)} values)</summary>"
        + _table(["parameter", "value (per joint)", "unit", "provenance"], rows_c)
        + "</details></section>"
    )


def model_check_section(page: Page) -> str:
    d = _json(page.results / "model_check" / "consistency.json")
    if not d:
        return ""
    rows = []
    for r in d["rows"]:
        tol = r.get("tolerance")
        if r["expect"] == "equal":
            tol = EQUAL_RTOL if tol is None else tol
            ok, crit = r["max_rel"] <= tol, f"≤ {tol:g}"
        else:
            tol = DIFFER_RTOL if tol is None else tol
            ok, crit = r["max_rel"] >= tol, f"≥ {tol:g} (must differ)"
        rows.append(
            [
                _esc(r["quantity"]),
                _esc(r["reference"]),
                _esc(r["unit"]),
                _fmt(r["max_abs"]),
                _fmt(r["max_rel"]),
                crit,
                f'<span class="{"pass" if ok else "fail"}">{"pass" if ok else "FAIL"}</span>',
            ]
        )
    sk = d.get("skew_residual", {})
    for name, expect in (("pinocchio", "equal"), ("printed", "differ")):
        if sk.get(name) is None:
            continue
        ok = sk[name] <= claims_mod.SKEW_TOL if expect == "equal" else sk[name] > claims_mod.SKEW_TOL
        rows.append(
            [
                f"skew residual max |N + Nᵀ|, N = Ṁ − 2C ({name} C)",
                "0 (skew-symmetric)",
                "kg m²/s",
                _fmt(sk[name]),
                "–",
                f"≤ {claims_mod.SKEW_TOL:g}" if expect == "equal" else f"> {claims_mod.SKEW_TOL:g} (must differ)",
                f'<span class="{"pass" if ok else "fail"}">{"pass" if ok else "FAIL"}</span>',
            ]
        )
    return (
        f'<section id="model-check"><h2>Model check ({d["n_states"]} random states, closed form '
        f"{_esc(d.get('closed_form', ''))})</h2><p>{_esc(d.get('error_definition', ''))}. Tolerances: the report's "
        f"choice (float64 round-off over the sample: relative {EQUAL_RTOL:g} for rows that must agree; "
        f"{DIFFER_RTOL:g} for rows that must differ), unless the file gives one.</p>"
        + _table(
            ["quantity", "reference", "unit", "max |error| [unit]", "max relative error [-]", "tolerance", "result"],
            rows,
            numeric={3, 4},
        )
        + page.sources("model_check/consistency.csv", "model_check/consistency.json")
        + page.figure("model_check/model_check", "error distributions; printed minus Christoffel C over q2")
        + "</section>"
    )


def coupling_section(page: Page) -> str:
    d = _json(page.results / "coupling" / "reference.json")
    if not d:
        return ""
    keys = ["tau", "R", "inertial", "mismatch", "velocity", "gravity"]
    names = {"tau": "τ_i", "R": "R_i"}
    rows = [
        [_esc(j["name"]), *[_fmt(j["peak"].get(k)) for k in keys], _fmt(100 * j["peak_ratio_R_tau"])]
        for j in d["joints"]
    ]
    ref = d.get("reference", {})
    parts = [
        '<section id="coupling"><h2>Coupling term R<sub>i</sub> (eq. 3) and the bounds of eqs. 4–5</h2>',
        f"<p>On q_d = {ref.get('amplitude', '?')} sin(2π·{_fmt(ref.get('frequency'))} t) rad for "
        f"{_fmt(ref.get('duration'))} s; split {_esc(d.get('split', ''))}, q̄ = {_esc(d.get('nominal', ''))} rad, "
        f"{_esc(d.get('coriolis', ''))} C.</p>",
        _table(
            ["joint", *[f"peak |{names.get(k, k)}| [N m]" for k in keys], "peak |R_i| / peak |τ_i| [%]"],
            rows,
            numeric=set(range(1, 8)),
        ),
        page.sources("coupling/reference.csv", "coupling/reference.json", "coupling/splits.csv", "coupling/check.json"),
    ]
    b = _json(page.results / "coupling" / "bounds.json")
    if b:
        rows = []
        for kind, v in b.get("eq4_inertia", {}).items():
            if isinstance(v, dict) and "lambda_l" in v:
                rows.append([_esc(kind.replace("_", " ")), _fmt(v["lambda_l"]), _fmt(v["lambda_h"])])
        parts.append(
            "<h3>Eq. 4: λ_l ≤ M_i ≤ λ_h [kg m²] (joint 1, joint 2)</h3>"
            + _table(["over", "λ_l [kg m²]", "λ_h [kg m²]"], rows)
        )
        rows = []
        for name, e in b.get("eq5_rho_u", {}).items():
            env = e.get("envelope", {})
            rows.append(
                [
                    f"<b>{_esc(name)}</b><br><span class='src'>{_esc(e.get('envelope_source', ''))}</span>",
                    f"q ∈ [{_fmt(env.get('q_lo'))}] – [{_fmt(env.get('q_hi'))}] rad, "
                    f"|q'| ≤ {_fmt(env.get('V'))} rad/s, |q''| ≤ {_fmt(env.get('A'))} rad/s²",
                    _fmt(e.get("rho_u")),
                    _fmt(e.get("rigid_body_part")),
                    _fmt(e.get("friction_part")),
                    _esc(e.get("disturbance", "")),
                ]
            )
        parts.append(
            "<h3>Eq. 5: the bound ρ_u ≥ |F_u| over a stated envelope</h3>"
            + _table(
                [
                    "envelope",
                    "range",
                    "ρ_u [rad/s²]",
                    "rigid-body part [rad/s²]",
                    "friction part [rad/s²]",
                    "disturbance",
                ],
                rows,
            )
            + page.sources("coupling/bounds.json")
        )
    for stem, cap in (
        ("coupling_joint1", "joint 1: τ, R and its parts"),
        ("coupling_joint2", "joint 2: τ, R and its parts"),
        ("sweep", "peak |R|/|τ| and dominant part over amplitude and frequency"),
        ("nominal", "peak |R| against the nominal configuration q̄"),
    ):
        parts.append(page.figure(f"coupling/{stem}", cap))
    parts.append(page.sources("coupling/sweep.json", "coupling/nominal.json"))
    return "\n".join(parts) + "</section>"


def _scalars(d, prefix="", depth=0):
    """(key, value) of the numbers, strings and short number lists of a JSON tree (for summaries)."""
    if isinstance(d, dict) and depth < 3:
        for k, v in d.items():
            yield from _scalars(v, f"{prefix}.{k}" if prefix else str(k), depth + 1)
    elif isinstance(d, (int, float, str, bool)) or d is None:
        yield prefix, d
    elif isinstance(d, list) and len(d) <= 6 and all(isinstance(x, (int, float)) for x in d):
        yield prefix, d


def _rows_of(p: Path) -> list[dict]:
    """Rows of a table file: a CSV, or a JSON list of flat objects ([] for anything else)."""
    import csv

    if p.suffix == ".csv":
        try:
            with open(p, newline="", encoding="utf-8") as f:
                return list(csv.DictReader(f))
        except (OSError, csv.Error, UnicodeDecodeError):
            return []
    d = _json(p) if p.suffix == ".json" else None
    if isinstance(d, list) and d and all(isinstance(r, dict) for r in d):
        return [{k: v for k, v in r.items() if not isinstance(v, (dict, list))} for r in d]
    return []


def folder_section(page: Page, folder: Path, title: str, anchor: str) -> str:
    """A section drawn from whatever a folder holds: its figures (PNG, click: SVG), a summary of each
    JSON file's top-level numbers, and links to every other file."""
    files = sorted(p for p in folder.rglob("*") if p.is_file() and not p.name.startswith("."))
    if not files:
        return ""
    rel = lambda p: p.relative_to(page.results).as_posix()  # noqa: E731
    parts = [f'<section id="{anchor}"><h2>{_esc(title)}</h2>']
    for p in files:
        if p.suffix == ".json":
            d = _json(p)
            if isinstance(d, dict):
                for key in ("title", "description", "summary", "question", "store"):
                    if isinstance(d.get(key), str):
                        parts.append(f"<p><b>{_esc(key)}</b>: {_esc(d[key])}</p>")
                rows = [[_esc(k), _fmt(v)] for k, v in list(_scalars(d))[:40]]
                if rows:
                    parts.append(f"<h3>{page.link(rel(p))}</h3>" + _table(["key", "value"], rows, numeric={1}))
    for p in files:
        rows = _rows_of(p)
        if rows:
            cols = list(dict.fromkeys(k for r in rows for k in r))[:12]
            cell = lambda v: _fmt(v if not isinstance(v, str) or len(v) <= 60 else v[:57] + "…")  # noqa: E731
            parts.append(
                f"<h3>{page.link(rel(p))}</h3><details><summary>{len(rows)} rows"
                + (" (the first 30 shown)" if len(rows) > 30 else "")
                + '</summary><div class="wide">'
                + _table([_esc(c) for c in cols], [[cell(r.get(c)) for c in cols] for r in rows[:30]])
                + "</div></details>"
            )
    figs = [
        page.figure(rel(p)[: -len(".png")], rel(p)[: -len(".png")], "fig half") for p in files if p.suffix == ".png"
    ]
    parts.extend(figs)
    others = [p for p in files if p.suffix not in (".png", ".svg")]
    if others:
        parts.append('<p class="src">files: ' + " · ".join(page.link(rel(p), rel(p)) for p in others) + "</p>")
    return "\n".join(parts) + "</section>"


_UNIT_TOKENS = {"s": ("s", 1.0), "ms": ("ms", 1.0), "us": ("µs", 1.0), "bytes": ("MB", 1e-6), "hz": ("Hz", 1.0)}


def _bench_row(key: str, value):
    """(label with unit, value) of a benchmark key: the unit is the key's unit word (``load_s_median``:
    "load median [s]"; ``size_bytes``: "size [MB]")."""
    words = key.replace(".", " ").replace("_", " ").split()
    unit = next((w for w in words if w.lower() in _UNIT_TOKENS), None)
    if unit is None:
        return key.replace("_", " "), value
    name, scale = _UNIT_TOKENS[unit.lower()]
    label = " ".join(w for w in words if w is not unit) + f" [{name}]"
    if isinstance(value, list):
        return label, [v * scale if isinstance(v, (int, float)) else v for v in value]
    return label, value * scale if isinstance(value, (int, float)) and not isinstance(value, bool) else value


def bench_section(page: Page) -> str:
    folder = page.results / "bench"
    files = sorted(folder.glob("*.json")) if folder.is_dir() else []
    if not files:
        return ""
    parts = [
        '<section id="bench"><h2>Benchmarks</h2><p>From the benchmark scripts\' own output files '
        "(<code>make bench</code>); the machine is the one recorded in each file.</p>"
    ]
    for p in files:
        d = _json(p)
        if not isinstance(d, dict):
            continue
        machine = d.get("machine")
        rows = [
            [_esc(lab), _fmt(v)]
            for lab, v in (_bench_row(k, v) for k, v in _scalars({k: v for k, v in d.items() if k != "machine"}))
        ]
        parts.append(
            f"<h3>{page.link(p.relative_to(page.results).as_posix())}</h3>"
            + (
                f"<p class='src'>machine: {_esc(', '.join(f'{k} {v}' for k, v in machine.items()))}</p>"
                if isinstance(machine, dict)
                else "<p class='src'>machine: not recorded in the file</p>"
            )
            + _table(["quantity [unit]", "value"], rows, numeric={1})
        )
    return "\n".join(parts) + "</section>"


def files_section(page: Page) -> str:
    files = sorted(
        p for p in page.results.rglob("*") if p.is_file() and not p.name.startswith(".") and p.name != "index.html"
    )
    rows = [
        [
            page.link(p.relative_to(page.results).as_posix(), p.relative_to(page.results).as_posix()),
            _fmt(p.stat().st_size / 1e3),
        ]
        for p in files
    ]
    return (
        '<section id="files"><h2>Every output file</h2><details><summary>'
        + f"{len(rows)} files</summary>"
        + _table(["file", "size [kB]"], rows, numeric={1})
        + "</details></section>"
    )


def _git(root: Path) -> str:
    try:
        sha = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "not a git checkout"
    return sha + (" (with uncommitted changes)" if dirty else "")


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


def footer(command: str) -> str:
    import numpy
    import pinocchio

    root = Path(__file__).resolve().parents[1]
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    versions = (
        f"Python {platform.python_version()}, Pinocchio {pinocchio.__version__}, numpy {numpy.__version__}, "
        f"meshcat {_version('meshcat')}, matplotlib {_version('matplotlib')}, toolkit {__version__}"
    )
    return (
        f"<footer><p>Made {now} by <code>{_esc(command)}</code>; git commit {_esc(_git(root))}.</p>"
        f"<p>{_esc(versions)}; {_esc(platform.platform())}.</p>"
        "<p>Rerun: <code>make run</code> (or <code>python analyses/main.py</code>); this page alone: "
        "<code>python analyses/report.py --results results</code>.</p></footer>"
    )


def build(results: Path, fps: float = 30.0, command: str | None = None) -> Path:
    results = Path(results)
    if not results.is_dir():
        raise ToolkitError(f"no results folder {results} (make it with: python analyses/main.py)")
    page = Page(results)
    metrics = _json(results / "reproduction" / "metrics.json")
    audit = _json(results / "audit" / "audit.json")
    records = {}
    runs_dir = results / "reproduction" / "runs"
    if metrics:
        for name in metrics.get("controllers", {}):
            if (runs_dir / f"{name}.npz").is_file():
                records[name] = load_record(runs_dir / f"{name}.npz")
    claims = (claims_mod.reproduction_claims(metrics, records) if metrics else []) + (
        claims_mod.audit_claims(audit) if audit else []
    )
    rp = write_replay(results, fps, records)
    extra = sorted(p for p in results.iterdir() if p.is_dir() and p.name not in KNOWN_DIRS) if results.is_dir() else []
    sections = [
        ("summary", "Findings", findings_section(claims)),
        ("reproduction", "Reproduction", reproduction_section(page, metrics, records, claims) if metrics else ""),
        ("replay", "Replay", replay_section(page, rp)),
        ("audit", "Audit", audit_section(page, audit, claims) if audit else ""),
        ("parameters", "Parameters", parameters_section(page, records)),
        ("model-check", "Model check", model_check_section(page)),
        ("coupling", "Coupling", coupling_section(page)),
    ]
    for folder in extra:  # studies and any other analysis output added later: drawn from their files
        anchor = "study-" + claims_mod.slug(folder.name)
        kind = "Study" if folder.name.startswith(("robustness", "study", "studies")) else "More results"
        sections.append((anchor, folder.name, folder_section(page, folder, f"{kind}: {folder.name}", anchor)))
    sections += [("bench", "Benchmarks", bench_section(page)), ("files", "Files", files_section(page))]
    ids = set(re.findall(r'id="([^"]+)"', "".join(b for _, _, b in sections)))
    for c in claims:
        if c["section"] not in ids:
            c["section"] = (
                "reproduction" if "reproduction" in ids and c["source"].startswith("reproduction") else "summary"
            )
    sections[0] = ("summary", "Findings", findings_section(claims))
    nav = "<nav>" + "".join(f'<a href="#{a}">{_esc(t)}</a>' for a, t, body in sections if body) + "</nav>"
    command = command or shlex.join(["python", *sys.argv])
    body = "\n".join(b for _, _, b in sections if b)
    doc = (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>Scorbot toolkit: what the paper's "
        f"claims come to</title><style>{CSS}</style></head><body>"
        f"<h1>Han, Cheong &amp; Lee (2013) on a simulated Scorbot: what holds</h1>"
        "<p class='src'>S. I. Han, J. Y. Cheong, J. M. Lee, Barrier Lyapunov function-based sliding mode control "
        "for guaranteed tracking performance of robot manipulator, Math. Probl. Eng. 2013, 978241 "
        f"(doi:10.1155/2013/978241). Scorbot toolkit {__version__}; SI units throughout.</p>"
        + nav
        + body
        + footer(command)
        + "</body></html>"
    )
    return write_text(results / "index.html", doc)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--results", default="results", help="the folder the other analyses wrote into (default results)")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second of the replay (default 30)")
    args = p.parse_args(argv)
    try:
        path = build(Path(args.results), args.fps)
    except ToolkitError as exc:
        print(f"report: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
