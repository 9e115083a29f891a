"""Benchmark of the coupling sweep (not a test): wall time of the 20 x 20 sweep (400 references
x 10^4 samples = 4e6 states) on the closed form, median over repeats, plus one reference through
Pinocchio and through the closed form for comparison. Goal: sweep <= 10 s on 2 cores.

    python analyses/bench_coupling.py [--repeat R] [--out DIR]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from _timing import median_time

from toolkit import load_model
from toolkit.closed_form import planar2r_point_masses
from toolkit.coupling import SWEEP_AMPLITUDES, SWEEP_FREQUENCIES, coupling_sweep, sine_trajectory
from toolkit.decentralized import Split, decentralize
from toolkit.dynamics import Dynamics
from toolkit.io import write_json


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeat", type=int, default=3, help="timings per quantity; the median is reported (default 3)")
    p.add_argument("--out", default="results/bench", help="output folder (default results/bench)")
    args = p.parse_args(argv)
    if args.repeat < 1:
        print("bench_coupling: error: --repeat must be positive", file=sys.stderr)
        return 2
    arm, split = planar2r_point_masses(), Split()
    sweep = median_time(lambda: coupling_sweep(arm, split, SWEEP_AMPLITUDES, SWEEP_FREQUENCIES), args.repeat)
    _, q, dq, ddq = sine_trajectory(0.1, 0.4, 10.0)
    dyn = Dynamics(load_model(geometry=False))
    one_pin = median_time(lambda: decentralize(dyn, split, q, dq, ddq), args.repeat)
    one_cf = median_time(lambda: decentralize(arm, split, q, dq, ddq), args.repeat)
    res = {
        "sweep_20x20_s": sweep,
        "states": 400 * len(q),
        "states_per_s": 400 * len(q) / sweep,
        "one_reference_pinocchio_s": one_pin,
        "one_reference_closed_form_s": one_cf,
        "repeat": args.repeat,
    }
    print(f"20 x 20 sweep ({res['states']:.0f} states): {sweep:.2f} s median ({res['states_per_s']:.3g} states/s)")
    print(f"one reference (1e4 samples): Pinocchio {one_pin:.3f} s, closed form {one_cf:.4f} s")
    write_json(Path(args.out) / "bench_coupling.json", res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
