"""The decentralized split (eqs. 2-3): how large the coupling term R_i is on the paper's
reference, where it comes from, how it depends on the reference and on the nominal
configuration, and the bounds the paper assumes (eqs. 4-5).

Writes ``results/coupling/``:
  reference.csv/.json       peak and RMS of tau_i, R_i and its four parts, |R_i|/|tau_i| (paper's reference)
  splits.csv                peak |R_i| for each split (frozen/constant) x C (Christoffel/printed)
  coupling_joint{1,2}.png/svg   tau_i, R_i and its parts over time
  sweep.json, sweep.png/svg     20 x 20 sweep of A in [0.01, 1] rad, f in [0.05, 2] Hz
  nominal.json, nominal.png/svg peak |R_i| against the nominal configuration q̄
  bounds.json               lambda_l, lambda_h of eq. 4; rho_u of eq. 5 over two stated envelopes
  check.json                the closed form used for speed against Pinocchio on the reference
  arms.csv/.json            the same question on example-robot-data's serial arms (UR5, xArm 7, Panda
                            with its fingers locked, Z1, SO-101): peak and RMS of R_i against tau_i per
                            joint along q_d,i = c_i + A sin(2 pi f t) (the paper's A and f, c_i = 0 or the
                            middle of the joint's range), and the bounds of eqs. 4-5 (sampled, Pinocchio)

    python analyses/coupling.py [--out DIR] [--duration S] [--grid N] [--arms NAME ...]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from toolkit import ToolkitError, load_model
from toolkit.commands_coupling import BOUND_SAMPLES
from toolkit.consistency import closed_form_for
from toolkit.coupling import (
    KEYS,
    PAPER_AMPLITUDE,
    PAPER_FREQUENCY,
    SWEEP_AMPLITUDES,
    SWEEP_FREQUENCIES,
    coupling_on_reference,
    coupling_sweep,
    fu_bound,
    fu_bound_sampled,
    inertia_bounds,
    inertia_bounds_sampled,
    nominal_sweep,
    reference_center,
    reference_envelope,
    sine_trajectory,
)
from toolkit.decentralized import Split, decentralize
from toolkit.dynamics import Dynamics
from toolkit.friction import LuGre
from toolkit.io import write_csv, write_json
from toolkit.plotting import coupling_sweep_figure, coupling_time_figure, nominal_figure, save_figure
from toolkit.progress import Progress
from toolkit.robots import ERD_ARMS, example_robot_data_urdf

ARM_COLUMNS = [
    "arm",
    "joint",
    "peak_tau_N_m",
    "peak_R_N_m",
    "peak_ratio_R_tau",
    "rms_tau_N_m",
    "rms_R_N_m",
    "rms_ratio_R_tau",
    "dominant_part",
    "lambda_l_kg_m2",
    "lambda_h_kg_m2",
    "rho_u_rad_s2",
]

ENVELOPES = {
    "paper reference": {
        "q_lo": [-0.25, -0.25],
        "q_hi": [0.25, 0.25],
        "V": 0.5,
        "A": 2.0,
        "source": "choice: the paper's reference (|q_d| <= 0.1 rad, |q_d'| <= 0.25 rad/s, |q_d''| <= 0.63 rad/s^2) "
        "with margin for the initial error and the funnel",
    },
    "joint range": {
        "q_lo": None,
        "q_hi": None,
        "V": 3.0,
        "A": 10.0,
        "source": "choice: the URDF's joint limits, its velocity limit 3 rad/s, |q''| <= 10 rad/s^2",
    },
}


def arms(out="results/coupling", duration=10.0, names=None, samples=10 * BOUND_SAMPLES, quiet=False) -> dict:
    """Peak and RMS of R_i against tau_i per joint, and the eq. 4-5 bounds, on the serial arms
    of :data:`toolkit.robots.ERD_ARMS` (``names``: a subset); the same reference as ``scorbot
    coupling --urdf ARM [--lock ...]``. Writes arms.csv and arms.json; returns the JSON object."""
    out = Path(out)
    log = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    A, f = float(PAPER_AMPLITUDE), float(PAPER_FREQUENCY)
    result, rows = {}, []
    for name, rel, lock in ERD_ARMS:
        if names and name not in names:
            continue
        t0 = time.perf_counter()
        robot = load_model(example_robot_data_urdf(rel), geometry=False, lock=list(lock), chain=True)
        dyn = Dynamics(robot)
        center = reference_center(robot.lower, robot.upper, A)
        split = Split(nominal=tuple(center))
        rep = coupling_on_reference(dyn, split, A, f, duration=duration, center=center)
        d = rep.as_dict(robot.joint_names)
        env = reference_envelope(A, f, center, robot.lower, robot.upper)
        d["bounds"] = {
            "eq4": inertia_bounds_sampled(dyn, split, robot.lower, robot.upper, samples),
            "eq5": fu_bound_sampled(dyn, split, env, samples),
        }
        d["urdf"], d["locked"] = rel, dict(robot.locked)
        d["command"] = f"scorbot coupling --urdf {rel}" + "".join(f" --lock {x}" for x in lock)
        d["wall_time_s"] = time.perf_counter() - t0
        result[name] = d
        lam, rho = d["bounds"]["eq4"]["M_ii_over_joint_range"], d["bounds"]["eq5"]["rho_u"]
        for i, j in enumerate(d["joints"]):
            dominant = max(KEYS[2:], key=lambda k: j["peak"][k])
            rows.append(
                [name, j["name"], j["peak"]["tau"], j["peak"]["R"], j["peak_ratio_R_tau"], j["rms"]["tau"],
                 j["rms"]["R"], j["rms_ratio_R_tau"], dominant, lam["lambda_l"][i], lam["lambda_h"][i], rho[i]]
            )  # fmt: skip
        ratio, wall = rep.peak_ratio.round(3).tolist(), d["wall_time_s"]
        log(f"  {name}: {robot.n} joints, peak |R|/|tau| = {ratio} ({wall:.1f} s)")
    write_csv(out / "arms.csv", ARM_COLUMNS, rows)
    write_json(out / "arms.json", {"arms": result, "columns": ARM_COLUMNS, "bound_samples": samples})
    return result


def run(out="results/coupling", duration=10.0, grid=20, quiet=False) -> dict:
    out = Path(out)
    robot = load_model(geometry=False)
    names = robot.joint_names
    _, arm = closed_form_for(robot)
    split = Split()
    log = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))

    # the closed form stands in for Pinocchio below; check it on the reference first
    t, q, dq, ddq = sine_trajectory(0.1, 2.5132 / (2 * np.pi), duration)
    r_pin = decentralize(Dynamics(robot), split, q, dq, ddq)
    r_cf = decentralize(arm, split, q, dq, ddq)
    check = {k: float(np.abs(getattr(r_pin, k) - getattr(r_cf, k)).max()) for k in ("tau", "R", "M_local", "G_local")}
    write_json(out / "check.json", {"max_abs_difference_pinocchio_vs_closed_form": check, "units": "SI (N m, kg m^2)"})

    rep = coupling_on_reference(arm, split, duration=duration)
    d = rep.as_dict(names)
    write_json(out / "reference.json", d)
    rows = []
    for j in d["joints"]:
        for k in KEYS:
            rows.append([j["name"], k, j["peak"][k], j["rms"][k]])
        rows.append([j["name"], "peak_ratio_R_tau", j["peak_ratio_R_tau"], ""])
    write_csv(out / "reference.csv", ["joint", "quantity", "peak_N_m", "rms_N_m"], rows)
    for i, name in enumerate(names):
        save_figure(coupling_time_figure(rep, i, name), out / f"coupling_joint{i + 1}")
    log(f"  reference: peak |R|/|tau| = {rep.peak_ratio.round(4).tolist()}")

    rows = []
    for kind in ("frozen", "constant"):
        for cor in ("christoffel", "printed"):
            r = coupling_on_reference(arm, Split(kind, coriolis=cor), duration=duration)
            for i, name in enumerate(names):
                rows.append(
                    [
                        kind,
                        cor,
                        name,
                        float(r.peak["R"][i]),
                        *[float(r.peak[p][i]) for p in KEYS[2:]],
                        float(r.peak_ratio[i]),
                    ]
                )
    write_csv(
        out / "splits.csv",
        [
            "split",
            "coriolis",
            "joint",
            "peak_R_N_m",
            "peak_inertial_N_m",
            "peak_mismatch_N_m",
            "peak_velocity_N_m",
            "peak_gravity_N_m",
            "peak_ratio_R_tau",
        ],
        rows,
    )

    t0 = time.perf_counter()
    A = SWEEP_AMPLITUDES if grid == 20 else np.geomspace(0.01, 1.0, grid)
    f = SWEEP_FREQUENCIES if grid == 20 else np.geomspace(0.05, 2.0, grid)
    sw = coupling_sweep(
        arm,
        split,
        A,
        f,
        duration=duration,
        lower=robot.lower,
        upper=robot.upper,
        progress=None if quiet else Progress("coupling sweep"),
    )
    sweep_s = time.perf_counter() - t0
    write_json(out / "sweep.json", {**sw.as_dict(), "wall_time_s": sweep_s})
    save_figure(coupling_sweep_figure(sw, names), out / "sweep")
    log(f"  sweep {len(A)} x {len(f)} in {sweep_s:.2f} s")

    g1 = np.linspace(robot.lower[0], robot.upper[0], 9)
    g2 = np.linspace(robot.lower[1], robot.upper[1], 9)
    ns = nominal_sweep(arm, split, g1, g2, duration=duration)
    write_json(
        out / "nominal.json", {k: v.tolist() for k, v in ns.items()} | {"units": {"grid": "rad", "peak_R": "N m"}}
    )
    save_figure(nominal_figure(ns, names), out / "nominal")

    bounds = {"eq4_inertia": inertia_bounds(arm, split, robot.lower, robot.upper), "eq5_rho_u": {}}
    for name, env in ENVELOPES.items():
        env = dict(env)
        env["q_lo"] = env["q_lo"] or robot.lower.tolist()
        env["q_hi"] = env["q_hi"] or robot.upper.tolist()
        src = env.pop("source")
        b = fu_bound(arm, split, env, friction=LuGre())
        b["envelope_source"] = src
        bounds["eq5_rho_u"][name] = b
    write_json(out / "bounds.json", bounds)
    return {"reference": d, "sweep_s": sweep_s, "bounds": bounds, "check": check}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="results/coupling", help="output folder (default results/coupling)")
    p.add_argument("--duration", type=float, default=10.0, help="length of each reference [s] (default 10, paper)")
    p.add_argument("--grid", type=int, default=20, help="amplitudes and frequencies of the sweep, >= 2 (default 20)")
    p.add_argument(
        "--arms",
        nargs="*",
        metavar="NAME",
        help=f"example-robot-data arms of arms.csv (default all: {', '.join(a[0] for a in ERD_ARMS)}; none: skip)",
    )
    args = p.parse_args(argv)
    try:
        if args.grid < 2:
            raise ToolkitError(f"--grid must be at least 2, got {args.grid}")
        res = run(args.out, args.duration, args.grid)
        if args.arms is None or args.arms:
            res["arms"] = arms(args.out, args.duration, args.arms)
    except ToolkitError as exc:
        print(f"coupling: error: {exc}", file=sys.stderr)
        return 2
    for j in res["reference"]["joints"]:
        parts = {k: round(j["peak"][k], 4) for k in KEYS}
        print(f"{j['name']}: peak [N m] {parts}, peak |R|/|tau| = {j['peak_ratio_R_tau']:.4f}")
    for name, b in res["bounds"]["eq5_rho_u"].items():
        print(f"rho_u over the '{name}' envelope: {np.round(b['rho_u'], 3).tolist()} rad/s^2")
    for name, d in res.get("arms", {}).items():
        for j in d["joints"]:
            print(
                f"{name} {j['name']}: peak |R|/|tau| = {j['peak_ratio_R_tau']:.3f}, "
                f"rms |R|/|tau| = {j['rms_ratio_R_tau']:.3f}"
            )
    print(f"wrote {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
