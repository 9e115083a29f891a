"""Benchmark of studies on Dask: the same BSMC study through a local cluster of 2
workers and through an external cluster started with ``dask scheduler`` / ``dask worker`` on this
machine (the stores must be identical), Dask's per-task overhead, time and peak memory from 10^2 to
10^4 runs (10^5 with --big), and an estimate of 10^6 and 10^7 runs on 100 workers from the
measured per-run cost and per-task overhead. Timings are reported, never asserted.

Writes ``results/bench/dask.json``.

    python analyses/bench_dask.py [--runs 1000] [--big] [--out results/bench]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_study import STUDY_SPEC as SPEC  # the same 1000-run BSMC study as bench_study's


def _dask() -> str:
    """The ``dask`` command installed beside this Python (the venv's)."""
    return str(Path(sys.executable).with_name("dask"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _peak_mb(client) -> dict:
    def rss():
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    workers = client.run(rss)
    return {"client_MB": rss(), "workers_MB": sorted(workers.values())}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="Dask study benchmark: local vs external cluster, overhead, scaling.")
    p.add_argument("--runs", type=int, default=1000, help="runs of the comparison study (default 1000)")
    p.add_argument("--big", action="store_true", help="also 10^5 runs (several minutes)")
    p.add_argument("--out", default="results/bench", help="output folder (default results/bench)")
    args = p.parse_args(argv)

    from distributed import Client, LocalCluster

    from toolkit.io import write_json
    from toolkit.store import read_store
    from toolkit.study import StudySpec
    from toolkit.study_run import run_study

    tmp = Path(tempfile.mkdtemp(prefix="bench_dask_"))
    out = {"machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version()}}
    try:
        st = StudySpec.from_toml(SPEC.format(runs=args.runs))
        # 1. local cluster of 2 workers (started by the toolkit)
        t0 = time.perf_counter()
        a = run_study(st, tmp / "local", workers=2)
        out["local_cluster"] = {"runs": a.runs_done, "wall_s": time.perf_counter() - t0, "scheduler": a.scheduler}
        # 2. an external cluster: dask scheduler + dask worker, as a user would start them
        port = _free_port()
        env = dict(os.environ, NUMBA_NUM_THREADS="1")
        sched = subprocess.Popen(
            [_dask(), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
        )  # fmt: skip
        work = subprocess.Popen(
            [_dask(), "worker", f"tcp://127.0.0.1:{port}", "--nworkers", "2", "--nthreads", "1", "--no-dashboard"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
        )  # fmt: skip
        try:
            addr = f"tcp://127.0.0.1:{port}"
            client = Client(addr, timeout="30s")
            client.wait_for_workers(2, timeout=60)
            t0 = time.perf_counter()
            b = run_study(st, tmp / "external", scheduler=addr)
            out["external_cluster"] = {"runs": b.runs_done, "wall_s": time.perf_counter() - t0, "scheduler": addr}
            # 3. per-task overhead: no-op tasks through the same scheduler
            n = 2000
            t0 = time.perf_counter()
            client.gather(client.map(int, range(n), pure=False))
            out["dask_overhead_per_task_s"] = (time.perf_counter() - t0) / n
            client.close()
        finally:
            work.terminate()
            sched.terminate()
            work.wait(30)
            sched.wait(30)
        ta, tb = read_store(tmp / "local")[2], read_store(tmp / "external")[2]
        out["stores_identical"] = bool(ta.equals(tb))
        # 4. scaling, on a local cluster of 2 workers that the benchmark owns (to read its memory)
        sizes = [100, 1000, 10_000] + ([100_000] if args.big else [])
        out["scaling"] = []
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, env={"NUMBA_NUM_THREADS": "1"})  # fmt: skip
        client = Client(cluster)
        try:
            for n_runs in sizes:
                sst = StudySpec.from_toml(SPEC.format(runs=n_runs))
                t0 = time.perf_counter()
                run_study(sst, tmp / f"scale{n_runs}", scheduler=cluster.scheduler_address)
                wall = time.perf_counter() - t0
                files = [f for f in (tmp / f"scale{n_runs}").rglob("*") if f.is_file()]
                row = {"runs": n_runs, "wall_s": wall, "runs_per_s": n_runs / wall, **_peak_mb(client)}
                out["scaling"].append(row | {"store_MB": sum(f.stat().st_size for f in files) / 1e6})
                shutil.rmtree(tmp / f"scale{n_runs}", ignore_errors=True)
                print(json.dumps(out["scaling"][-1]), flush=True)
        finally:
            client.close()
            cluster.close()
        # 5. estimate for 10^6 and 10^7 runs on 100 workers
        last = out["scaling"][-1]
        per_run_core = 2 * last["wall_s"] / last["runs"]  # s per run per worker (2 workers)
        over = out["dask_overhead_per_task_s"]
        est = {}
        for n_runs in (10**6, 10**7):
            chunk = 400  # the toolkit's chunk size for 10 s runs at 1 kHz (about 2 s of work)
            tasks = n_runs / chunk
            est[str(n_runs)] = {
                "workers": 100,
                "tasks": tasks,
                "wall_s": n_runs * per_run_core / 100 + tasks * over,
                "rule": "runs x (per-run cost per worker) / 100 + tasks x (Dask per-task overhead, serialised at the "
                "scheduler); client-side Parquet writes overlap",
            }
        out["estimate_100_workers"] = {"per_run_per_worker_s": per_run_core, **est}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    write_json(Path(args.out) / "dask.json", out)
    print(json.dumps({k: v for k, v in out.items() if k != "scaling"}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
