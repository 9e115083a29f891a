"""Reproduction of the paper's experiment (Section 4, Figs. 3-6): SMC, FTSMC and BSMC on the
two-link Scorbot with LuGre friction, q_d = 0.1 sin(2.5132 t) rad, q(0) = (-0.05, 0.05) rad,
funnel of eq. 41, 1 kHz, 10 s. Every parameter's provenance is in each run's metadata.

Writes ``results/reproduction/``:
  runs/smc.npz, runs/ftsmc.npz, runs/bsmc.npz (BSMC as printed), runs/bsmc_consistent.npz
  fig3_tracking_smc_ftsmc, fig4_tracking_bsmc, fig5a_errors, fig5_xi, fig5bc_adaptation,
  fig6_inputs (.png, .svg)
  metrics.csv, metrics.json

    python analyses/reproduce_paper.py [--out DIR] [--duration S]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from toolkit import ToolkitError, load_model
from toolkit.controllers import BSMC, FTSMC, SMC
from toolkit.friction import LuGre
from toolkit.funnel import PAPER_FUNNEL
from toolkit.io import write_csv, write_json
from toolkit.metrics import METRIC_UNITS, run_metrics
from toolkit.plant import Plant
from toolkit.plotting import (
    adaptation_figure,
    error_funnel_figure,
    input_figure,
    save_figure,
    tracking_figure,
    xi_figure,
)
from toolkit.progress import Progress
from toolkit.simulate import simulate


def run(out="results/reproduction", duration=10.0) -> dict:
    out = Path(out)
    robot = load_model(geometry=False)
    controllers = {
        "smc": SMC(robot),
        "ftsmc": FTSMC(robot),
        "bsmc": BSMC(robot, reading="printed"),
        "bsmc_consistent": BSMC(robot, reading="consistent"),
    }
    runs, walls = {}, {}
    for name, ctrl in controllers.items():
        t0 = time.perf_counter()
        rec = simulate(Plant(robot, LuGre()), ctrl, duration=duration, progress=Progress(name))
        walls[name] = time.perf_counter() - t0
        rec.save(out / "runs" / f"{name}.npz")
        runs[name] = rec
    metrics = {
        "controllers": {},
        "units": METRIC_UNITS,
        "joints": list(robot.joint_names),
        "complete": {k: r.complete for k, r in runs.items()},
        "stop_reason": {k: r.meta["stop_reason"] for k, r in runs.items()},
        "bsmc_reading": {"bsmc": "printed", "bsmc_consistent": "consistent"},
    }
    rows = []
    for name, rec in runs.items():
        joints = run_metrics(rec, PAPER_FUNNEL)
        metrics["controllers"][name] = {"joints": joints}
        for jn, m in zip(robot.joint_names, joints, strict=True):
            rows.append([name, jn, *[("" if v is None else v) for v in m.values()]])
    write_json(out / "metrics.json", metrics)
    write_csv(out / "metrics.csv", ["controller", "joint", *METRIC_UNITS], rows)
    main3 = {k: runs[k] for k in ("smc", "ftsmc", "bsmc")}
    save_figure(
        tracking_figure({k: runs[k] for k in ("smc", "ftsmc")}, "Fig. 3: tracking of SMC and FTSMC"),
        out / "fig3_tracking_smc_ftsmc",
    )
    save_figure(
        tracking_figure({"bsmc": runs["bsmc"]}, "Fig. 4: tracking of BSMC (as printed)"), out / "fig4_tracking_bsmc"
    )
    save_figure(error_funnel_figure(main3, PAPER_FUNNEL), out / "fig5a_errors")
    save_figure(xi_figure(runs, PAPER_FUNNEL), out / "fig5_xi")
    save_figure(adaptation_figure(runs), out / "fig5bc_adaptation")
    save_figure(input_figure(main3), out / "fig6_inputs")
    return {"metrics": metrics, "walls": walls}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default="results/reproduction")
    p.add_argument("--duration", type=float, default=10.0)
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    try:
        if not args.duration > 0:
            raise ToolkitError(f"--duration must be positive, got {args.duration}")
        res = run(args.out, args.duration)
    except ToolkitError as exc:
        print(f"reproduce_paper: error: {exc}", file=sys.stderr)
        return 2
    for name, c in res["metrics"]["controllers"].items():
        for jn, m in zip(res["metrics"]["joints"], c["joints"], strict=True):
            rms = "n/a" if m["rms_error_2_10"] is None else f"{m['rms_error_2_10']:.2e}"
            print(
                f"{name:<16} {jn:<9} max|xi| {m['max_abs_xi']:8.3f}  outside {100 * m['violation_fraction']:5.1f}%  "
                f"rms e(2-10 s) {rms} rad  max|u| {m['max_abs_u']:7.1f} N m  "
                f"TV(u) {m['total_variation_u']:9.1f} N m"
            )
    print(f"reproduction done in {time.perf_counter() - t0:.1f} s; wrote {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
