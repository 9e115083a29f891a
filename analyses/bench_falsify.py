"""Search against random sampling for counterexamples (toolkit.falsify): on each searchable claim,
differential evolution and uniform random search with the same budget of runs, over ``--seeds``
seeds; per claim and method the median (and range) over the seeds of the runs to the first
counterexample (a search that finds none within the budget counts as budget + 1, and the number
of such seeds is given) and of the worst robustness r = 1 - max_t |ξ(t)| found. Writes
``results/bench/falsify.json`` and ``falsify.csv``. Timings are reported, never asserted.

    python analyses/bench_falsify.py [--budget N] [--seeds K] [--out DIR]   (defaults 200, 10: ~3 min)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from toolkit import falsify
from toolkit.io import write_csv, write_json


def bench(budget: int = 200, seeds: int = 10, claims=None) -> dict:
    probs = falsify.problems()
    out = {"budget": budget, "seeds": seeds, "claims": {}}
    for key in claims or falsify.PROBLEMS:
        per = {}
        for name, f in (("differential evolution", falsify.search), ("random", falsify.random_search)):
            first, worst, t0 = [], [], time.perf_counter()
            for s in range(seeds):
                r = f(probs[key], budget=budget, seed=s)
                first.append(r.first_counterexample)
                worst.append(float(r.r.min()))
            runs = np.array([budget + 1 if k is None else k for k in first])
            per[name] = {
                "runs_to_first_counterexample": first,
                "median_runs_to_first": float(np.median(runs)),
                "range_runs_to_first": [int(runs.min()), int(runs.max())],
                "seeds_without_counterexample": int(sum(k is None for k in first)),
                "worst_robustness": worst,
                "median_worst_robustness": float(np.median(worst)),
                "wall_time_s": time.perf_counter() - t0,
            }
        out["claims"][key] = {"domain": probs[key].text, **per}
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--budget", type=int, default=200, help="runs per search (default 200)")
    p.add_argument("--seeds", type=int, default=10, help="seeds per method (default 10)")
    p.add_argument("--out", default="results/bench", help="output folder (default results/bench)")
    args = p.parse_args(argv)
    d = bench(args.budget, args.seeds)
    rows = []
    for key, c in d["claims"].items():
        for m in ("differential evolution", "random"):
            v = c[m]
            rows.append(
                [key, m, d["budget"], d["seeds"], v["median_runs_to_first"], *v["range_runs_to_first"]]
                + [v["seeds_without_counterexample"], v["median_worst_robustness"], v["wall_time_s"]]
            )
            print(
                f"{key:<27} {m:<23} median runs to first counterexample {v['median_runs_to_first']:>6.1f} "
                f"(range {v['range_runs_to_first']}, none in {v['seeds_without_counterexample']} seeds), median worst "
                f"r {v['median_worst_robustness']:.4g}, {v['wall_time_s']:.1f} s"
            )
    out = Path(args.out)
    write_json(out / "falsify.json", d)
    write_csv(
        out / "falsify.csv",
        ["claim", "method", "budget", "seeds", "median_runs_to_first", "min_runs_to_first", "max_runs_to_first"]
        + ["seeds_without_counterexample", "median_worst_robustness", "wall_time_s"],
        rows,
    )
    print(f"wrote {out}/falsify.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
