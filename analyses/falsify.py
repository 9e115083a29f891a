"""Counterexamples searched for (toolkit.falsify): each universal claim of toolkit.falsify.problems()
decided by a search for its worst case, the robustness r = 1 - max_t |ξ(t)| minimised by scipy's
differential evolution on the batch engine for a declared budget of runs. Writes, per claim,
``--out/<claim>/``: search.json (every evaluated point and its robustness, in order; the budget;
runs to the first counterexample), worst.json (the worst case as a scenario: ``scorbot simulate
--scenario worst.json --engine kernels`` runs it), worst.npz (its run record) and replay.json (the
worst case run again from worst.json: the same max |ξ| to 1e-9, checked here).

    python analyses/falsify.py [--claim KEY ...] [--budget N] [--seed S] [--out DIR]
    (make run: the three claims, 200 runs each, about 10 s)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from toolkit import ToolkitError, falsify
from toolkit.io import write_json, write_text
from toolkit.runner import run as run_scenario

REPLAY_TOL = 1e-9  # 1: the stored worst case must replay to the same max |xi| within this


def run(out="results/falsify", claims=None, budget: int = 200, seed: int = 0) -> dict:
    out = Path(out)
    probs = falsify.problems()
    done = {}
    for key in claims or falsify.PROBLEMS:
        if key not in probs:
            raise ToolkitError(f"no search for claim {key!r}; searchable: {', '.join(probs)}")
        p = probs[key]
        res = falsify.search(p, budget=budget, seed=seed)
        sc = p.scenario(res.points[res.worst])
        text = sc.to_json()
        folder = out / key
        folder.mkdir(parents=True, exist_ok=True)
        write_text(folder / "worst.json", text)
        run_scenario(sc, engine="kernels").save(folder / "worst.npz")
        again = falsify.replay(text)
        found = 1.0 - float(res.r[res.worst])
        ok = abs(again - found) <= REPLAY_TOL * max(1.0, abs(found))
        write_json(folder / "replay.json", {"max_abs_xi_search": found, "max_abs_xi_replay": again, "tol": REPLAY_TOL})
        if not ok:
            raise ToolkitError(f"{key}: the worst case replays to max |xi| {again}, the search found {found}")
        d = res.as_dict() | {"worst_scenario": f"falsify/{key}/worst.json", "replay_max_abs_xi": again}
        write_json(folder / "search.json", d)
        done[key] = d
    return done


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--claim", action="append", help="claim key (repeatable; default: every searchable claim)")
    p.add_argument("--budget", type=int, default=200, help="runs per search (default 200)")
    p.add_argument("--seed", type=int, default=0, help="the optimiser's seed (default 0)")
    p.add_argument("--out", default="results/falsify", help="output folder (default results/falsify)")
    args = p.parse_args(argv)
    try:
        if args.budget < 1:
            raise ToolkitError(f"--budget must be at least 1, got {args.budget}")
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
