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

    python analyses/coupling.py [--out DIR] [--duration S] [--grid N]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from toolkit import ToolkitError, load_model
from toolkit.consistency import closed_form_for
from toolkit.coupling import (
    KEYS,
    SWEEP_AMPLITUDES,
    SWEEP_FREQUENCIES,
    coupling_on_reference,
    coupling_sweep,
    fu_bound,
    inertia_bounds,
    nominal_sweep,
    sine_trajectory,
)
from toolkit.decentralized import Split, decentralize
from toolkit.dynamics import Dynamics
from toolkit.friction import LuGre
from toolkit.io import write_csv, write_json
from toolkit.plotting import coupling_sweep_figure, coupling_time_figure, nominal_figure, save_figure
from toolkit.progress import Progress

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
    args = p.parse_args(argv)
    try:
        if args.grid < 2:
            raise ToolkitError(f"--grid must be at least 2, got {args.grid}")
        res = run(args.out, args.duration, args.grid)
    except ToolkitError as exc:
        print(f"coupling: error: {exc}", file=sys.stderr)
        return 2
    for j in res["reference"]["joints"]:
        parts = {k: round(j["peak"][k], 4) for k in KEYS}
        print(f"{j['name']}: peak [N m] {parts}, peak |R|/|tau| = {j['peak_ratio_R_tau']:.4f}")
    for name, b in res["bounds"]["eq5_rho_u"].items():
        print(f"rho_u over the '{name}' envelope: {np.round(b['rho_u'], 3).tolist()} rad/s^2")
    print(f"wrote {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
