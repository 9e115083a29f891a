"""Reproduction of the paper's experiment (Section 4, Figs. 3-6): SMC, FTSMC and BSMC on the
two-link Scorbot with LuGre friction, q_d = 0.1 sin(2.5132 t) rad, q(0) = (-0.05, 0.05) rad,
funnel of eq. 41, 1 kHz, 10 s; beside them the log-type barrier controller of Remark 1 (logblf).
Every run is made by ``run(scenario)`` from the paper's scenario (toolkit.scenario); every
parameter's provenance is in each run's metadata (``scorbot inspect RUN --scenario``).

Writes ``results/reproduction/``:
  runs/smc.npz, runs/ftsmc.npz, runs/bsmc.npz (BSMC as printed), runs/bsmc_consistent.npz,
  runs/logblf.npz
  fig3_tracking_smc_ftsmc (Fig. 3), fig4ab_tracking_bsmc (Fig. 4a, b), fig4cd_errors (Fig. 4c, d),
  fig5a_xi (Fig. 5a), fig5bc_adaptation (Fig. 5b, c), fig6_inputs (Fig. 6) (.png, .svg), each from
  t = 0 to the run's end (the paper's 0-10 s)
  metrics.csv (windowed columns labelled with their window), metrics.json

    python analyses/reproduce_paper.py [--out DIR] [--duration S]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from toolkit import ToolkitError
from toolkit.io import write_csv, write_json
from toolkit.metrics import METRIC_UNITS, record_funnel, run_metrics, window_label
from toolkit.plotting import (
    adaptation_figure,
    error_funnel_figure,
    input_figure,
    save_figure,
    tracking_figure,
    xi_figure,
)
from toolkit.runner import load_robot
from toolkit.runner import run as run_scenario
from toolkit.scenario import paper_scenario


def scenarios(duration=10.0, urdf=None) -> dict:
    """{run name: scenario} of the reproduction: the paper's scenario with each law."""
    base = {
        "smc": paper_scenario("smc", urdf=urdf),
        "ftsmc": paper_scenario("ftsmc", urdf=urdf),
        "bsmc": paper_scenario("bsmc", urdf=urdf),
        "bsmc_consistent": paper_scenario("bsmc", urdf=urdf).set(
            "controller.reading", "consistent", "the other reading"
        ),
        "logblf": paper_scenario("logblf", urdf=urdf),
    }
    return {k: v.set("duration", duration, "choice: --duration") if duration != 10.0 else v for k, v in base.items()}


def run(out="results/reproduction", duration=10.0, urdf=None) -> dict:
    out = Path(out)
    scs = scenarios(duration, urdf)
    robot = load_robot(scs["bsmc"])
    runs, walls = {}, {}
    for name, sc in scs.items():
        t0 = time.perf_counter()
        rec = run_scenario(sc, robot=robot)
        walls[name] = time.perf_counter() - t0
        rec.save(out / "runs" / f"{name}.npz")
        runs[name] = rec
    metrics = {
        "controllers": {},
        "units": METRIC_UNITS,
        "joints": list(robot.joint_names),
        "complete": {k: r.complete for k, r in runs.items()},
        "stop_reason": {k: r.meta["stop_reason"] for k, r in runs.items()},
        "variant": {k: sc.name for k, sc in scs.items()},
    }
    rows = []
    for name, rec in runs.items():
        joints = run_metrics(rec)
        metrics["controllers"][name] = {"joints": joints}
        for jn, m in zip(robot.joint_names, joints, strict=True):
            rows.append([name, scs[name].name, jn, *[("" if m[k] is None else m[k]) for k in METRIC_UNITS]])
    metrics["rms_window"] = joints[0]["rms_window"]
    write_json(out / "metrics.json", metrics)
    win = window_label(metrics["rms_window"])
    cols = [f"{k} ({win})" if "rms_window" in u else k for k, u in METRIC_UNITS.items()]
    write_csv(out / "metrics.csv", ["run", "controller", "joint", *cols], rows)
    funnel = record_funnel(runs["bsmc"])
    main3 = {k: runs[k] for k in ("smc", "ftsmc", "bsmc", "logblf")}
    save_figure(
        tracking_figure({k: runs[k] for k in ("smc", "ftsmc")}, "Fig. 3: tracking of SMC and FTSMC"),
        out / "fig3_tracking_smc_ftsmc",
    )
    save_figure(
        tracking_figure({"bsmc": runs["bsmc"]}, "Fig. 4 (a, b): tracking of BSMC (as printed)"),
        out / "fig4ab_tracking_bsmc",
    )
    save_figure(error_funnel_figure(main3, funnel), out / "fig4cd_errors")
    save_figure(xi_figure(runs, funnel), out / "fig5a_xi")
    save_figure(adaptation_figure(runs), out / "fig5bc_adaptation")
    save_figure(input_figure(main3), out / "fig6_inputs")
    return {"metrics": metrics, "walls": walls}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="results/reproduction", help="output folder (default results/reproduction)")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time of each run [s] (paper: 10)")
    p.add_argument("--urdf", help="another 2-DoF arm (default: the bundled Scorbot; no friction unless given)")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    try:
        if not args.duration > 0:
            raise ToolkitError(f"--duration must be positive, got {args.duration}")
        res = run(args.out, args.duration, args.urdf)
    except ToolkitError as exc:
        print(f"reproduce_paper: error: {exc}", file=sys.stderr)
        return 2
    for name, c in res["metrics"]["controllers"].items():
        for jn, m in zip(res["metrics"]["joints"], c["joints"], strict=True):
            rms = "n/a" if m["rms_error"] is None else f"{m['rms_error']:.2e}"
            lo, hi = m["rms_window"]
            print(
                f"{name:<16} {jn:<9} max|xi| {m['max_abs_xi']:8.3f}  outside {100 * m['violation_fraction']:5.1f}%  "
                f"rms e({lo:g}-{hi:g} s) {rms} rad  max|u| {m['max_abs_u']:7.1f} N m  "
                f"TV(u) {m['total_variation_u']:9.1f} N m"
            )
    print(f"reproduction done in {time.perf_counter() - t0:.1f} s; wrote {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
