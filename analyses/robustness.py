"""How far does the guarantee hold? The robustness maps the paper never drew: for each law, the
probability of leaving the funnel |e| < rho (eq. 8, eq. 41) and the RMS tracking error as functions
of one mismatch at a time — forearm (payload) mass x0.5-1.5 of Table 1's 3.59 kg, friction x0.5-2
(plant.friction.scale), sample period 0.5-5 ms, a sinusoidal disturbance amplitude (1 Hz) — each
with the initial error drawn anywhere inside the funnel (|e_i(0)| < 0.95 rho_i(0)); and the varsigma
front (TV(u) against late max |xi|) of BSMC over varsigma in [0.3, 100] 1/s, both readings.

Every map is a study (toolkit.study) run on Dask into a Parquet store under ``--out``; a study
already in its store is not run again (delete the folder to rerun). Writes ``--out``:
  <axis>/ (the stores), maps.json, maps.csv (per law and axis value: P(leave), median RMS error),
  robustness.png/svg, varsigma_front.png/svg

    python analyses/robustness.py              # reduced: 10 s runs, 5 draws per point (make run)
    python analyses/robustness.py --full       # 10 s runs, 100 draws per point (the full study)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from toolkit import ToolkitError
from toolkit.io import write_csv, write_json
from toolkit.study import StudySpec, read_store, run_study

LAWS = ("smc", "ftsmc", "bsmc", "logblf")
M2 = 3.59  # kg, Table 1
AXES = {
    "forearm_mass": ("robot.link_mass.forearm", [round(M2 * f, 4) for f in (0.5, 0.75, 1.0, 1.25, 1.5)], "kg"),
    "friction": ("plant.friction.scale", [0.5, 0.75, 1.0, 1.5, 2.0], "1"),
    "period": ("period", [0.0005, 0.001, 0.002, 0.0025, 0.005], "s"),
    "disturbance": ("plant.disturbance.amplitude", [0.0, 1.0, 3.0, 10.0, 30.0], "N m"),
}
VARSIGMAS = [0.3, 1.0, 3.0, 10.0, 30.0, 100.0]  # 1/s


def _spec(name, grid: dict, runs, duration, extra_base=None) -> str:
    lines = ["[study]", f'name = "{name}"', f"runs = {runs}", "seed = 2026", "[base]", f"duration = {duration}"]
    for k, v in (extra_base or {}).items():
        lines.append(f'"{k}" = {v}')
    lines.append("[grid]")
    for k, v in grid.items():
        lines.append(f'"{k}" = {v!r}'.replace("'", '"'))
    lines += ["[random]", '"initial.q" = { uniform = [-0.19, 0.19] }']
    return "\n".join(lines) + "\n"


def _leaves(table) -> np.ndarray:
    """True where the run left the funnel: stopped by its law, or max |xi| >= 1 on a joint."""
    xi = np.maximum(
        np.nan_to_num(np.asarray(table.column("max_abs_xi_1").to_numpy(zero_copy_only=False), dtype=float), nan=np.inf),
        np.nan_to_num(np.asarray(table.column("max_abs_xi_2").to_numpy(zero_copy_only=False), dtype=float), nan=np.inf),
    )
    return ~np.asarray(table.column("completed")) | (xi >= 1.0)


def run(out="results/robustness", full=False, workers=None) -> dict:
    out = Path(out)
    runs, duration = (100, 10.0) if full else (5, 10.0)
    maps = {}
    rows = []
    for axis, (key, values, unit) in AXES.items():
        grid = {"controller.name": list(LAWS), key: values}
        extra = {"plant.disturbance.frequency": "[1.0, 1.0]"} if axis == "disturbance" else None
        st = StudySpec.from_toml(_spec(f"robustness-{axis}", grid, runs, duration, extra))
        res = run_study(st, out / axis, workers=workers)
        _, _, table = read_store(out / axis)
        law = (
            np.asarray(table.column("controller.name").to_pylist()) if "controller.name" in table.column_names else None
        )
        if law is None:  # a grid over controller.name stores the law per run
            law = np.array([st.axis_values(int(k))["controller.name"] for k in table.column("run").to_pylist()])
        col = key if key in table.column_names else f"{key}[1]"
        x = np.asarray(table.column(col), dtype=float)
        leave = _leaves(table)
        rms = np.fmax(
            np.asarray(table.column("rms_error_1").to_numpy(zero_copy_only=False), dtype=float),
            np.asarray(table.column("rms_error_2").to_numpy(zero_copy_only=False), dtype=float),
        )
        maps[axis] = {
            "key": key,
            "unit": unit,
            "values": values,
            "store": str(out / axis),
            "wall_time_s": res.wall_time,
        }
        for name in LAWS:
            p, r = [], []
            for v in values:
                sel = (law == name) & np.isclose(x, v)
                p.append(float(leave[sel].mean()) if sel.any() else None)
                ok = sel & ~leave & np.isfinite(rms)
                r.append(float(np.median(rms[ok])) if ok.any() else None)
                rows.append([axis, key, v, unit, name, int(sel.sum()), p[-1], r[-1]])
            maps[axis][name] = {"p_leave": p, "median_rms_error_rad": r}
    # the varsigma front: BSMC, both readings
    st = StudySpec.from_toml(
        _spec(
            "robustness-varsigma",
            {"controller.reading": ["printed", "consistent"], "controller.varsigma": VARSIGMAS},
            runs,
            duration,
        ).replace("duration =", '"controller.name" = "bsmc"\nduration =')
    )
    run_study(st, out / "varsigma", workers=workers)
    _, _, table = read_store(out / "varsigma")
    front = []
    for k in table.column("run").to_pylist():
        row = table.filter(np.asarray(table.column("run")) == k).to_pylist()[0]
        ax = st.axis_values(int(k))
        front.append(
            {
                "reading": ax["controller.reading"],
                "varsigma_1_s": ax["controller.varsigma"],
                "completed": row["completed"],
                "total_variation_u_N_m": (row.get("total_variation_u_1") or 0.0)
                + (row.get("total_variation_u_2") or 0.0),
                "max_abs_xi": max(row.get("max_abs_xi_1") or np.inf, row.get("max_abs_xi_2") or np.inf),
            }
        )
    maps["varsigma_front"] = {"store": str(out / "varsigma"), "runs": front}
    maps["settings"] = {"runs_per_point": runs, "duration_s": duration, "initial_q": "uniform in [-0.19, 0.19] rad"}
    write_json(out / "maps.json", maps)
    write_csv(
        out / "maps.csv", ["axis", "key", "value", "unit", "law", "runs", "p_leave", "median_rms_error_rad"], rows
    )
    _figures(maps, out)
    return maps


def _figures(maps, out):
    from toolkit.plotting import plt, save_figure

    fig, axes = plt.subplots(2, len(AXES), figsize=(13, 5.5), sharey="row")
    for j, (axis, (key, values, unit)) in enumerate(AXES.items()):
        for name in LAWS:
            m = maps[axis][name]
            axes[0, j].plot(values, [np.nan if v is None else v for v in m["p_leave"]], "o-", label=name)
            axes[1, j].semilogy(
                values, [np.nan if v is None else v for v in m["median_rms_error_rad"]], "o-", label=name
            )
        axes[1, j].set_xlabel(f"{key} [{unit}]")
        axes[0, j].set_title(axis.replace("_", " "))
    axes[0, 0].set_ylabel("P(leave the funnel)")
    axes[1, 0].set_ylabel("median RMS error [rad]")
    axes[0, -1].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    fig.tight_layout()
    save_figure(fig, out / "robustness")
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for reading in ("printed", "consistent"):
        pts = [r for r in maps["varsigma_front"]["runs"] if r["reading"] == reading]
        ax.loglog(
            [min(r["max_abs_xi"], 10.0) for r in pts],
            [max(r["total_variation_u_N_m"], 1e-3) for r in pts],
            "o",
            label=reading,
        )
    ax.axvline(1.0, color="k", lw=0.8)
    ax.set_xlabel("max |xi| over the run [1] (>= 1: left the funnel; clipped at 10)")
    ax.set_ylabel("TV(u), both joints [N m]")
    ax.set_title("BSMC varsigma front")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    fig.tight_layout()
    save_figure(fig, out / "varsigma_front")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description="Robustness maps of the funnel guarantee (P(leave), RMS error) under mass, friction, period and "
        "disturbance mismatch, and BSMC's varsigma front, as Dask studies into Parquet stores."
    )
    p.add_argument("--out", default="results/robustness", help="output folder (default results/robustness)")
    p.add_argument("--full", action="store_true", help="100 draws per point (default: 5); 10 s runs either way")
    p.add_argument("--workers", type=int, help="local Dask workers (default: one per core)")
    args = p.parse_args(argv)
    try:
        maps = run(args.out, args.full, args.workers)
    except ToolkitError as exc:
        print(f"robustness: error: {exc}", file=sys.stderr)
        return 2
    for axis in AXES:
        for name in LAWS:
            print(f"{axis:<13} {name:<7} P(leave) {maps[axis][name]['p_leave']}")
    print(f"wrote {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
