"""Audit of the paper (toolkit/PAPER.md §10 and earlier findings): each item a function of the audit
context that returns its numbers and the registry claims they decide (toolkit.claims_registry);
the verdicts and sentences are computed by toolkit.claims. Reads the
reproduction's run records (run ``reproduce_paper.py`` first; they are made here if missing) and
runs only the variants it needs (cached, so that items share runs).

Items, by module (each runnable alone: ``--item NAME``, or ``--module NAME``):

* ``audit_paper``: the printed C, G1(0) against Fig. 6, the BSMC readings, printed SMC/FTSMC
  forms, objective (2), LuGre stick-slip, BSMC's bursts, the log-type BLF of Remark 1;
* ``audit_hypotheses``: plant hypotheses (a) printed, (b) horizontal, (c) gravity compensated
  outside, (d) motor side, against Figs. 3-6; the FTSMC droop;
* ``audit_calibrate``: the figure fits calibrated: each hypothesis' free parameters (gravity
  scale, friction scale, RBF lattice and width, adaptation gain scales, a gear ratio) searched
  within declared ranges for the best fit of Figs. 3-6 (``--full``: a ten times larger search);
* ``audit_gains``: the gain readings of Section 4, the SMC/FTSMC gain rules, varsigma chosen by a
  stated criterion;
* ``audit_chatter``: three chattering measures, the "less chattering" claim per measure;
* ``audit_theory``: V of eq. 24 with the known model (eqs. 30-34), the full V of eq. 24 along
  BSMC's runs (eqs. 30, 31, 33, 34), eq. 32, the network's W* and residual (eqs. 13-15);
* ``audit_readings``: eq. 41's clauses, equation numbering, provenance, figure files, the
  readings section (toolkit/PAPER.md §13).

Writes ``results/audit/``: audit.json (every item: what it checks, measured, the registry claims
it decides with their evidence numbers, and the computed sentences), audit.csv (item, claim,
sentences), plant_hypotheses.csv/json, figure_fits.csv, figure_fit_summary.csv,
figure_calibration.csv (Fig. 6's gear ratio), figure_calibration_search.csv (every figure's and
hypothesis' best parameters in its family), figure_calibration_sets.csv (every set evaluated),
gain_readings.csv, varsigma.csv/json (+ varsigma.png/svg), chattering.csv, network_fit.csv,
theory_known_model.json, eq33_bsmc.csv and theory_bsmc_V.json (eqs. 30-34 along BSMC),
READINGS.md (a copy of toolkit/PAPER.md §13, "Readings and corrections"). The variant runs
(about 30) last ``--duration`` (default the paper's 10 s; about 40 s of one core for every item),
made first over ``--workers`` forked processes; the known-model runs last 0.5 s at 10 kHz.

    python analyses/audit.py [--reproduction DIR] [--out DIR] [--duration S] [--workers N]
                             [--item NAME] [--module NAME] [--list] [--full]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import audit_calibrate
import audit_chatter
import audit_gains
import audit_hypotheses
import audit_paper
import audit_readings
import audit_theory
from audit_common import Context

from toolkit import ToolkitError
from toolkit.io import write_csv, write_json, write_text

MODULES = {
    "audit_paper": audit_paper,
    "audit_hypotheses": audit_hypotheses,
    "audit_calibrate": audit_calibrate,
    "audit_gains": audit_gains,
    "audit_chatter": audit_chatter,
    "audit_theory": audit_theory,
    "audit_readings": audit_readings,
}


def all_items() -> dict:
    """{function name: function} of every item, in order."""
    return {f.__name__: f for m in MODULES.values() for f in m.ITEMS}


def run(
    repro="results/reproduction", out="results/audit", duration=10.0, only=None, quiet=False, workers=2, full=False
) -> list[dict]:
    """Run the items (``only``: a list of function names; default all) and write the outputs.
    duration [s]: of the variant runs (and of the reproduction, if its records are missing);
    workers: forked processes that make the variant runs of the selected items' modules first;
    full: the larger searches (the figure calibration's BUDGET_FULL sets per hypothesis)."""
    ctx = Context(Path(repro), Path(out), float(duration), quiet, full=bool(full))
    ctx.out.mkdir(parents=True, exist_ok=True)
    funcs = all_items()
    chosen = list(funcs) if not only else only
    unknown = [n for n in chosen if n not in funcs]
    if unknown:
        raise ToolkitError(f"unknown audit item {unknown[0]!r}; items: {', '.join(funcs)}")
    mods = {funcs[n].__module__ for n in chosen}
    ctx.prefetch([k for name, m in MODULES.items() if name in mods for k in m.variants(ctx)], workers)
    items = [funcs[n](ctx) | {"function": n} for n in chosen]
    if not only:
        write_json(ctx.out / "audit.json", {"items": items})
        write_csv(
            ctx.out / "audit.csv", ["item", "claim", "verdict"], [[i["item"], i["claim"], i["verdict"]] for i in items]
        )
        sec = audit_readings.readings_section()
        if sec is not None:
            write_text(ctx.out / "READINGS.md", sec)
    return items


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--reproduction",
        default="results/reproduction",
        help="folder of reproduce_paper.py's outputs, run records under runs/ (default results/reproduction)",
    )
    p.add_argument("--out", default="results/audit", help="output folder (default results/audit)")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time of the variant runs [s] (default 10)")
    p.add_argument("--workers", type=int, default=2, help="forked processes for the variant runs (default 2)")
    p.add_argument("--item", action="append", help="run only this item function (repeatable); see --list")
    p.add_argument("--module", choices=sorted(MODULES), help="run only this module's items")
    p.add_argument("--list", action="store_true", help="list the item functions and exit")
    p.add_argument(
        "--full",
        action="store_true",
        help="the larger searches: the figure calibration at 480 sets per hypothesis (about 70 s of CPU more)",
    )
    args = p.parse_args(argv)
    if args.list:
        for name, f in all_items().items():
            print(f"{f.__module__}.{name}")
        return 0
    only = args.item or ([f.__name__ for f in MODULES[args.module].ITEMS] if args.module else None)
    try:
        if not args.duration > 0:
            raise ToolkitError(f"--duration must be positive, got {args.duration}")
        if args.workers < 1:
            raise ToolkitError(f"--workers must be at least 1, got {args.workers}")
        items = run(args.reproduction, args.out, args.duration, only, workers=args.workers, full=args.full)
    except ToolkitError as exc:
        print(f"audit: error: {exc}", file=sys.stderr)
        return 2
    for i in items:
        print(f"- {i['item']}: {i['verdict']}")
    print(f"wrote {args.out}/" if not only else "(a selection: audit.json not rewritten)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
