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
import platform
import re
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import _report_claims as claims_mod
import _report_data as data_mod
import _report_sections as sections_mod
from _report_html import CSS, Page, _badge, _esc, _json, _table

from toolkit import ToolkitError, __version__
from toolkit.io import write_text
from toolkit.record import load_record

KNOWN_DIRS = {"model_check", "coupling", "reproduction", "audit", "replay", "bench", "report"}


def _claim_row(c: dict) -> list:
    src = f'<a href="{_esc(c["source"])}">{_esc(Path(c["source"]).name)}</a>'
    more = f"<br><i>{_esc(c['runs_to_decide'])} more runs would decide it</i>" if c.get("runs_to_decide") else ""
    return [
        f'<a href="#{_esc(c["section"])}">{_esc(c["claim"])}</a><br><span class="src">{_esc(c["where"])}</span>',
        f'<span class="small">{_esc(c["quantifier"])}; {_esc(c["domain"])}</span>',
        _badge(c["verdict"]) + more,
        f'<span class="small">{_esc(c["number"])}</span><br><span class="src">rule: {_esc(c["rule"])}</span>',
        src + f'<br><span class="src">{_esc(c["evidence"])}</span>',
    ]


def findings_section(claims: list[dict]) -> str:
    """Every decided claim, one row each (statement, domain, verdict, numbers against the rule,
    evidence): the paper's claims on its experiment first, then the studies and searches, then the
    audit's."""
    if not claims:
        return '<section id="summary"><h2>Findings</h2><p>No analysis output found.</p></section>'
    counts: dict = {}
    for c in claims:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
    summary = ", ".join(f"{n} × {v}" for v, n in counts.items())
    head = ["claim", "quantifier and domain", "verdict", "numbers against the rule", "evidence"]
    groups = (
        ("The paper's claims on its experiment (Figs. 3–6)", lambda c: c.get("group") == "paper"),
        ("Beyond the paper's one start: studies and searches", lambda c: c.get("group") == "study"),
        ("The audit", lambda c: c.get("group") == "audit"),
    )
    parts = [
        '<section id="summary"><h2>Findings</h2>'
        f"<p><b>{len(claims)} claims checked: {_esc(summary)}.</b> Each verdict is computed by the claim's rule "
        "(toolkit/claims_registry.py: thresholds and windows declared beside it) from the numbers in the file of "
        "the last column; every fraction is shown as k/n = p [95 % Wilson interval]; a claim about a probability "
        "is decided only when the interval is on one side of its threshold.</p>"
    ]
    for title, sel in groups:
        rows = [_claim_row(c) for c in claims if sel(c)]
        if rows:
            parts.append(f"<h3>{title}</h3>" + _table(head, rows).replace("<table>", '<table class="claims">'))
    return "\n".join(parts) + "</section>"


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
        f"meshcat {_version('meshcat')}, matplotlib {_version('matplotlib')}, numba {_version('numba')}, "
        f"Dask {_version('dask')}, distributed {_version('distributed')}, pyarrow {_version('pyarrow')}, "
        f"scipy {_version('scipy')}, toolkit {__version__}"
    )
    return (
        f"<footer><p>Made {now} by <code>{_esc(command)}</code>; git commit {_esc(_git(root))}.</p>"
        f"<p>{_esc(versions)}; {_esc(platform.platform())}.</p>"
        "<p>Rerun from the project's folder: <code>make run</code> "
        "(or <code>.venv/bin/python analyses/main.py</code>); "
        "this page alone: <code>.venv/bin/python analyses/report.py --results results</code>.</p></footer>"
    )


def _python() -> str:
    """The interpreter as the user would type it from the project's folder (``.venv/bin/python``)."""
    import os

    root = Path(__file__).resolve().parents[1]
    rel = os.path.relpath(os.path.abspath(sys.executable), root)
    return rel if not rel.startswith("..") else sys.executable


def _search(path: Path):
    """A search's search.json with its runs' points and robustness read from its store (the folder
    beside it, toolkit.falsify.write_store); without a readable store, search.json alone (the claim
    is then not decided)."""
    from toolkit import falsify

    s = _json(path)
    if isinstance(s, dict) and "points" not in s:
        try:
            s["points"] = falsify.store_points(path.parent / falsify.STORE)
        except ToolkitError:
            pass
    return s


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
    maps = _json(results / "robustness" / "maps.json")
    searches = {
        p.relative_to(results).as_posix(): _search(p) for p in sorted((results / "falsify").glob("*/search.json"))
    }
    audited = claims_mod.audit_claims(audit) if audit else []
    paper = claims_mod.merge(claims_mod.reproduction_claims(metrics, records) if metrics else [], audited)
    studies = (claims_mod.robustness_claims(maps) if maps else []) + claims_mod.falsify_claims(searches)
    keys = {c["key"] for c in paper}
    claims = (
        [dict(c, group="paper") for c in paper]
        + [dict(c, group="study") for c in studies]
        + [dict(c, group="audit") for c in audited if c["key"] not in keys]
    )
    rp = sections_mod.write_replay(results, fps, records)
    extra = sorted(p for p in results.iterdir() if p.is_dir() and p.name not in KNOWN_DIRS) if results.is_dir() else []
    sections = [
        ("summary", "Findings", findings_section(claims)),
        (
            "reproduction",
            "Reproduction",
            sections_mod.reproduction_section(page, metrics, records, claims) if metrics else "",
        ),
        ("replay", "Replay", sections_mod.replay_section(page, rp)),
        ("audit", "Audit", sections_mod.audit_section(page, audit, claims) if audit else ""),
        ("parameters", "Parameters", data_mod.parameters_section(page, records)),
        ("model-check", "Model check", data_mod.model_check_section(page)),
        ("coupling", "Coupling", data_mod.coupling_section(page)),
    ]
    for folder in extra:  # studies and any other analysis output added later: drawn from their files
        anchor = "study-" + claims_mod.slug(folder.name)
        kind = "Study" if folder.name.startswith(("robustness", "study", "studies")) else "More results"
        body = data_mod.folder_section(page, folder, f"{kind}: {folder.name}", anchor)
        if folder.name == "robustness" and maps and body:  # the maps' probabilities first, with their intervals
            body = body.replace("</h2>", "</h2>" + sections_mod.robustness_table(maps, claims), 1)
        sections.append((anchor, folder.name, body))
    sections += [
        ("bench", "Benchmarks", data_mod.bench_section(page)),
        ("files", "Files", data_mod.files_section(page)),
    ]
    ids = set(re.findall(r'id="([^"]+)"', "".join(b for _, _, b in sections)))
    ids |= {"study-falsify"} if searches else set()
    for c in claims:
        if c["section"] not in ids:
            c["section"] = (
                "reproduction" if "reproduction" in ids and c["source"].startswith("reproduction") else "summary"
            )
    sections[0] = ("summary", "Findings", findings_section(claims))
    nav = "<nav>" + "".join(f'<a href="#{a}">{_esc(t)}</a>' for a, t, body in sections if body) + "</nav>"
    command = command or shlex.join([_python(), *sys.argv])
    body = "\n".join(b for _, _, b in sections if b)
    doc = (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>Scorbot toolkit: what the paper's "
        f"claims come to</title><style>{CSS}</style></head><body>"
        f"<h1>Han, Cheong &amp; Lee (2013) on a simulated Scorbot: what the numbers decide</h1>"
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
