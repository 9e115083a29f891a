"""Benchmark of the model layer (not a test: timings are reported, never asserted).

States per second for M, C and G of the bundled Scorbot through (a) a Python loop over
Pinocchio calls, (b) Pinocchio's batched ``rneaInParallel`` / ``abaInParallel`` where they
apply, (c) the vectorised closed form; and the wall time of the whole consistency check over
10^5 states (goal: <= 1 s on 2 cores). Medians over repeats.

    python analyses/bench_model.py [--states N] [--repeat R] [--out DIR]
Writes ``results/bench/bench_model.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pinocchio as pin
from _timing import median_time

from toolkit import closed_form as cf
from toolkit import load_model
from toolkit.consistency import consistency_check
from toolkit.dynamics import Dynamics
from toolkit.io import write_json
from toolkit.sampling import random_states


def run(n: int = 100_000, repeat: int = 5) -> dict:
    robot = load_model(geometry=False)
    dyn = Dynamics(robot)
    q, dq = random_states(robot, n, seed=0)
    m, d = robot.model, dyn.data
    n_loop = min(n, 20_000)
    ql, dql = q[:n_loop], dq[:n_loop]

    def loop(f):
        def run_loop():
            for k in range(n_loop):
                f(ql[k], dql[k])

        return run_loop

    arm = cf.planar2r_point_masses()
    cases = {
        "M: Python loop over pin.crba": (loop(lambda a, b: pin.crba(m, d, a)), n_loop),
        "C: Python loop over pin.computeCoriolisMatrix": (
            loop(lambda a, b: pin.computeCoriolisMatrix(m, d, a, b)),
            n_loop,
        ),
        "G: Python loop over pin.computeGeneralizedGravity": (
            loop(lambda a, b: pin.computeGeneralizedGravity(m, d, a)),
            n_loop,
        ),
        "tau: Python loop over pin.rnea": (loop(lambda a, b: pin.rnea(m, d, a, b, b)), n_loop),
        "G: rneaInParallel": (lambda: dyn.gravity(q), n),
        "M: rneaInParallel columns": (lambda: dyn.mass_matrix_from_rnea(q), n),
        "C dq: rneaInParallel": (lambda: dyn.coriolis_times_dq(q, dq), n),
        "ddq: abaInParallel": (lambda: dyn.aba(q, dq, dq), n),
        "M: closed form (eq. 40, numpy)": (lambda: cf.eq40_mass_matrix(q), n),
        "C: closed form (Christoffel, numpy)": (lambda: arm.coriolis(q, dq), n),
        "G: closed form (eq. 40, numpy)": (lambda: cf.eq40_gravity(q), n),
    }
    rates = {}
    for name, (fn, count) in cases.items():
        fn()  # warm-up (pool creation, caches)
        t = median_time(fn, repeat)
        rates[name] = {"states": count, "median_s": t, "states_per_s": count / t}
    check_cf = median_time(lambda: consistency_check(robot, n=n, mdot="closed_form", dyn=dyn), max(1, repeat // 2))
    check_cf2 = median_time(
        lambda: consistency_check(robot, n=n, mdot="closed_form", dyn=dyn, workers=2), max(1, repeat // 2)
    )
    check_pin = median_time(lambda: consistency_check(robot, n=n, mdot="pinocchio", dyn=dyn), 1)
    return {
        "n_states": n,
        "repeat": repeat,
        "threads": dyn.threads,
        "rates": rates,
        "consistency_check_s": {
            "dM/dt from the closed form": check_cf,
            "dM/dt from the closed form, loops over 2 forked processes": check_cf2,
            "dM/dt from Pinocchio RNEA derivatives": check_pin,
        },
        "goal": "consistency check over 1e5 states <= 1 s on 2 cores",
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--states", type=int, default=100_000, help="random states per timing (default 100000)")
    p.add_argument("--repeat", type=int, default=5, help="timings per quantity; the median is reported (default 5)")
    p.add_argument("--out", default="results/bench", help="output folder (default results/bench)")
    args = p.parse_args(argv)
    if args.states < 1 or args.repeat < 1:
        print("bench_model: error: --states and --repeat must be positive", file=sys.stderr)
        return 2
    res = run(args.states, args.repeat)
    for name, r in res["rates"].items():
        print(
            f"{name:<52} {r['states_per_s']:>14,.0f} states/s  (median {r['median_s'] * 1e3:8.2f} ms for {r['states']})"
        )
    for name, t in res["consistency_check_s"].items():
        print(f"consistency check over {res['n_states']} states, {name}: {t:.3f} s")
    write_json(Path(args.out) / "bench_model.json", res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
