"""How far does the guarantee hold? The robustness maps the paper never drew: for each law, the
probability of leaving the funnel |e| < rho (eq. 8, eq. 41), with its count and Wilson 95 % interval
(toolkit.stats), and the RMS tracking error, as functions of one plant-model mismatch at a time,
with the controller's model pinned at the nominal one (``controller.M_n`` = M_ii(q = 0) of the
nominal model, so that a heavier or lighter plant is a real mismatch): the upper-arm and the
forearm mass x0.7-1.3 of Table 1's (12.1 kg, 3.59 kg), friction x0.5-2 (plant.friction.scale),
and, on fewer draws, the sample period 0.5-5 ms and a 1 Hz disturbance amplitude; each with the
initial error drawn uniformly inside the funnel (|e_i(0)| < 0.95 rho_i(0)), a different seed per
axis so that the nominal points of the axes are independent draws (pooled in maps.json's
``nominal``). And the varsigma front (TV(u) against max |xi|) of BSMC over varsigma in
[0.3, 100] 1/s, both readings.

Every map is a study (toolkit.study) run in this process (numba's threads) into a Parquet store under ``--out``; a study
already in its store is not run again (delete the folder to rerun). Writes ``--out``:
  <axis>/ (the stores), maps.json, maps.csv (per law and axis value: runs, leaving runs, P(leave)
  with its 95 % interval, median RMS error of the runs that completed), robustness.png/svg,
  varsigma_front.png/svg

    python analyses/robustness.py          # make run: 100 draws per mismatch point, 50 on period and
                                           # disturbance, 10 s runs: 8 060 runs, 60 s measured on 2 cores
                                           # (in-process, load average 5-6)
    python analyses/robustness.py --full   # 1000 / 500 draws: 80 060 runs, 440 s measured on 2 cores
                                           # shared with other jobs (load average about 5)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from toolkit import ToolkitError
from toolkit.io import write_csv, write_json
from toolkit.stats import fraction
from toolkit.store import read_store
from toolkit.study import StudySpec
from toolkit.study_run import run_study

LAWS = ("smc", "ftsmc", "bsmc", "logblf")
M1, M2 = 12.1, 3.59  # kg, Table 1
RATIOS = [0.7, 0.85, 1.0, 1.15, 1.3]
AXES = {  # axis: (key, values, unit, label, nominal value, mismatch axis?)
    "mass_upper": ("robot.link_mass.upper_arm", [round(M1 * f, 4) for f in RATIOS], "kg", "m1", M1, True),
    "mass_forearm": ("robot.link_mass.forearm", [round(M2 * f, 4) for f in RATIOS], "kg", "m2", M2, True),
    "friction": ("plant.friction.scale", [0.5, 0.75, 1.0, 1.5, 2.0], "1", "friction scale", 1.0, True),
    "period": ("period", [0.0005, 0.001, 0.002, 0.0025, 0.005], "s", "period", 0.001, False),
    "disturbance": ("plant.disturbance.amplitude", [0.0, 1.0, 3.0, 10.0, 30.0], "N m", "F_d amplitude", 0.0, False),
}
DRAWS = {True: (100, 1000), False: (50, 500)}  # draws per point (make run, --full), mismatch axes / the others
VARSIGMAS = [0.3, 1.0, 3.0, 10.0, 30.0, 100.0]  # 1/s
STYLE = {  # law: (marker, line style, x offset as a fraction of the axis step): no line hides another
    "smc": ("s", "-", -0.09),
    "ftsmc": ("^", "--", -0.03),
    "bsmc": ("o", "-", 0.03),
    "logblf": ("D", ":", 0.09),
}


def nominal_M_n() -> list[float]:
    """M_ii(q = 0) [kg m^2] of the nominal (bundled, Table 1) model: the controller's model on every map."""
    from toolkit.controllers._adaptive import nominal_inertia
    from toolkit.runner import load_robot
    from toolkit.scenario import paper_scenario

    return [float(x) for x in nominal_inertia(load_robot(paper_scenario("bsmc")))[0]]


def _spec(name, grid: dict, runs, duration, extra_base=None, seed: int = 2026) -> str:
    lines = ["[study]", f'name = "{name}"', f"runs = {runs}", f"seed = {seed}", "[base]", f"duration = {duration}"]
    for k, v in (extra_base or {}).items():
        lines.append(f'"{k}" = {v}')
    lines.append("[grid]")
    for k, v in grid.items():
        lines.append(f'"{k}" = {v!r}'.replace("'", '"'))
    lines += ["[random]", '"initial.q" = { uniform = [-0.19, 0.19] }']
    return "\n".join(lines) + "\n"


def _study(st, out, workers, label: str, every: float = 5.0):
    """run_study, saying every ``every`` s how far it is (k/n runs, elapsed s): a map of a few
    thousand runs, with each law's first compile in it (about 10 s each), is never silent for long."""
    import threading
    import time

    state = {"done": 0, "total": st.total}
    t0 = time.perf_counter()
    stop = threading.Event()

    def tick():
        while not stop.wait(every):
            print(f"robustness: {label}: {state['done']}/{state['total']} runs ({time.perf_counter() - t0:.0f} s)",
                  flush=True)  # fmt: skip

    def progress(done, total):
        state.update(done=done, total=total)

    threading.Thread(target=tick, daemon=True).start()
    try:
        return run_study(st, out, workers=workers, progress=progress)
    finally:
        stop.set()


def _leaves(table) -> np.ndarray:
    """True where the run left the funnel: stopped by its law, or max |xi| >= 1 on a joint."""
    xi = np.maximum(
        np.nan_to_num(np.asarray(table.column("max_abs_xi_1").to_numpy(zero_copy_only=False), dtype=float), nan=np.inf),
        np.nan_to_num(np.asarray(table.column("max_abs_xi_2").to_numpy(zero_copy_only=False), dtype=float), nan=np.inf),
    )
    return ~np.asarray(table.column("completed")) | (xi >= 1.0)


def run(out="results/robustness", full=False, workers=None, draws: int | None = None, duration: float = 10.0) -> dict:
    """The maps into ``out``; draws: draws per point on every axis (default DRAWS); duration [s]."""
    out = Path(out)
    M_n = nominal_M_n()
    maps, rows = {}, []
    pooled = {law: [0, 0] for law in LAWS}
    for k_axis, (axis, (key, values, unit, label, nom, mismatch)) in enumerate(AXES.items()):
        runs = draws or DRAWS[mismatch][1 if full else 0]
        grid = {"controller.name": list(LAWS), key: values}
        extra = {"controller.M_n": str(M_n)}
        if axis == "disturbance":
            extra["plant.disturbance.frequency"] = "[1.0, 1.0]"
        st = StudySpec.from_toml(_spec(f"robustness-{axis}", grid, runs, duration, extra, seed=2026 + k_axis))
        res = _study(st, out / axis, workers, axis)
        print(f"robustness: {axis}: {res.runs_total} runs in {res.wall_time:.1f} s", flush=True)  # no long silence
        _, _, table = read_store(out / axis)
        law = np.array([st.axis_values(int(k))["controller.name"] for k in table.column("run").to_pylist()])
        x = np.array([float(np.atleast_1d(st.axis_values(int(k))[key])[0]) for k in table.column("run").to_pylist()])
        leave = _leaves(table)
        done = np.asarray(table.column("completed"))
        rms = np.fmax(
            np.asarray(table.column("rms_error_1").to_numpy(zero_copy_only=False), dtype=float),
            np.asarray(table.column("rms_error_2").to_numpy(zero_copy_only=False), dtype=float),
        )
        maps[axis] = {
            "key": key,
            "unit": unit,
            "label": label,
            "values": values,
            "nominal_value": nom,
            "mismatch": mismatch,
            "runs_per_point": runs,
            "store": str(out / axis),
            "wall_time_s": res.wall_time,
        }
        for name in LAWS:
            fr, r = [], []
            for v in values:
                sel = (law == name) & np.isclose(x, v)
                f = fraction(int(leave[sel].sum()), int(sel.sum()))
                fr.append(f.as_dict())
                ok = sel & done & np.isfinite(rms)
                r.append(float(np.median(rms[ok])) if ok.any() else None)
                rows.append([axis, key, v, unit, name, f.n, f.k, f.p, f.lo, f.hi, r[-1]])
                if np.isclose(v, nom) and axis in ("mass_upper", "mass_forearm", "friction"):
                    pooled[name][0] += f.k
                    pooled[name][1] += f.n
            maps[axis][name] = {"leave": fr, "p_leave": [f["p"] for f in fr], "median_rms_error_rad": r}
    maps["nominal"] = {
        law: {"k": k, "n": n, "ci": [fraction(k, n).lo, fraction(k, n).hi], "pooled_over": "the mismatch axes"}
        for law, (k, n) in pooled.items()
    }
    maps["controller_M_n_kg_m2"] = M_n
    # the varsigma front: BSMC, both readings
    st = StudySpec.from_toml(
        _spec(
            "robustness-varsigma",
            {"controller.reading": ["printed", "consistent"], "controller.varsigma": VARSIGMAS},
            5,
            duration,
        ).replace("duration =", '"controller.name" = "bsmc"\nduration =')
    )
    res = _study(st, out / "varsigma", workers, "varsigma front")
    print(f"robustness: varsigma front: {res.runs_total} runs in {res.wall_time:.1f} s", flush=True)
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
    maps["settings"] = {
        "runs_per_point": {a: m["runs_per_point"] for a, m in maps.items() if a in AXES},
        "duration_s": duration,
        "initial_q": "uniform in [-0.19, 0.19] rad (0.95 rho(0))",
        "controller_M_n": "pinned at the nominal model's M_ii(q = 0)",
        "interval": "Wilson 95 % (toolkit.stats.fraction)",
        "median_rms": "over the runs that completed (a law stopped by its barrier has none)",
    }
    write_json(out / "maps.json", maps)
    write_csv(
        out / "maps.csv",
        ["axis", "key", "value", "unit", "law", "runs", "leaving_runs", "p_leave", "ci_lo", "ci_hi"]
        + ["median_rms_error_rad"],
        rows,
    )
    _figures(maps, out)
    return maps


def _figures(maps, out):
    from toolkit.plotting import plt, save_figure

    fig, axes = plt.subplots(2, len(AXES), figsize=(15, 6.5), sharey="row")
    for j, (axis, (key, values, unit, *_)) in enumerate(AXES.items()):
        step = (max(values) - min(values)) / (len(values) - 1)
        for name in LAWS:
            m = maps[axis][name]
            mk, ls, dx = STYLE[name]
            xs = np.array(values) + dx * step
            p = np.array([f["p"] for f in m["leave"]])
            err = np.array([[f["p"] - f["ci"][0], f["ci"][1] - f["p"]] for f in m["leave"]]).T
            axes[0, j].errorbar(xs, p, yerr=err, marker=mk, ls=ls, ms=5, capsize=2, label=name, mfc="none")
            r = [np.nan if v is None else v for v in m["median_rms_error_rad"]]
            axes[1, j].semilogy(values, r, marker=mk, ls=ls, ms=5, label=name, mfc="none")
        axes[1, j].set_xlabel(f"{key} [{unit}]")
        axes[0, j].set_title(f"{axis.replace('_', ' ')} ({maps[axis]['runs_per_point']} draws per point)", fontsize=9)
    axes[0, 0].set_ylabel("P(leave the funnel), 95 % Wilson [1]")
    axes[1, 0].set_ylabel("median RMS e of completed runs [rad]")
    axes[0, -1].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    fig.suptitle("controller model M_n pinned at the nominal model; markers offset sideways so none hides another")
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
        "disturbance mismatch, and BSMC's varsigma front, as studies into Parquet stores."
    )
    p.add_argument("--out", default="results/robustness", help="output folder (default results/robustness)")
    p.add_argument(
        "--full", action="store_true", help="1000/500 draws per point (default 100/50); 10 s runs either way"
    )
    p.add_argument("--workers", type=int, help="a local Dask cluster of this many workers (default: in-process)")
    p.add_argument("--draws", type=int, help="draws per point on every axis (a short check; default 100/50)")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time per run [s] (default 10)")
    args = p.parse_args(argv)
    try:
        if args.draws is not None and args.draws < 1:
            raise ToolkitError(f"--draws must be at least 1, got {args.draws}")
        maps = run(args.out, args.full, args.workers, args.draws, args.duration)
    except ToolkitError as exc:
        print(f"robustness: error: {exc}", file=sys.stderr)
        return 2
    for axis in AXES:
        for name in LAWS:
            texts = [fraction(f["k"], f["n"]).text() for f in maps[axis][name]["leave"]]
            print(f"{axis:<13} {name:<7} P(leave) {'; '.join(texts)}")
    for name, d in maps["nominal"].items():
        print(f"nominal (pooled) {name:<7} {fraction(d['k'], d['n']).text()}")
    print(f"wrote {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
