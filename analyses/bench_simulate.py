"""Benchmark of the sampled-data simulator (not a test: numbers are reported, not asserted).

For each integrator setting: the wall time of a run of the paper's scenario with the PD
controller on the reference path (``run(scenario)``: the compiled loop with Pinocchio's ABA;
median over repeats; real-time factor = simulated / wall time), and the max
|q - q_Radau| when the run's held torques are replayed through scipy's Radau (rtol 1e-10,
atol 1e-12, restarted every sample). Goals: <= 1e-6 rad over 10 s, and >= 20x
real time (<= 0.5 s of wall time for 10 s) at the default settings.

    python analyses/bench_simulate.py [--duration S] [--repeat R] [--out DIR]
Writes ``results/bench/bench_simulate.json``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from toolkit import load_model
from toolkit.friction import LuGre
from toolkit.io import write_json
from toolkit.plant import IntegratorSettings, Plant
from toolkit.reference_integrator import replay_reference
from toolkit.runner import run as run_scenario
from toolkit.scenario import paper_scenario

SETTINGS = {
    "plain (no refinement)": IntegratorSettings(refine=1),
    "default": IntegratorSettings(),
    "refine 4": IntegratorSettings(refine=4),
    "2 substeps, refine 2": IntegratorSettings(substeps=2, refine=2),
}


def run(duration: float = 10.0, repeat: int = 5) -> dict:
    robot = load_model(geometry=False)
    out = {"duration": duration, "repeat": repeat, "settings": {}}
    for name, st in SETTINGS.items():
        plant = Plant(robot, LuGre(), settings=st)  # the full ODE of the Radau replay
        sc = paper_scenario("pd").with_changes(
            [f"duration={duration}", f"plant.integrator.substeps={st.substeps}", f"plant.integrator.refine={st.refine}"]
        )
        run_scenario(sc.set("duration", 0.01))  # the compiled loop loaded (or compiled) before timing
        walls = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            rec = run_scenario(sc)
            walls.append(time.perf_counter() - t0)
        refined = int(rec.meta["integrator"]["refined_steps"])
        wall = statistics.median(walls)
        t0 = time.perf_counter()
        X = replay_reference(plant, rec)
        ref_wall = time.perf_counter() - t0
        err = np.abs(X[:, :2] - rec.q).max(axis=0)
        out["settings"][name] = {
            **asdict(st),
            "wall_median_s": wall,
            "real_time_factor": duration / wall,
            "refined_fraction": refined / rec.steps,
            "max_abs_q_error_rad": err.tolist(),
            "max_abs_dq_error_rad_s": np.abs(X[:, 2:4] - rec.dq).max(axis=0).tolist(),
            "radau_wall_s": ref_wall,
        }
        print(
            f"{name:<24} wall {wall:6.3f} s ({duration / wall:5.1f}x real time), "
            f"refined {refined / rec.steps:5.3f}, "
            f"max |q - q_Radau| = {err.max():.2e} rad (Radau took {ref_wall:.0f} s)",
            flush=True,
        )
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--duration", type=float, default=10.0, help="simulated time of each run [s] (default 10)")
    p.add_argument("--repeat", type=int, default=5, help="runs per setting; the median is reported (default 5)")
    p.add_argument("--out", default="results/bench", help="output folder (default results/bench)")
    args = p.parse_args(argv)
    if not (args.duration > 0 and args.repeat >= 1):
        print("bench_simulate: error: --duration and --repeat must be positive", file=sys.stderr)
        return 2
    write_json(Path(args.out) / "bench_simulate.json", run(args.duration, args.repeat))
    return 0


if __name__ == "__main__":
    sys.exit(main())
