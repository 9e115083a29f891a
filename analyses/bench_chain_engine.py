"""Benchmark of the batch engine on arms of n != 2 joints (numbers are reported, not asserted).

Questions: on the compiled serial-chain plant (toolkit/batch/_plant_chain.py, Featherstone's ABA),
do the kernels keep the numbers of the reference path (the same loop with Pinocchio's ABA, run by
run through numba's objmode), how much faster are they, how do they compare with MuJoCo stepping
the same URDF, and how does the cost of a run grow with the number of joints n?

1. Every law on the UR5 (6 joints) and the Panda (7, fingers locked), one run of 10 s (the laws'
   default gains, no friction), kernels against the reference path: max |q_k - q_ref| [rad] over
   the samples up to 20 steps before the earlier of the two stops (all samples when both runs
   complete: near a funnel exit |xi| -> 1 amplifies every ulp), the whole common range too, the
   first sample where |q_k - q_ref| > 1e-9 rad (an unstable or chaotic run, e.g. the Panda falling
   with zero torque, amplifies ulp-level differences), both stops, the kernel wall time of each
   (``BatchResult.wall_time``, median of ``--repeat``) and the ratio.
2. One 10 s decentralized BSMC run on the Panda, and SMC (which completes; BSMC with its default
   gains leaves the funnel at 0.456 s there): both engines on the same one run, median of
   ``--single-repeat`` (kernel time and the whole simulate_batch call), the ratio.
3. ``--runs`` Panda runs (BSMC, varsigma log-uniform on [1, 100] 1/s, seeded; the same for SMC) on
   ``--threads`` threads: wall time (median of ``--repeat``), runs per second and simulated steps
   per second. Only varsigma varies: link masses are not a batch parameter for n != 2 arms yet.
   Against MuJoCo's own ``mj_step`` (RK4, 1 ms timestep, contacts and constraints off, open loop,
   zero torque) on the same URDF (fingers fixed, visuals, collisions, damping dropped): 10 s (10000
   RK4 steps, as many as the kernels' substeps: 1 per 1 ms period without friction) per "run",
   runs per second on 1 thread and on ``--threads`` threads (one MjData per thread); the ratio
   (goal >= 2x MuJoCo's rate) and whether the runs take under 60 s.
4. Cost per run against n = 2 .. 12 (a chain of n repeated links, tests/test_hostile_chain.py's
   ``chain_urdf``; ``--scaling-law`` (PD, its gain rule at ``--omega-n`` = 10 rad/s: at the
   default 20 rad/s the 1 ms loop diverges on the 12-link chain, on both engines; no friction for
   every n: a 2-joint arm's default is LuGre) over
   ``--scaling-duration`` s, 1 thread, ``--scaling-runs`` runs per batch): kernel wall time per
   run (median of ``--scaling-repeat``, and the shortest), the least-squares exponent of log(cost) against log(n), and
   whether it grows no faster than n^2.

    python analyses/bench_chain_engine.py [--quick] [--runs N] [--threads T] [--repeat R] [--out DIR]

Writes ``results/bench/chain_engine.json``. The machine is shared: quote medians and ratios, and
the load average beside them (``os.getloadavg``, printed).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from toolkit.batch import batch_structure, simulate_batch
from toolkit.io import write_json
from toolkit.model import load_model
from toolkit.robots import ERD_ARMS, example_robot_data_urdf, mujoco_urdf, repeated_chain_urdf

ROOT = Path(__file__).resolve().parent.parent
LAWS = ("bsmc", "smc", "ftsmc", "logblf", "known_model", "ftsmc_model", "pd", "zero")
ARMS = ("ur5", "panda")
MARGIN = 20  # steps before the earlier stop left out of the deviation


def arm(name: str):
    """(robot, URDF path, locked joints) of one of :data:`toolkit.robots.ERD_ARMS`."""
    rel, lock = next((p, lk) for n, p, lk in ERD_ARMS if n == name)
    path = example_robot_data_urdf(rel)
    return load_model(path, geometry=False, lock=list(lock) or None, chain=True), path, tuple(lock)


def varsigma_params(n: int, duration: float, seed: int = 1) -> dict:
    """n runs with varsigma log-uniform on [1, 100] 1/s (seeded)."""
    rng = np.random.default_rng(seed)
    return {"varsigma": np.exp(rng.uniform(0.0, np.log(100.0), n)), "duration": duration}


def _warm(st, law: str) -> None:
    """Compile (or load from the kernel cache) the law's loop on both plants."""
    for eng in ("numba", "pinocchio"):
        simulate_batch(st, {"duration": 0.01}, law, engine=eng, threads=1)


def _timed(st, params, law, engine, repeat, threads=1, cpu=None):
    """(median kernel wall [s], median call wall [s], last result) of ``repeat`` batches; cpu, if a
    list, gets the median process CPU time [s] of the calls (all threads)."""
    kern, call, cpus, res = [], [], [], None
    for _ in range(repeat):
        c0 = time.process_time()
        t0 = time.perf_counter()
        res = simulate_batch(st, params, law, engine=engine, threads=threads)
        call.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        kern.append(res.wall_time)
    if cpu is not None:
        cpu.append(statistics.median(cpus))
    return statistics.median(kern), statistics.median(call), res


def _deviation(a, b) -> dict:
    """max |q_a - q_b| [rad] up to MARGIN steps before the earlier stop (all samples when both
    completed) and over the whole common range."""
    sa, sb = int(a.stop_step[0]), int(b.stop_step[0])
    s = min(sa, sb)
    both_done = bool(a.completed[0] and b.completed[0])
    end = s if both_done else s - MARGIN
    qa, qb = a.traces.q[0], b.traces.q[0]
    d = np.abs(qa[: s + 1] - qb[: s + 1]).max(axis=1)  # per sample, over the joints
    dev = float(d[: end + 1].max()) if end >= 0 else float("nan")
    out = {"compared_up_to_step": end, "max_abs_dq_rad": dev, "max_abs_dq_whole_common_range_rad": float(d.max())}
    for tol in (1e-12, 1e-9):  # where ulp-level differences have grown (an unstable or chaotic run amplifies them)
        out[f"first_step_abs_dq_above_{tol:g}"] = int(np.argmax(d > tol)) if (d > tol).any() else None
    return out


def part_laws(duration: float, repeat: int) -> list[dict]:
    rows = []
    for name in ARMS:
        robot, _, _ = arm(name)
        st = batch_structure(robot)
        for law in LAWS:
            _warm(st, law)
            p = {"duration": duration}
            a = simulate_batch(st, p, law, engine="numba", traces=1, threads=1)
            b = simulate_batch(st, p, law, engine="pinocchio", traces=1)
            tk, _, _ = _timed(st, p, law, "numba", repeat)
            tr, _, _ = _timed(st, p, law, "pinocchio", repeat)
            rows.append(
                {
                    "arm": name,
                    "n": robot.n,
                    "law": law,
                    "duration_s": duration,
                    "stop_step_kernels": int(a.stop_step[0]),
                    "stop_code_kernels": int(a.stop_code[0]),
                    "stop_step_reference": int(b.stop_step[0]),
                    "stop_code_reference": int(b.stop_code[0]),
                    **_deviation(a, b),
                    "kernels_wall_s": tk,
                    "reference_wall_s": tr,
                    "kernels_faster_by": tr / tk,
                }
            )
    return rows


def part_single(duration: float, repeat: int) -> list[dict]:
    robot, _, _ = arm("panda")
    st = batch_structure(robot)
    rows = []
    for law in ("bsmc", "smc"):
        _warm(st, law)
        p = {"duration": duration}
        tk, ck, a = _timed(st, p, law, "numba", repeat)
        tr, cr, b = _timed(st, p, law, "pinocchio", repeat)
        rows.append(
            {
                "arm": "panda",
                "law": law,
                "duration_s": duration,
                "repeat": repeat,
                "stop_step": int(a.stop_step[0]),
                "stop_code": int(a.stop_code[0]),
                "stop_time_s": float(a.stop_step[0]) * 1e-3,
                "stop_step_reference": int(b.stop_step[0]),
                "kernels_wall_s": tk,
                "reference_wall_s": tr,
                "kernels_call_s": ck,
                "reference_call_s": cr,
                "kernels_faster_by": tr / tk,
                "kernels_faster_by_call": cr / ck,
                "real_time_factor_kernels": float(a.stop_step[0]) * 1e-3 / tk,
            }
        )
    return rows


def mujoco_model(path: Path, lock=()):
    """MuJoCo's model of the URDF (tests/test_mujoco_dynamics.py's loader: visuals, collisions,
    damping, mimic dropped, static bodies kept, inertias as written; locked joints fixed), RK4 at
    1 ms, contacts and constraints off; None without MuJoCo."""
    try:
        import mujoco
    except ImportError:
        return None
    m = mujoco.MjModel.from_xml_string(mujoco_urdf(path, lock))
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.timestep = 1e-3
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    return m


def mujoco_rate(path, lock, runs: int, steps: int, threads: int, repeat: int) -> dict | None:
    """Runs per second of ``runs`` open-loop runs of ``steps`` mj_step calls each (from the model's
    rest pose, zero torque), on ``threads`` Python threads with one MjData each (median of
    ``repeat``)."""
    m = mujoco_model(path, lock)
    if m is None:
        return None
    import mujoco

    datas = [mujoco.MjData(m) for _ in range(threads)]

    def share(k):
        d = datas[k]
        for _ in range(k, runs, threads):
            mujoco.mj_resetData(m, d)
            mujoco.mj_step(m, d, nstep=steps)
        return float(d.qpos[0])

    share(0)  # warm up
    walls, cpus = [], []
    for _ in range(repeat):
        c0 = time.process_time()
        t0 = time.perf_counter()
        if threads == 1:
            share(0)
        else:
            with ThreadPoolExecutor(threads) as pool:
                list(pool.map(share, range(threads)))
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    return {
        "runs": runs,
        "steps_per_run": steps,
        "threads": threads,
        "nv": int(m.nv),
        "timestep_s": float(m.opt.timestep),
        "wall_s_median": wall,
        "runs_per_s": runs / wall,
        "cpu_s_median": cpu,
        "runs_per_cpu_s": runs / cpu,
        "us_per_step": 1e6 * wall * threads / (runs * steps),
        "cpu_us_per_step": 1e6 * cpu / (runs * steps),
    }


def part_many(runs, duration, threads, repeat, mj_runs) -> dict:
    robot, path, lock = arm("panda")
    st = batch_structure(robot)
    out: dict = {"runs": runs, "duration_s": duration, "threads": threads, "laws": []}
    for law in ("bsmc", "smc"):
        _warm(st, law)
        simulate_batch(st, varsigma_params(4, 0.01), law, threads=threads)
        p = varsigma_params(runs, duration)
        cpu: list = []
        tk, ck, res = _timed(st, p, law, "numba", repeat, threads, cpu)
        steps = int(res.stop_step.sum())
        out["laws"].append(
            {
                "law": law,
                "threads_used": res.threads,
                "wall_s_median": tk,
                "call_s_median": ck,
                "runs_per_s": runs / tk,
                "steps_per_s": steps / tk,
                "cpu_s_median": cpu[0],
                "wall_s_if_cores_free": cpu[0] / max(res.threads, 1),
                "under_60_s_if_cores_free": bool(cpu[0] / max(res.threads, 1) < 60.0),
                "runs_per_cpu_s": runs / cpu[0],
                "cpu_us_per_step": 1e6 * cpu[0] / steps,
                "completed_fraction": float(res.completed.mean()),
                "mean_stop_time_s": float(res.stop_step.mean()) * 1e-3,
                "stop_codes": {str(c): int((res.stop_code == c).sum()) for c in np.unique(res.stop_code)},
                "under_60_s": bool(tk < 60.0),
                "load_average_1min_after": os.getloadavg()[0],
            }
        )
    K = int(round(duration / 1e-3))
    mj = {f"{t}_threads": mujoco_rate(path, lock, mj_runs, K, t, repeat) for t in sorted({1, threads})}
    out["mujoco"] = mj
    for row in out["laws"]:
        for key, m in mj.items():
            if m is not None:
                row[f"x_mujoco_{key}"] = row["runs_per_s"] / m["runs_per_s"]
                row[f"x_mujoco_{key}_per_step"] = row["steps_per_s"] / (m["runs_per_s"] * K)
        m1 = mj.get("1_threads")
        if m1 is not None:
            row["x_mujoco_per_cpu_s"] = row["runs_per_cpu_s"] / m1["runs_per_cpu_s"]
            row["x_mujoco_per_cpu_step"] = m1["cpu_us_per_step"] / row["cpu_us_per_step"]
    return out


def part_scaling(sizes, law, duration, runs, repeat, omega_n) -> dict:
    """PD's gains by its rule (kp = M_ii(0) omega_n^2, kd = 2 M_ii(0) omega_n) at ``omega_n``, given
    explicitly: the default 20 rad/s loop, sampled at 1 ms, diverges on the chain for n >= 12 (on
    both engines), and a batch's ``omega_n`` does not reach the derived kp, kd."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            f = Path(tmp) / f"chain{n}.urdf"
            f.write_text(repeated_chain_urdf(n))
            st = batch_structure(load_model(f, geometry=False, chain=True))
            r0 = simulate_batch(st, {"duration": 0.01}, law, threads=1)  # compile / load
            p = {"duration": duration, "friction": 0.0}  # a 2-joint arm gets LuGre by default
            if law == "pd" and omega_n:  # rescale the rule's gains (omega_n = 20 rad/s) to omega_n
                w = omega_n / float(r0.params["omega_n"][0])
                p.update(kp=r0.params["kp"][0] * w**2, kd=r0.params["kd"][0] * w)
            walls, res = [], None
            for _ in range(repeat):
                res = simulate_batch(st, p, law, n=runs, threads=1)
                walls.append(res.wall_time)
            tk = statistics.median(walls)
            steps = int(res.stop_step.sum())
            rows.append(
                {
                    "n": n,
                    "planar_closed_form": st.planar is not None,
                    "us_per_run": 1e6 * tk / runs,
                    "us_per_run_shortest": 1e6 * min(walls) / runs,
                    "us_per_step": 1e6 * tk / steps,
                    "completed_fraction": float(res.completed.mean()),
                }
            )
    ns = np.log([r["n"] for r in rows])

    def fit(key):  # least-squares slope of log(cost) against log(n)
        return float(np.polyfit(ns, np.log([r[key] for r in rows]), 1)[0]) if len(rows) > 1 else None

    slope, slope_step, slope_best = fit("us_per_run"), fit("us_per_step"), fit("us_per_run_shortest")
    return {
        "law": law,
        "pd_omega_n_rad_s": omega_n if law == "pd" else None,
        "duration_s": duration,
        "runs_per_batch": runs,
        "threads": 1,
        "rows": rows,
        "exponent_per_run": slope,
        "exponent_per_step": slope_step,
        "exponent_per_run_shortest": slope_best,
        "repeat": repeat,
        "no_faster_than_n2": None if slope is None else bool(slope <= 2.0),
    }


def _clean(x):
    """JSON-safe: NaN -> None, numpy scalars -> Python."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _at(step) -> str:
    return "-" if step is None else f"{step * 1e-3:.3f} s"


def _stop(step, code) -> str:
    return f"{step}" + ("" if code == 0 else f" (code {code})")


def report(out: dict) -> None:
    print(f"machine: {out['machine']['cpus']} CPUs, load average (1 min) {out['machine']['load_before']:.2f} "
          f"before, {out['machine']['load_after']:.2f} after")  # fmt: skip
    print(f"\n1. every law, one run of {out['laws'][0]['duration_s']:g} s, kernels (compiled chain) vs reference "
          f"path (Pinocchio ABA); max |dq| over the samples up to {MARGIN} steps before the earlier stop "
          "(all samples when both complete), whole: up to the earlier stop, >1e-9 at: the first sample where |dq| > "
          "1e-9 rad; stop = steps done (stop code: 1 left the funnel); wall = kernel "
          f"time, median of {out['options']['repeat']}")  # fmt: skip
    h = (f"{'arm':<6}{'law':<12}{'stop kern':>13}{'stop ref':>13}{'max|dq| [rad]':>15}{'whole [rad]':>13}"
         f"{'>1e-9 at':>10}{'kern [ms]':>11}{'ref [ms]':>11}{'faster':>9}")  # fmt: skip
    print(h)
    for r in out["laws"]:
        print(
            f"{r['arm']:<6}{r['law']:<12}{_stop(r['stop_step_kernels'], r['stop_code_kernels']):>13}"
            f"{_stop(r['stop_step_reference'], r['stop_code_reference']):>13}{r['max_abs_dq_rad']:>15.1e}"
            f"{r['max_abs_dq_whole_common_range_rad']:>13.1e}{_at(r['first_step_abs_dq_above_1e-09']):>10}"
            f"{r['kernels_wall_s'] * 1e3:>11.2f}"
            f"{r['reference_wall_s'] * 1e3:>11.1f}{r['kernels_faster_by']:>8.1f}x"
        )
    print(f"\n2. one Panda run of {out['single'][0]['duration_s']:g} s, both engines on the same run, median of "
          f"{out['single'][0]['repeat']} (kernel time; the whole simulate_batch call in brackets)")  # fmt: skip
    for r in out["single"]:
        left = "completed" if r["stop_code"] == 0 else f"left the funnel at {r['stop_time_s']:.3f} s"
        print(
            f"  {r['law']:<5} ({left}): kernels {r['kernels_wall_s'] * 1e3:.2f} ms ({r['kernels_call_s'] * 1e3:.2f}),"
            f" reference {r['reference_wall_s'] * 1e3:.1f} ms ({r['reference_call_s'] * 1e3:.1f}): kernels faster by "
            f"{r['kernels_faster_by']:.1f}x ({r['kernels_faster_by_call']:.1f}x), "
            f"{r['real_time_factor_kernels']:.0f}x real time"
        )
    m = out["many"]
    print(f"\n3. {m['runs']} Panda runs x {m['duration_s']:g} s, varsigma log-uniform [1, 100] 1/s (only varsigma "
          f"varies), {m['threads']} threads, wall median of {out['options']['repeat']}")  # fmt: skip
    for r in m["laws"]:
        print(
            f"  {r['law']:<5}: {r['wall_s_median']:.2f} s ({r['runs_per_s']:.0f} runs/s, "
            f"{r['steps_per_s'] / 1e6:.2f} M steps/s; CPU {r['cpu_s_median']:.2f} s, "
            f"{r['cpu_us_per_step']:.2f} us/step), completed {r['completed_fraction']:.0%}, mean stop "
            f"{r['mean_stop_time_s']:.3f} s, under 60 s: {'yes' if r['under_60_s'] else 'NO'} (CPU / threads "
            f"{r['wall_s_if_cores_free']:.1f} s: the wall time on {r['threads_used']} free cores, extrapolated)"
        )
    for key, mj in m["mujoco"].items():
        if mj is None:
            print("  MuJoCo: not installed")
            continue
        print(
            f"  MuJoCo mj_step RK4 (1 ms, contacts/constraints off, open loop), {mj['threads']} thread(s): "
            f"{mj['runs']} runs x {mj['steps_per_run']} steps in {mj['wall_s_median']:.2f} s = "
            f"{mj['runs_per_s']:.1f} runs/s (CPU {mj['cpu_s_median']:.2f} s, {mj['cpu_us_per_step']:.2f} us/step); "
            f"{m['runs']} runs would take {m['runs'] / mj['runs_per_s']:.0f} s"
        )
        for r in m["laws"]:
            print(
                f"    {r['law']:<5} kernels / MuJoCo ({key.replace('_', ' ')}): {r[f'x_mujoco_{key}']:.2f}x runs/s, "
                f"{r[f'x_mujoco_{key}_per_step']:.2f}x steps/s (goal >= 2x)"
            )
    for r in m["laws"]:
        if "x_mujoco_per_cpu_s" in r:
            print(
                f"    {r['law']:<5} kernels / MuJoCo per CPU second (load-independent): {r['x_mujoco_per_cpu_s']:.2f}x "
                f"runs, {r['x_mujoco_per_cpu_step']:.2f}x steps"
            )
    s = out["scaling"]
    gains = f" (omega_n = {s['pd_omega_n_rad_s']:g} rad/s)" if s["pd_omega_n_rad_s"] else ""
    print(f"\n4. cost per run against n (chain of n repeated links, {s['law']}{gains} {s['duration_s']:g} s, 1 thread, "
          f"{s['runs_per_batch']} runs per batch, median of {s['repeat']})")  # fmt: skip
    print(f"{'n':>4}{'us/run':>12}{'shortest':>10}{'us/step':>10}{'done':>7}")
    for r in s["rows"]:
        print(
            f"{r['n']:>4}{r['us_per_run']:>12.0f}{r['us_per_run_shortest']:>10.0f}{r['us_per_step']:>10.2f}"
            f"{r['completed_fraction']:>7.0%}"
        )
    if s["exponent_per_run"] is not None:
        print(
            f"  least-squares fit: cost per run ~ n^{s['exponent_per_run']:.2f} (per step n^"
            f"{s['exponent_per_step']:.2f}; shortest of the repeats n^{s['exponent_per_run_shortest']:.2f}): "
            f"{'no faster' if s['no_faster_than_n2'] else 'FASTER'} than n^2"
        )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short durations and few runs (a smoke run)")
    ap.add_argument("--duration", type=float, default=10.0, help="seconds per run in 1-3 (default 10)")
    ap.add_argument("--runs", type=int, default=1000, help="Panda runs in 3 (default 1000)")
    ap.add_argument("--threads", type=int, default=2, help="threads in 3 (default 2)")
    ap.add_argument("--repeat", type=int, default=3, help="timings per case, the median reported (default 3)")
    ap.add_argument("--single-repeat", type=int, default=5, help="timings of the one run in 2 (default 5)")
    ap.add_argument("--mj-runs", type=int, default=20, help="MuJoCo runs timed in 3 (default 20)")
    ap.add_argument("--scaling-law", default="pd", help="law of 4 (default pd)")
    ap.add_argument("--omega-n", type=float, default=10.0, help="PD's omega_n in 4 [rad/s] (default 10; 0: the law's)")
    ap.add_argument("--scaling-duration", type=float, default=2.0, help="seconds per run in 4 (default 2)")
    ap.add_argument("--scaling-runs", type=int, default=20, help="runs per batch in 4 (default 20)")
    ap.add_argument("--scaling-repeat", type=int, default=5, help="timings per n in 4 (default 5)")
    ap.add_argument("--sizes", default="2,3,4,5,6,7,8,9,10,11,12", help="joint counts of 4")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench"))
    a = ap.parse_args(argv)
    if a.quick:
        a.duration, a.runs, a.repeat, a.single_repeat, a.mj_runs = 0.5, 50, 1, 2, 4
        a.scaling_duration, a.scaling_runs, a.scaling_repeat, a.sizes = 0.5, 2, 1, "2,4,7,12"
    sizes = [int(x) for x in a.sizes.split(",") if x]
    counts = (a.runs, a.threads, a.repeat, a.single_repeat, a.mj_runs, a.scaling_runs, a.scaling_repeat)
    if min(a.duration, a.scaling_duration) <= 0 or min(counts) < 1:
        print("bench_chain_engine: error: durations, counts and threads must be positive", file=sys.stderr)
        return 2
    out: dict = {
        "machine": {"cpus": os.cpu_count(), "load_before": os.getloadavg()[0]},
        "options": vars(a),
        "notes": [
            f"deviation: samples up to {MARGIN} steps before the earlier stop (all when both runs complete)",
            "only varsigma varies in 3: link masses are not a batch parameter for n != 2 arms yet",
            "MuJoCo: open loop, zero torque, RK4 at 1 ms (one RK4 step per period, as the kernels without "
            "friction), contacts and constraints off; the kernels also run the law and the metrics each step",
            "wall times are the kernel's (BatchResult.wall_time) unless named 'call'",
            "4: PD's kp, kd given explicitly (the rule at omega_n = --omega-n): the default omega_n = 20 rad/s "
            "diverges (non-finite state at 17 ms) on the 12-link chain on both engines, and a batch parameter "
            "omega_n does not change the derived kp, kd (toolkit/batch/engine.py resolve_params)",
        ],
    }
    t0 = time.perf_counter()
    out["laws"] = part_laws(a.duration, a.repeat)
    out["single"] = part_single(a.duration, a.single_repeat)
    out["many"] = part_many(a.runs, a.duration, a.threads, a.repeat, a.mj_runs)
    out["scaling"] = part_scaling(sizes, a.scaling_law, a.scaling_duration, a.scaling_runs, a.scaling_repeat, a.omega_n)
    out["machine"]["load_after"] = os.getloadavg()[0]
    out["total_s"] = time.perf_counter() - t0
    path = write_json(Path(a.out) / "chain_engine.json", _clean(out))
    report(out)
    print(f"\n{out['total_s']:.0f} s in all; wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
