"""HTML helpers of the report page (private to ``analyses/report.py``): escaping and number format,
tables, verdict badges, provenance tags, and :class:`Page`, which links only files that exist."""

from __future__ import annotations

import html
import json
from pathlib import Path

import _report_claims as claims_mod

CSS = """
body{font-family:system-ui,sans-serif;max-width:1120px;margin:auto;padding:0 1.2em 2em;color:#222;line-height:1.4}
h1{font-size:1.55em;margin:.6em 0 .2em}h2{font-size:1.25em;margin-top:1.8em;border-bottom:2px solid #ddd}
h3{font-size:1.05em;margin:1.2em 0 .3em}
table{border-collapse:collapse;font-size:13px;margin:.5em 0}td,th{border:1px solid #d6d6d6;padding:3px 7px;
vertical-align:top}th{background:#f3f3f3;text-align:left}td.num{text-align:right;font-variant-numeric:tabular-nums}
.verdict{display:inline-block;padding:1px 8px;border-radius:10px;font-weight:600;font-size:12px;white-space:nowrap}
.verdict.holds{background:#d9f2dd;color:#135c1f}.verdict.fails{background:#fbdcdc;color:#8a1414}
.verdict.depends{background:#fff0c8;color:#7a5400}.verdict.undecided{background:#e6e6e6;color:#333}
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
