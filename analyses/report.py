"""The one-page report of the main job: ``results/index.html``, with the consistency table, the
coupling figures, the reproduction's figures and metrics, the audit's verdicts and the replay of
the three controllers (``results/replay/replay.html``, embedded and linked). Reads what the other
analyses wrote; writes the replay if its records exist.

    python analyses/report.py [--results DIR] [--fps N]
"""

from __future__ import annotations

import argparse
import html
import json
import sys
from pathlib import Path

from toolkit import ToolkitError, __version__
from toolkit.io import write_text
from toolkit.record import load_record
from toolkit.replay import replay_html


def _fmt(x) -> str:
    if x is None:
        return "–"
    if isinstance(x, float):
        return f"{x:.4g}"
    return html.escape(str(x))


def _table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_fmt(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _fig(rel: str, caption: str) -> str:
    cap = html.escape(caption)
    return f'<figure><a href="{rel}"><img src="{rel}" alt="{cap}"></a><figcaption>{cap}</figcaption></figure>'


def write_replay(results: Path, fps: float) -> dict | None:
    runs = results / "reproduction" / "runs"
    names = ("smc", "ftsmc", "bsmc")
    if not all((runs / f"{n}.npz").is_file() for n in names):
        return None
    page, info = replay_html(
        {n: load_record(runs / f"{n}.npz") for n in names},
        fps=fps,
        title="Scorbot: SMC, FTSMC and BSMC on the paper's scenario",
    )
    write_text(results / "replay" / "replay.html", page)
    return {"size_bytes": len(page.encode("utf-8")), "duration": info.duration}


def build(results: Path, fps: float = 30.0) -> Path:
    parts = [
        f"<h1>Scorbot toolkit {__version__}: main job</h1>",
        "<p>Han, Cheong &amp; Lee (2013), doi:10.1155/2013/978241. SI units throughout.</p>",
    ]
    mc = results / "model_check" / "consistency.json"
    if mc.is_file():
        d = json.loads(mc.read_text())
        parts.append(f"<h2>Model check ({d['n_states']} states, closed form {html.escape(d['closed_form'])})</h2>")
        parts.append(
            _table(
                ["quantity", "reference", "unit", "max abs", "max rel", "expect"],
                [
                    [r["quantity"], r["reference"], r["unit"], r["max_abs"], r["max_rel"], r["expect"]]
                    for r in d["rows"]
                ],
            )
        )
        sk = d["skew_residual"]
        parts.append(
            f"<p>Skew residual max|N + N<sup>T</sup>|, N = Ṁ − 2C: Pinocchio's C {_fmt(sk['pinocchio'])}, "
            f"printed C {_fmt(sk['printed'])} kg m²/s.</p>"
        )
        parts.append(_fig("model_check/model_check.png", "error distributions; printed minus Christoffel C"))
    cp = results / "coupling" / "reference.json"
    if cp.is_file():
        d = json.loads(cp.read_text())
        parts.append("<h2>Coupling term R<sub>i</sub> (eq. 3) on the paper's reference</h2>")
        keys = ["tau", "R", "inertial", "mismatch", "velocity", "gravity"]
        parts.append(
            _table(
                ["joint", *[f"peak {k} [N m]" for k in keys], "peak |R|/|τ|"],
                [[j["name"], *[j["peak"][k] for k in keys], j["peak_ratio_R_tau"]] for j in d["joints"]],
            )
        )
        for rel, cap in (
            ("coupling/coupling_joint1.png", "joint 1: τ, R and its parts"),
            ("coupling/coupling_joint2.png", "joint 2: τ, R and its parts"),
            ("coupling/sweep.png", "sweep over amplitude and frequency"),
            ("coupling/nominal.png", "against the nominal configuration"),
        ):
            parts.append(_fig(rel, cap))
    mt = results / "reproduction" / "metrics.json"
    if mt.is_file():
        d = json.loads(mt.read_text())
        parts.append("<h2>Reproduction of Figs. 3–6</h2>")
        keys = list(d["units"])
        rows = [
            [name, d["joints"][i], *[j[k] for k in keys]]
            for name, c in d["controllers"].items()
            for i, j in enumerate(c["joints"])
        ]
        parts.append(_table(["controller", "joint", *keys], rows))
        parts.append("<p>Units: " + "; ".join(f"{k}: {html.escape(v)}" for k, v in d["units"].items()) + "</p>")
        for stem, cap in (
            ("fig3_tracking_smc_ftsmc", "Fig. 3: SMC and FTSMC tracking"),
            ("fig4_tracking_bsmc", "Fig. 4: BSMC tracking"),
            ("fig5a_errors", "Fig. 5a: errors and ±ρ"),
            ("fig5_xi", "|ξ|"),
            ("fig5bc_adaptation", "Fig. 5b, c: ‖Ŵ‖ and σ̂"),
            ("fig6_inputs", "Fig. 6: control inputs"),
        ):
            parts.append(_fig(f"reproduction/{stem}.png", cap))
    au = results / "audit" / "audit.json"
    if au.is_file():
        items = json.loads(au.read_text())["items"]
        parts.append("<h2>Audit of the paper</h2>")
        parts.append(_table(["item", "claim", "verdict"], [[i["item"], i["claim"], i["verdict"]] for i in items]))
        parts.append(_fig("audit/varsigma.png", "BSMC's max |ξ| against the boundary layer ς"))
    rp = write_replay(results, fps)
    if rp:
        parts.append(
            f"<h2>Replay</h2><p><a href='replay/replay.html'>replay/replay.html</a> "
            f"({rp['size_bytes'] / 1e6:.2f} MB, {rp['duration']:.1f} s; offline, no server).</p>"
            "<iframe src='replay/replay.html' style='width:100%;height:600px;border:1px solid #ccc'></iframe>"
        )
    page = (
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>Scorbot toolkit: main job</title><style>"
        "body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}table{border-collapse:collapse;"
        "font-size:12px;margin:1em 0}td,th{border:1px solid #ccc;padding:2px 6px}figure{display:inline-block;"
        "width:48%;margin:0.5%}figure img{width:100%}figcaption{font-size:12px;color:#444}</style></head><body>"
        + "\n".join(parts)
        + "</body></html>"
    )
    return write_text(results / "index.html", page)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--results", default="results")
    p.add_argument("--fps", type=float, default=30.0)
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
