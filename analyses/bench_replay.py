"""Benchmark of the replay (not a test): size of the exported HTML of the three reproduction runs
(10 s each, 30 fps) and its load time in headless Chromium (from navigation until the scene and
animation commands have run and two frames are drawn), median over repeats, with the machine it
ran on. Goals: <= 3 MB and <= 5 s.

    python analyses/bench_replay.py [--runs DIR] [--repeat R] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import _browser

from toolkit.io import write_json
from toolkit.record import load_record
from toolkit.replay import replay_html


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--runs",
        default="results/reproduction/runs",
        help="folder holding smc.npz, ftsmc.npz and bsmc.npz (default results/reproduction/runs)",
    )
    p.add_argument("--repeat", type=int, default=5, help="page loads; the median is reported (default 5)")
    p.add_argument("--out", default="results/bench", help="output folder (default results/bench)")
    args = p.parse_args(argv)
    names = ("smc", "ftsmc", "bsmc")
    try:
        records = {n: load_record(Path(args.runs) / f"{n}.npz") for n in names}
    except Exception as exc:  # noqa: BLE001 - one line, then exit 2
        print(f"bench_replay: error: {exc} (run analyses/reproduce_paper.py first)", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    page, info = replay_html(records)
    build_s = time.perf_counter() - t0
    path = Path(tempfile.mkdtemp()) / "replay.html"
    path.write_text(page, encoding="utf-8")
    res = {
        "size_bytes": len(page.encode("utf-8")),
        "build_s": build_s,
        "duration_s": info.duration,
        "runs": len(names),
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
        },
    }
    browser = _browser.find_browser()
    if browser is None:
        print("bench_replay: no chromium/chromedriver; load time not measured", file=sys.stderr)
    else:
        drv = _browser.start(*browser)
        try:
            loads = [_browser.load_replay(drv, path) for _ in range(args.repeat)]
        finally:
            drv.quit()
        res.update({"load_s_median": statistics.median(loads), "load_s_all": loads})
    print(
        f"replay of {len(names)} x {info.duration:g} s runs: {res['size_bytes'] / 1e6:.2f} MB, built in "
        f"{build_s:.2f} s"
        + (f", loads in {res['load_s_median']:.2f} s (median of {args.repeat})" if "load_s_median" in res else "")
    )
    write_json(Path(args.out) / "bench_replay.json", res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
