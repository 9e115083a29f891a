"""Model check: Pinocchio's M, C, G of the bundled Scorbot URDF against eq. 40 of the paper
(Table 1's numbers) and against Pinocchio's own identities.

Writes ``results/model_check/``: ``consistency.csv`` and ``consistency.json`` (per quantity
the max absolute and relative error over the sample; the skew-symmetry residual of
dM/dt - 2C for Pinocchio's C and for the printed C), and ``model_check.png/.svg`` (error
distributions; printed-minus-Christoffel C over q2); ``arms.csv`` and ``arms.json``: the
same table for example-robot-data's serial arms (UR5, xArm 7, Panda with its fingers locked,
Z1, SO-101: Pinocchio against its identities, M's smallest eigenvalue, the skew residual).

    python analyses/model_check.py [--states N] [--seed S] [--urdf PATH] [--out DIR] [--arms NAME ...]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from toolkit import ToolkitError, load_model
from toolkit.commands_model import format_report
from toolkit.consistency import consistency_check
from toolkit.io import write_csv, write_json
from toolkit.params import PAPER_ARM
from toolkit.plotting import model_check_figure, save_figure
from toolkit.robots import ERD_ARMS, example_robot_data_urdf
from toolkit.sampling import random_states


def run(states: int = 10_000, seed: int = 0, urdf: str | None = None, out: str | Path = "results/model_check"):
    out = Path(out)
    robot = load_model(urdf, geometry=False)
    report = consistency_check(robot, n=states, seed=seed)
    rows = [[r.quantity, r.reference, r.unit, r.max_abs, r.max_rel, r.expect] for r in report.rows]
    rows.append(
        [
            "skew residual max|N+N^T| (Pinocchio C)",
            "0 (skew-symmetric)",
            "kg m^2/s",
            report.skew["pinocchio"],
            "",
            "equal",
        ]
    )
    if report.skew["printed"] is not None:
        rows.append(
            [
                "skew residual max|N+N^T| (printed C)",
                "0 (skew-symmetric)",
                "kg m^2/s",
                report.skew["printed"],
                "",
                "differ",
            ]
        )
    write_csv(out / "consistency.csv", ["quantity", "reference", "unit", "max_abs", "max_rel", "expect"], rows)
    write_json(out / "consistency.json", report.as_dict())
    q, _ = random_states(robot, states, seed)
    v = PAPER_ARM.values()
    h = v["m2"] * v["L1"] * v["L2"] * np.sin(q[:, 1])
    save_figure(model_check_figure(report, q[:, 1], h), out / "model_check")
    return report


def arms(states: int = 2000, seed: int = 0, out: str | Path = "results/model_check", names=None) -> dict:
    """The consistency table on each arm of :data:`toolkit.robots.ERD_ARMS` (``names``: a subset)."""
    out = Path(out)
    rows, result = [], {}
    for name, rel, lock in ERD_ARMS:
        if names and name not in names:
            continue
        robot = load_model(example_robot_data_urdf(rel), geometry=False, lock=list(lock), chain=True)
        report = consistency_check(robot, n=states, seed=seed)
        result[name] = report.as_dict() | {"urdf": rel, "locked": dict(robot.locked)}
        for r in report.rows:
            rows.append([name, robot.n, r.quantity, r.reference, r.unit, r.max_abs, r.max_rel])
        rows.append([name, robot.n, "skew residual max|N+N^T|", "0", "kg m^2/s", report.skew["pinocchio"], ""])
        rows.append([name, robot.n, "min eigenvalue of M", "> 0", "kg m^2", report.spd["min_eigenvalue"], ""])
    write_csv(out / "arms.csv", ["arm", "n", "quantity", "reference", "unit", "max_abs", "max_rel"], rows)
    write_json(out / "arms.json", {"arms": result, "states": states, "seed": seed})
    return result


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--states", type=int, default=10_000, help="random states of the check (default 10000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random states (default 0)")
    p.add_argument("--urdf", default=None, help="URDF of a 2-DoF arm (default: the bundled Scorbot)")
    p.add_argument("--out", default="results/model_check", help="output folder (default results/model_check)")
    p.add_argument(
        "--arms",
        nargs="*",
        metavar="NAME",
        help=f"example-robot-data arms of arms.csv, over min(N, 2000) states (default all: "
        f"{', '.join(a[0] for a in ERD_ARMS)}; none: skip)",
    )
    args = p.parse_args(argv)
    try:
        if args.states < 1:
            raise ToolkitError(f"--states must be positive, got {args.states}")
        report = run(args.states, args.seed, args.urdf, args.out)
        tables = {} if args.arms == [] else arms(min(args.states, 2000), args.seed, args.out, args.arms)
    except ToolkitError as exc:
        print(f"model_check: error: {exc}", file=sys.stderr)
        return 2
    print(format_report(report))
    for name, t in tables.items():
        worst = max(t["rows"], key=lambda r: r["max_rel"] or 0)
        print(
            f"{name} ({t['n_joints']} joints): worst row {worst['quantity']} vs {worst['reference']} "
            f"{worst['max_rel']:.3e} relative; min eigenvalue of M {t['mass_matrix']['min_eigenvalue']:.4g} kg m^2"
        )
    print(f"wrote {args.out}/consistency.csv, consistency.json, model_check.png, model_check.svg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
