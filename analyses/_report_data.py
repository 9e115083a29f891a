"""The report's data sections (private to ``analyses/report.py``): parameters with provenance, the
model check with tolerances, the coupling term and the bounds of eqs. 4-5, any other results folder
(studies), the benchmarks and the file index. Each returns its HTML ("" when its files are missing)."""

from __future__ import annotations

import json
from pathlib import Path

import _report_claims as claims_mod
from _report_html import Page, _badge, _esc, _fmt, _json, _prov, _table, _value

EQUAL_RTOL = 1e-9  # model check: an "equal" row passes when max relative error <= this (choice)


DIFFER_RTOL = 1e-6  # model check: a "differ" row passes when max relative error >= this (choice)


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


def _margin(max_rel: float, tol: float, expect: str) -> float:
    """Robustness of a model-check row [1]: > 0 where the row meets its tolerance (relative error at
    most tol for a row that must agree, at least tol for one that must differ), scaled by tol."""
    return (tol - max_rel) / tol if expect == "equal" else (max_rel - tol) / tol


def model_check_section(page: Page) -> str:
    d = _json(page.results / "model_check" / "consistency.json")
    if not d:
        return ""
    rows, points = [], []
    for r in d["rows"]:
        tol = r.get("tolerance")
        expect = r["expect"]
        tol = (EQUAL_RTOL if expect == "equal" else DIFFER_RTOL) if tol is None else tol
        crit = f"≤ {tol:g}" if expect == "equal" else f"≥ {tol:g} (must differ)"
        m = _margin(r["max_rel"], tol, expect)
        points.append({"point": f"{r['quantity']} vs {r['reference']}", "robustness": m})
        rows.append(
            [_esc(r["quantity"]), _esc(r["reference"]), _esc(r["unit"]), _fmt(r["max_abs"]), _fmt(r["max_rel"])]
            + [crit, f'<span class="{"pass" if m > 0 else "fail"}">{_fmt(m)}</span>']
        )
    sk = d.get("skew_residual", {})
    for name, expect in (("pinocchio", "equal"), ("printed", "differ")):
        if sk.get(name) is None:
            continue
        tol = claims_mod.SKEW_TOL
        m = (tol - sk[name]) / tol if expect == "equal" else (sk[name] - tol) / tol
        points.append({"point": f"skew residual, {name} C", "robustness": m})
        rows.append(
            [f"skew residual max |N + Nᵀ|, N = Ṁ − 2C ({name} C)", "0 (skew-symmetric)", "kg m²/s", _fmt(sk[name]), "–"]
            + [f"≤ {tol:g}" if expect == "equal" else f"> {tol:g} (must differ)"]
            + [f'<span class="{"pass" if m > 0 else "fail"}">{_fmt(m)}</span>']
        )
    f = claims_mod.decide_claim("model-check", {"points": points})
    return (
        f'<section id="model-check"><h2>Model check ({d["n_states"]} random states, closed form '
        f"{_esc(d.get('closed_form', ''))})</h2><p>{_esc(d.get('error_definition', ''))}. Tolerances: the report's "
        f"choice (float64 round-off over the sample: relative {EQUAL_RTOL:g} for rows that must agree; "
        f"{DIFFER_RTOL:g} for rows that must differ), unless the file gives one. Margin: (tolerance − error) / "
        "tolerance for a row that must agree, (error − tolerance) / tolerance for one that must differ (> 0: met).</p>"
        f"<p>{_badge(f['verdict'])} {_esc(f['claim'])}: {_esc(f['number'])}</p>"
        + _table(
            [
                "quantity",
                "reference",
                "unit",
                "max |error| [unit]",
                "max relative error [-]",
                "tolerance",
                "margin [-]",
            ],
            rows,
            numeric={3, 4, 6},
        )
        + page.sources("model_check/consistency.csv", "model_check/consistency.json")
        + page.figure("model_check/model_check", "error distributions; printed minus Christoffel C over q2")
        + "</section>"
    )


def _arms_table(page: Page) -> str:
    """The coupling R_i against tau_i per joint on example-robot-data's serial arms (coupling/arms.csv,
    analyses/coupling.py): how decentralized a real arm is along its per-joint reference."""
    import csv

    path = page.results / "coupling" / "arms.csv"
    if not path.is_file():
        return ""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    cols = (
        ("peak_tau_N_m", "peak |τ_i| [N m]", 1.0),
        ("peak_R_N_m", "peak |R_i| [N m]", 1.0),
        ("peak_ratio_R_tau", "peak |R_i| / peak |τ_i| [%]", 100.0),
        ("rms_tau_N_m", "RMS τ_i [N m]", 1.0),
        ("rms_R_N_m", "RMS R_i [N m]", 1.0),
        ("rms_ratio_R_tau", "RMS R_i / RMS τ_i [%]", 100.0),
        ("lambda_l_kg_m2", "λ_l [kg m²] (eq. 4)", 1.0),
        ("lambda_h_kg_m2", "λ_h [kg m²] (eq. 4)", 1.0),
        ("rho_u_rad_s2", "ρ_u [rad/s²] (eq. 5)", 1.0),
    )

    def num(r, k, scale):
        try:
            return _fmt(float(r[k]) * scale)
        except (KeyError, TypeError, ValueError):
            return ""

    body = [
        [_esc(r.get("arm", "")), _esc(r.get("joint", "")), *[num(r, k, sc) for k, _, sc in cols],
         _esc(r.get("dominant_part", ""))]
        for r in rows
    ]  # fmt: skip
    return (
        "<h3>Serial arms: R<sub>i</sub> against τ<sub>i</sub> per joint (eq. 3), along each arm's "
        "per-joint sinusoidal reference</h3>"
        + _table(["arm", "joint", *[h for _, h, _ in cols], "dominant part of R_i"], body, numeric=set(range(2, 11)))
        + page.sources("coupling/arms.csv", "coupling/arms.json")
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
    parts.append(_arms_table(page))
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
    """A section drawn from whatever a folder holds: its figures first (PNG, click: SVG), a table of
    the study stores in it (folders with a ``study.json``: the store each result came from), a summary
    of each other JSON file's numbers, the rows of its tables (CSV, JSON lists), and every file."""
    files = sorted(p for p in folder.rglob("*") if p.is_file() and not p.name.startswith("."))
    if not files:
        return ""
    rel = lambda p: p.relative_to(page.results).as_posix()  # noqa: E731
    parts = [f'<section id="{anchor}"><h2>{_esc(title)}</h2>']
    parts += [
        page.figure(rel(p)[: -len(".png")], rel(p)[: -len(".png")], "fig half") for p in files if p.suffix == ".png"
    ]
    stores, other_json = [], []
    for p in files:
        if p.suffix != ".json":
            continue
        d = _json(p)
        if p.name == "study.json" and isinstance(d, dict):
            n = sum(1 for f in files if p.parent in f.parents)
            stores.append(
                [
                    page.link(rel(p), rel(p.parent) + "/"),
                    _fmt(d.get("name")),
                    _fmt(d.get("runs_total")),
                    _fmt(d.get("created")),
                    _fmt(n),
                ]
            )
        elif isinstance(d, dict):
            other_json.append((p, d))
    if stores:
        parts.append(
            "<h3>Study stores</h3>"
            + _table(["store (its study.json)", "study", "runs", "created", "files"], stores, numeric={2, 4})
        )
    for p, d in other_json:
        for key in ("title", "description", "summary", "question", "store"):
            if isinstance(d.get(key), str):
                parts.append(f"<p><b>{_esc(key)}</b>: {_esc(d[key])}</p>")
        rows = [[_esc(k), _fmt(v)] for k, v in list(_scalars(d))[:40]]
        if rows:
            parts.append(f"<h3>{page.link(rel(p), rel(p))}</h3>" + _table(["key", "value"], rows, numeric={1}))
    for p in files:
        rows = _rows_of(p)
        if rows:
            cols = list(dict.fromkeys(k for r in rows for k in r))[:12]
            cell = lambda v: _fmt(v if not isinstance(v, str) or len(v) <= 60 else v[:57] + "…")  # noqa: E731
            parts.append(
                f"<h3>{page.link(rel(p), rel(p))}</h3><details><summary>{len(rows)} rows"
                + (" (the first 30 shown)" if len(rows) > 30 else "")
                + '</summary><div class="wide">'
                + _table([_esc(c) for c in cols], [[cell(r.get(c)) for c in cols] for r in rows[:30]])
                + "</div></details>"
            )
    others = [p for p in files if p.suffix not in (".png", ".svg")]
    if others:
        parts.append(
            f'<details><summary>{len(others)} files</summary><p class="src">'
            + " · ".join(page.link(rel(p), rel(p)) for p in others)
            + "</p></details>"
        )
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
