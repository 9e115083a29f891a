"""Counterexamples searched for (toolkit.falsify): each universal claim of toolkit.falsify.problems()
decided by a search for its worst case, the robustness r = 1 - max_t |ξ(t)| minimised by scipy's
differential evolution on the batch engine for a declared budget of runs. Writes, per claim,
``--out/<claim>/``: runs/ (the search's runs, a study store: one row per evaluated point, in
order, with its robustness; ``scorbot study show runs/`` reads it), search.json (the budget, runs
to the first counterexample, the worst point), worst.json (the worst case as a scenario: ``scorbot simulate
--scenario worst.json --engine kernels`` runs it), worst.npz (its run record) and replay.json (the
worst case run again from worst.json: the same max |ξ| to 1e-9, checked here).

    python analyses/falsify.py [--claim KEY ...] [--budget N] [--seed S] [--out DIR]
    scorbot falsify CLAIM [--budget N] [--seed S] [--out DIR] [--json]     (one claim)
    (make run: the three claims, 200 runs each, about 10 s)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from toolkit import ToolkitError, falsify


def run(out="results/falsify", claims=None, budget: int = 200, seed: int = 0) -> dict:
    """toolkit.falsify.falsify for each claim (default: every searchable one) into ``out``."""
    return {key: falsify.falsify(key, Path(out), budget, seed) for key in claims or falsify.PROBLEMS}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--claim", action="append", help="claim key (repeatable; default: every searchable claim)")
    p.add_argument("--budget", type=int, default=200, help="runs per search (default 200)")
    p.add_argument("--seed", type=int, default=0, help="the optimiser's seed (default 0)")
    p.add_argument("--out", default="results/falsify", help="output folder (default results/falsify)")
    args = p.parse_args(argv)
    try:
        done = run(args.out, args.claim, args.budget, args.seed)
    except ToolkitError as exc:
        print(f"falsify: error: {exc}", file=sys.stderr)
        return 2
    for key, d in done.items():
        print(
            f"{key}: {d['runs']} runs, first counterexample at run {d['runs_to_first_counterexample']}, worst r = "
            f"{d['worst_robustness']:.4g} at {d['worst_point']}; replayed max |xi| {d['replay_max_abs_xi']:.12g}"
        )
    print(f"wrote {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
