"""Benchmark of the batch engine (numbers are reported, not asserted).

Question: how fast does the compiled loop of :mod:`toolkit.batch` run studies of the paper's BSMC
(eq. 27-29) on the closed form against the reference path (the same loop with Pinocchio's ABA as the
rigid-body solve, one run after another), and do they keep the reference's numbers? Also: the first
compile of the one law a run needs, on a fresh kernel folder, in a fresh process.

1. 1000 BSMC runs x 10 s with varied forearm mass (x0.5-1.5), friction (all LuGre levels and
   dampings x0.5-2) and varsigma (log-uniform 1-100 1/s), seeded: wall time of the batch engine on
   ``--threads`` threads (median of ``--repeat``); wall time of the reference path measured on
   ``--ref-runs`` of those runs and extrapolated to all of them (stated as such); the ratio.
   Bars: <= 5 s wall; within 10 % of 2.07 s (the kernels before the one-loop move).
2. One run: ``run(paper_scenario("bsmc"), engine="kernels")`` end to end (scenario to full
   record, one thread; median of ``--single-repeat``) against real time (bar >= 1000x), with the
   share of the simulate_batch call (parameters, kernel, traces); its max |q - q_ref| [rad]
   against the reference path ``run(scenario)`` (bar 1e-12), and max |q - q_Radau| over the
   first ``--radau-seconds`` (the record's held torques replayed by scipy's Radau, rtol 1e-10;
   bar 1e-6 rad).
3. Scaling 1e2 .. 1e4 runs (1e5 with ``--with-1e5``), each in a fresh process: wall time, time
   per run, peak resident memory (resource.getrusage ru_maxrss; dominated by the imports) and the
   batch's own peak allocation (tracemalloc, numpy buffers).

4. ``--study`` (alone): what the documented study path costs beyond the kernels. The study of
   :data:`STUDY_SPEC` (1000 BSMC runs x 10 s, forearm mass U(1.795, 5.385) kg, friction scale
   U(0.5, 2), varsigma log-uniform on [3, 30] 1/s) through ``scorbot study run`` (a fresh process,
   a new store, ``NUMBA_NUM_THREADS=--threads``) against ``simulate_batch`` of the same runs' batch
   parameters in this process (made once, outside the timer, as the study makes them), and
   ``run_study`` in this process (wall and CPU time of every thread: on a shared machine the CPU
   time is the figure the load disturbs least), alternately, ``--repeat`` times; medians of the
   study's own wall time (its JSON ``wall_time``: the store, the runs' parameters, the batches, the
   chunks' saves), of the process (imports, the spec's checks and the store) and of the batch,
   their differences, the load average, and whether the store's rows hold the batch's numbers.
   Also once on a local Dask cluster (``--workers 2``).
5. ``--first-dask`` (alone): the first study of :data:`STUDY_SPEC` on a fresh local Dask cluster of
   ``--threads`` workers with nothing compiled: ``scorbot study run --workers`` in a fresh process
   with an empty kernel folder and numba cache (``SCORBOT_KERNEL_DIR``, ``NUMBA_CACHE_DIR``),
   ``--repeat`` times (medians of the study's own wall time and of the process's), then once on
   the caches the last one left, and whether its rows equal an in-process study's.

    python analyses/bench_study.py [--runs N] [--threads T] [--repeat R] [--ref-runs M] [--with-1e5] [--out DIR]
    python analyses/bench_study.py --study [--threads T] [--repeat R] [--out DIR]
    python analyses/bench_study.py --first-dask [--threads T] [--repeat R] [--out DIR]

Writes ``results/bench/study.json`` (``study_path.json`` with ``--study``, ``first_dask.json``
with ``--first-dask``). The machine is shared:
quote medians and ratios of one run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

from toolkit.io import write_json

ROOT = Path(__file__).resolve().parent.parent

STUDY_SPEC = """[study]
name = "bench-study-path"
runs = {runs}
seed = 3
[base]
"controller.name" = "bsmc"
duration = 10.0
[random]
"robot.link_mass.forearm" = {{ uniform = [1.795, 5.385] }}
"plant.friction.scale" = {{ uniform = [0.5, 2.0] }}
"controller.varsigma" = {{ loguniform = [3.0, 30.0] }}
"""


def study_params(n: int, seed: int = 1, duration: float = 10.0) -> dict:
    """Per-run parameters of the benchmark study (seeded): forearm mass x U(0.5, 1.5) of the
    bundled 3.59 kg, every LuGre level and damping x U(0.5, 2) (one factor per run), varsigma
    log-uniform on [1, 100] 1/s."""
    from toolkit.friction import PAPER_LUGRE

    rng = np.random.default_rng(seed)
    fm = rng.uniform(0.5, 1.5, n)
    ff = rng.uniform(0.5, 2.0, n)[:, None]
    vs = np.exp(rng.uniform(np.log(1.0), np.log(100.0), n))
    p = {"m2": 3.59 * fm, "varsigma": vs, "duration": duration}
    for k in ("Fs", "Fc", "sigma1", "sigma2"):
        p[k] = PAPER_LUGRE.array(k)[None, :] * ff
    return p


def _batch(st, p, threads, cpu=None):
    """(wall time [s], result); cpu, if a list, gets the process CPU time [s] (all threads)."""
    from toolkit.batch import simulate_batch

    c0 = time.process_time()
    t0 = time.perf_counter()
    res = simulate_batch(st, p, "bsmc", "printed", threads=threads)
    wall = time.perf_counter() - t0
    if cpu is not None:
        cpu.append(time.process_time() - c0)
    return wall, res


def _scale_child(n: int, threads: int) -> None:
    """One scaling point in this (fresh) process: prints a JSON line."""
    from toolkit.batch import batch_structure

    st = batch_structure()
    _batch(st, study_params(4, duration=0.01), threads)  # load the compiled kernels from the cache
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    params = study_params(n)
    tracemalloc.start()  # the batch's own arrays (numpy reports its buffers to tracemalloc)
    cpu: list = []
    wall, res = _batch(st, params, threads, cpu)
    traced = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(
        json.dumps(
            {
                "runs": n,
                "wall_s": wall,
                "us_per_run": 1e6 * wall / n,
                "cpu_s": cpu[0],
                "cpu_us_per_run": 1e6 * cpu[0] / n,
                "peak_rss_MiB": rss / 1024,
                "batch_peak_alloc_MiB": traced / 2**20,
                "batch_bytes_per_run": traced / n,
                "rss_before_MiB": rss0 / 1024,
                "completed_fraction": float(res.completed.mean()),
            }
        )
    )


def run(
    runs=1000, threads=2, repeat=3, ref_runs=3, scaling=(100, 1000, 10000), radau_seconds=2.0, single_repeat=31
) -> dict:
    from toolkit.batch import batch_structure, get_threads, simulate_batch

    out: dict = {"machine": {"cpus": os.cpu_count(), "numba_threads_max": None}, "notes": []}
    import numba

    out["machine"]["numba_threads_max"] = numba.config.NUMBA_NUM_THREADS
    out["machine"]["threading_layer"] = None
    t0 = time.perf_counter()
    st = batch_structure()
    warm = study_params(4, duration=0.01)
    _batch(st, warm, 1)
    _batch(st, warm, threads)
    out["compile_or_cache_load_s"] = time.perf_counter() - t0
    try:
        out["machine"]["threading_layer"] = numba.threading_layer()
    except ValueError:
        pass
    out["closed_form_check"] = st.check

    # 1. the study
    p = study_params(runs)
    walls, cpus, res = [], [], None
    for _ in range(repeat):
        w, res = _batch(st, p, threads, cpus)
        walls.append(w)
    wall = statistics.median(walls)
    ref = {k: (v[:ref_runs] if np.ndim(v) else v) for k, v in p.items()}
    simulate_batch(st, {"duration": 0.01}, "bsmc", "printed", engine="pinocchio", n=1)  # its loop compiled or loaded
    t0 = time.perf_counter()
    simulate_batch(st, ref, "bsmc", "printed", engine="pinocchio")
    ref_wall = time.perf_counter() - t0
    ref_per_run = ref_wall / ref_runs
    out["study"] = {
        "runs": runs,
        "duration_s": 10.0,
        "threads": threads,
        "threads_used": res.threads,
        "wall_s_median": wall,
        "wall_s_all": walls,
        "us_per_run": 1e6 * wall / runs,
        "cpu_s_median": statistics.median(cpus),
        "wall_s_if_cores_free": statistics.median(cpus) / max(res.threads, 1),
        "load_average_1min_before": os.getloadavg()[0],
        "completed_fraction": float(res.completed.mean()),
        "reference_runs_measured": ref_runs,
        "reference_s_per_run": ref_per_run,
        "reference_s_extrapolated": ref_per_run * runs,
        "speedup": ref_per_run * runs / wall,
        "bar": "<= 5 s wall, and within 10 % of 2.07 s (the kernels before the one-loop move)",
        "meets_bar": bool(wall <= 5.0 and wall <= 1.1 * 2.07),
    }
    out["notes"].append(
        f"reference path time measured on {ref_runs} runs of the study and extrapolated linearly to {runs}"
    )

    # 2. one run: run(scenario, engine="kernels") end to end (the bar), the kernel alone, and the
    #    reference path run(scenario) (Pinocchio's ABA) for the deviation
    from toolkit.runner import run as run_scenario
    from toolkit.scenario import paper_scenario

    sc = paper_scenario("bsmc")
    rec = run_scenario(sc, engine="kernels")  # warm: model cache, kernels loaded
    singles, single_cpu, batch = [], [], []
    for _ in range(single_repeat):
        c0 = time.process_time()
        t0 = time.perf_counter()
        rec = run_scenario(sc, engine="kernels")
        singles.append(time.perf_counter() - t0)
        single_cpu.append(time.process_time() - c0)
        batch.append(float(rec.meta["wall_time"]))  # simulate_batch: params, kernel, traces
    t0 = time.perf_counter()
    py = run_scenario(sc)
    py_wall = time.perf_counter() - t0
    dev = float(np.abs(rec.q - py.q).max())
    wall = statistics.median(singles)
    single = {
        "what": "run(paper_scenario('bsmc'), engine='kernels'), 10 s at 1 kHz, a full record (every sample)",
        "repeat": single_repeat,
        "wall_s_median": wall,
        "wall_s_quartiles": [float(x) for x in np.percentile(singles, [25, 75])],
        "real_time_factor": 10.0 / wall,
        "cpu_s_median": statistics.median(single_cpu),
        "real_time_factor_cpu": 10.0 / statistics.median(single_cpu),
        "batch_call_s_median": statistics.median(batch),
        "batch_call_real_time_factor": 10.0 / statistics.median(batch),
        "outside_batch_call_s_median": statistics.median(np.subtract(singles, batch)),
        "reference_path_wall_s": py_wall,
        "max_abs_q_minus_reference_path_rad": dev,
        "bar": ">= 1000x real time end to end, 1e-12 rad to the reference path, 1e-6 rad to a stiff reference",
    }
    if radau_seconds > 0:
        from toolkit import load_model
        from toolkit.friction import LuGre
        from toolkit.plant import Plant
        from toolkit.reference_integrator import replay_reference

        K = int(round(radau_seconds / 1e-3))
        t0 = time.perf_counter()
        X = replay_reference(Plant(load_model(geometry=False), LuGre()), rec, steps=K)
        single["radau_seconds"] = radau_seconds
        single["radau_wall_s"] = time.perf_counter() - t0
        single["max_abs_q_minus_radau_rad"] = float(np.abs(X[:, :2] - rec.q[: K + 1]).max())
    single["meets_bar"] = bool(
        single["real_time_factor"] >= 1000.0 and dev <= 1e-12 and single.get("max_abs_q_minus_radau_rad", 0.0) <= 1e-6
    )
    out["single_run"] = single

    # 0. the first compile of one law (BSMC on the closed form) in a fresh process and kernel folder
    import tempfile

    with tempfile.TemporaryDirectory() as kd:
        code = (
            "import time; t = time.perf_counter(); from toolkit.batch import batch_structure, simulate_batch; "
            "st = batch_structure(); t1 = time.perf_counter(); "
            "simulate_batch(st, {'duration': 0.01}, 'bsmc', 'printed', threads=1); "
            "print(t1 - t, time.perf_counter() - t1)"
        )
        env = {**os.environ, "SCORBOT_KERNEL_DIR": kd}
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
        imp, first = (float(x) for x in r.stdout.split())
    out["first_compile"] = {
        "what": "simulate_batch of one BSMC run (serial loop) in a fresh process with an empty kernel folder",
        "import_and_structure_s": imp,
        "compile_and_run_s": first,
        "bar": "< 10 s",
        "load_average_1min_before": os.getloadavg()[0],
    }

    # 3. scaling, each point in a fresh process (clean peak memory)
    pts = []
    out["load_average_1min_before_scaling"] = os.getloadavg()[0]
    for n in scaling:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--_scale-child", str(n), "--threads", str(threads)]
        r = subprocess.run(cmd, capture_output=True, text=True, check=True, cwd=ROOT)
        pts.append(json.loads(r.stdout.strip().splitlines()[-1]))
    out["scaling"] = pts
    out["threads_in_this_process"] = get_threads()
    return out


def study_path(runs=1000, threads=2, repeat=3, dask=True) -> dict:
    """Item 4 of the module docstring: ``scorbot study run`` against ``simulate_batch`` of the same runs."""
    import shutil
    import tempfile

    from toolkit.batch import simulate_batch
    from toolkit.store import read_store
    from toolkit.study import StudySpec
    from toolkit.study_chunk import _batch_rows
    from toolkit.study_run import run_study

    text = STUDY_SPEC.format(runs=runs)
    st = StudySpec.from_toml(text)
    made = list(_batch_rows(st, list(range(st.total))))  # the runs' batch parameters, as the study makes them
    makers = {id(m): m for _, _, (m, _, _) in made}
    assert len(makers) == 1 and all(e is None for _, _, (_, _, e) in made), "one batch, every run made"
    maker = next(iter(makers.values()))
    rows = [r for _, _, (_, r, _) in made]
    params = {k: np.asarray([r[k] for r in rows], dtype=float) for k in rows[0]}
    args = (maker.structure, params, maker.law, maker.variant)
    simulate_batch(maker.structure, {k: v[:4] for k, v in params.items()} | {"duration": 0.01}, maker.law,
                   maker.variant, threads=threads)  # fmt: skip
    tmp = Path(tempfile.mkdtemp(prefix="bench_study_path_"))
    spec = tmp / "spec.toml"
    spec.write_text(text)
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads), "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "toolkit.cli", "study", "run", str(spec), "--json"]
    out: dict = {"spec": text, "runs": st.total, "threads": threads, "repeat": repeat, "trials": []}
    res = None
    try:
        subprocess.run([*cmd, "--out", str(tmp / "warm"), "--runs", "2"], env=env, check=True, capture_output=True)
        for i in range(repeat):
            load = os.getloadavg()[0]
            c0 = time.process_time()
            t0 = time.perf_counter()
            res = simulate_batch(*args, threads=threads, check_runs=2)
            batch, batch_cpu = time.perf_counter() - t0, time.process_time() - c0
            c0 = (
                time.process_time()
            )  # the study in this process: its CPU time (every thread) is the load's least victim
            t0 = time.perf_counter()
            here = run_study(st, tmp / f"here{i}")
            here_wall, here_cpu = time.perf_counter() - t0, time.process_time() - c0
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            p = subprocess.run([*cmd, "--out", str(tmp / f"st{i}")], env=env, capture_output=True, text=True)
            proc = time.perf_counter() - t0
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            if p.returncode != 0:
                raise RuntimeError(f"scorbot study run failed: {p.stderr.strip()}")
            j = json.loads(p.stdout)
            out["trials"].append({
                "load_average_1min_before": load, "batch_wall_s": batch, "batch_cpu_s": batch_cpu,
                "study_wall_s": j["wall_time"], "process_wall_s": proc,
                "study_here_wall_s": here_wall, "study_here_reported_wall_s": here.wall_time,
                "study_here_cpu_s": here_cpu,
                "process_cpu_s": (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime),
                "scheduler": j["scheduler"], "runs_done": j["runs_done"],
            })  # fmt: skip
        table = read_store(tmp / "st0")[2]
        same = all(
            np.array_equal(
                np.asarray(table.column(f"max_abs_xi_{i}"), dtype=float), res.metrics["max_abs_xi"][:, i - 1]
            )
            for i in (1, 2)
        )
        out["store_holds_the_batch_numbers"] = bool(same)
        if dask:
            t0 = time.perf_counter()
            p = subprocess.run([*cmd, "--out", str(tmp / "dask"), "--workers", str(threads)], env=env,
                               capture_output=True, text=True, check=True)  # fmt: skip
            j = json.loads(p.stdout)
            out["local_dask_cluster"] = {
                "workers": threads, "study_wall_s": j["wall_time"], "process_wall_s": time.perf_counter() - t0,
                "scheduler": j["scheduler"], "load_average_1min_before": out["trials"][-1]["load_average_1min_before"],
                "same_rows_as_in_process": read_store(tmp / "dask")[2].equals(table),
            }  # fmt: skip
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    keys = ("batch_wall_s", "batch_cpu_s", "study_wall_s", "process_wall_s", "study_here_wall_s", "study_here_cpu_s")
    med = {k: statistics.median(t[k] for t in out["trials"]) for k in keys}
    out["median"] = med | {
        "study_minus_batch_s": statistics.median(t["study_wall_s"] - t["batch_wall_s"] for t in out["trials"]),
        "process_minus_batch_s": statistics.median(t["process_wall_s"] - t["batch_wall_s"] for t in out["trials"]),
        "study_here_minus_batch_cpu_s": statistics.median(
            t["study_here_cpu_s"] - t["batch_cpu_s"] for t in out["trials"]
        ),
    }
    return out


def first_dask(runs=1000, workers=2, repeat=3) -> dict:
    """Item 5 of the module docstring: the first study on a fresh local cluster, nothing compiled."""
    import shutil
    import tempfile

    from toolkit.store import read_store

    text = STUDY_SPEC.format(runs=runs)
    tmp = Path(tempfile.mkdtemp(prefix="bench_first_dask_"))
    spec = tmp / "spec.toml"
    spec.write_text(text)
    cmd = [sys.executable, "-m", "toolkit.cli", "study", "run", str(spec), "--json"]
    out: dict = {"machine": {"cpus": os.cpu_count(), "platform": platform.platform()}, "spec": text,
                 "workers": workers, "repeat": repeat, "trials": []}  # fmt: skip

    def study(i, caches, *extra):
        env = {**os.environ, "PYTHONPATH": str(ROOT), "SCORBOT_KERNEL_DIR": str(tmp / f"k{caches}"),
               "NUMBA_CACHE_DIR": str(tmp / f"n{caches}")}  # fmt: skip
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        p = subprocess.run([*cmd, "--out", str(tmp / f"st{i}"), *extra], env=env, capture_output=True, text=True)
        proc = time.perf_counter() - t0
        if p.returncode != 0:
            raise RuntimeError(f"scorbot study run failed: {p.stderr.strip()}")
        j = json.loads(p.stdout)
        return {"load_average_1min_before": load, "study_wall_s": j["wall_time"], "process_wall_s": proc,
                "scheduler": j["scheduler"], "runs_done": j["runs_done"]}  # fmt: skip

    try:
        for i in range(repeat):
            out["trials"].append(study(i, i, "--workers", str(workers)))
        out["cached"] = study("cached", repeat - 1, "--workers", str(workers))
        study("here", repeat - 1)
        out["same_rows_as_in_process"] = read_store(tmp / f"st{repeat - 1}")[2].equals(read_store(tmp / "sthere")[2])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    out["median"] = {k: statistics.median(t[k] for t in out["trials"]) for k in ("study_wall_s", "process_wall_s")}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--ref-runs", type=int, default=3)
    ap.add_argument("--radau-seconds", type=float, default=2.0, help="0: skip the stiff reference")
    ap.add_argument("--single-repeat", type=int, default=31, help="timed repeats of the one run")
    ap.add_argument("--scaling", default="100,1000,10000", help="comma-separated run counts")
    ap.add_argument("--with-1e5", action="store_true", help="add 100000 runs to the scaling")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench"))
    ap.add_argument("--study", action="store_true", help="only item 4: scorbot study run against simulate_batch")
    ap.add_argument("--no-dask", action="store_true", help="with --study: skip the local Dask cluster's run")
    ap.add_argument("--first-dask", action="store_true", help="only item 5: the first study on a fresh cluster")
    ap.add_argument("--_scale-child", type=int, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.first_dask:
        out = first_dask(a.runs, a.threads, a.repeat)
        path = write_json(Path(a.out) / "first_dask.json", out)
        for t in out["trials"]:
            print(f"  load {t['load_average_1min_before']:.1f}: study {t['study_wall_s']:.2f} s, "
                  f"process {t['process_wall_s']:.2f} s")  # fmt: skip
        m, c = out["median"], out["cached"]
        print(
            f"first study of {a.runs} BSMC runs x 10 s on a fresh {a.threads}-worker "
            f"local cluster, nothing compiled, median of {a.repeat}: study {m['study_wall_s']:.2f} s, process "
            f"{m['process_wall_s']:.2f} s; cached: study {c['study_wall_s']:.2f} s, "
            f"process {c['process_wall_s']:.2f} s; same rows as in-process: {out['same_rows_as_in_process']}"
        )
        print(f"wrote {path}")
        return 0
    if a.study:
        out = study_path(a.runs, a.threads, a.repeat, not a.no_dask)
        path = write_json(Path(a.out) / "study_path.json", out)
        m = out["median"]
        for t in out["trials"]:
            print(
                f"  load {t['load_average_1min_before']:.1f}: batch {t['batch_wall_s']:.2f} s "
                f"({t['batch_cpu_s']:.2f} s CPU), study {t['study_wall_s']:.2f} s, process {t['process_wall_s']:.2f} s "
                f"({t['process_cpu_s']:.2f} s CPU), {t['scheduler']}; run_study here {t['study_here_wall_s']:.2f} s "
                f"({t['study_here_cpu_s']:.2f} s CPU)"
            )
        print(
            f"{out['runs']} BSMC runs x 10 s on {out['threads']} threads, median of {out['repeat']}: "
            f"scorbot study run {m['study_wall_s']:.2f} s (process {m['process_wall_s']:.2f} s), simulate_batch "
            f"{m['batch_wall_s']:.2f} s: the study path adds {m['study_minus_batch_s']:.2f} s "
            f"({m['process_minus_batch_s']:.2f} s with the process's start; in CPU time, run_study in this process "
            f"adds {m['study_here_minus_batch_cpu_s']:.2f} s to the batch's {m['batch_cpu_s']:.2f} s); "
            f"store = batch numbers: "
            f"{out['store_holds_the_batch_numbers']}"
        )
        if "local_dask_cluster" in out:
            d = out["local_dask_cluster"]
            print(f"  --workers {d['workers']} (local Dask cluster): study {d['study_wall_s']:.2f} s, "
                  f"process {d['process_wall_s']:.2f} s, same rows: {d['same_rows_as_in_process']}")  # fmt: skip
        print(f"wrote {path}")
        return 0
    if a._scale_child is not None:
        _scale_child(a._scale_child, a.threads)
        return 0
    scaling = [int(x) for x in a.scaling.split(",") if x] + ([100000] if a.with_1e5 else [])
    out = run(a.runs, a.threads, a.repeat, a.ref_runs, scaling, a.radau_seconds, a.single_repeat)
    path = write_json(Path(a.out) / "study.json", out)
    s, o = out["study"], out["single_run"]
    print(
        f"{s['runs']} BSMC runs x 10 s: {s['wall_s_median']:.2f} s on {s['threads_used']} threads "
        f"({s['cpu_s_median']:.2f} s CPU, load {s['load_average_1min_before']:.1f}) "
        f"(reference path ~{s['reference_s_extrapolated']:.0f} s, extrapolated: {s['speedup']:.0f}x); "
        f"one run(scenario, engine='kernels') {o['wall_s_median'] * 1e3:.2f} ms ({o['real_time_factor']:.0f}x real "
        f"time; simulate_batch {o['batch_call_s_median'] * 1e3:.2f} ms of it), "
        f"{o['max_abs_q_minus_reference_path_rad']:.1e} rad from the reference path, "
        f"{o.get('max_abs_q_minus_radau_rad', float('nan')):.1e} rad from Radau"
    )
    fc = out["first_compile"]
    print(f"first compile of bsmc on a fresh kernel folder: {fc['compile_and_run_s']:.1f} s")
    for pt in out["scaling"]:
        print(
            f"  {pt['runs']:>7d} runs: {pt['wall_s']:.2f} s, {pt['us_per_run']:.0f} us/run "
            f"({pt['cpu_us_per_run']:.0f} us CPU), "
            f"{pt['peak_rss_MiB']:.0f} MiB peak RSS, batch {pt['batch_bytes_per_run']:.0f} B/run"
        )
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
