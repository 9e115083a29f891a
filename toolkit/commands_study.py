"""``scorbot study run|example|show``: studies of many runs (toolkit.study), thin over the toolkit."""

from __future__ import annotations

import json
import sys

from .errors import InputError

__all__ = ["cmd_study_run", "cmd_study_example", "cmd_study_show", "add_study_parser"]


def add_study_parser(sub, parser_class) -> None:
    st = sub.add_parser("study", help="studies of many runs on Dask, into a resumable Parquet store")
    ss = st.add_subparsers(dest="study_command", required=True, parser_class=parser_class)
    r = ss.add_parser("run", help="run a study spec (TOML) into a store; a store that exists is resumed")
    r.add_argument("spec", metavar="SPEC.toml", help="the study spec (scorbot study example prints one)")
    r.add_argument("--out", required=True, metavar="DIR", help="the store (a folder; resumed when it holds this study)")
    r.add_argument("--runs", type=int, help="draws of the random axes per grid point (overrides [study] runs)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="change a base scenario key")
    r.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://HOST:8786")
    r.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")
    r.add_argument("--chunk-size", type=int, help="runs per Dask task (default: about 20 s of work per task)")
    r.add_argument("--json", action="store_true", help="print one JSON object (no progress bar)")
    r.set_defaults(func=cmd_study_run)
    e = ss.add_parser("example", help="print a commented study spec that runs in under a minute")
    e.set_defaults(func=cmd_study_example, json=False)
    s = ss.add_parser("show", help="summarise a store, or print one run's scenario")
    s.add_argument("store", metavar="DIR")
    s.add_argument("--run", type=int, metavar="K", help="one run of the study")
    s.add_argument(
        "--scenario", action="store_true", help="with --run: print its scenario (what simulate --scenario reads)"
    )
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_study_show)


def cmd_study_example(args) -> dict:
    from .study import EXAMPLE_SPEC

    sys.stdout.write(EXAMPLE_SPEC)
    return {}


def cmd_study_run(args) -> dict:
    from .study import StudySpec, run_study

    if args.workers is not None and not (1 <= args.workers <= 512):
        raise InputError(f"--workers must be between 1 and 512, got {args.workers}")
    if args.chunk_size is not None and not (1 <= args.chunk_size <= 100_000):
        raise InputError(f"--chunk-size must be between 1 and 100000, got {args.chunk_size}")
    if args.scheduler is not None and not args.scheduler.startswith(("tcp://", "tls://", "inproc://")):
        raise InputError(f"--scheduler must be an address like tcp://HOST:PORT, got {args.scheduler!r}")
    if not args.out.strip():
        raise InputError("--out needs a folder name")
    import logging

    logging.getLogger("distributed").setLevel(logging.ERROR)  # its warnings on Ctrl-C are not the user's line
    st = StudySpec.from_file(args.spec).with_changes(args.runs, args.set)
    bar = None

    def progress(done, total):  # the bar starts at the first report: none is drawn before an early error
        nonlocal bar
        if args.json:
            return
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=total, initial=done, unit="run", desc=st.name, file=sys.stderr, dynamic_ncols=True)
        bar.n = done
        bar.refresh()

    try:
        res = run_study(
            st, args.out, scheduler=args.scheduler, workers=args.workers, progress=progress, chunk_size=args.chunk_size
        )
    finally:
        if bar is not None:
            bar.close()
    out = res.as_dict()
    out["complete"] = not res.interrupted and res.runs_done == res.runs_total
    if not args.json:
        print(
            f"{st.name}: {res.runs_done}/{res.runs_total} runs in the store {res.out} ({res.runs_new} new, "
            f"{res.runs_failed} not completed), {res.sim_seconds:.1f} simulated s in {res.wall_time:.1f} s wall; "
            f"engine {res.engine}; scheduler {res.scheduler}"
        )
    return out


def cmd_study_show(args) -> dict:
    import numpy as np

    from .study import read_store

    st, info, table = read_store(args.store)
    if args.run is not None:
        sc = st.scenario(args.run)
        if args.scenario:
            if not args.json:
                print(sc.to_json())
            return sc.to_dict()
        rows = table.filter(np.asarray(table.column("run")) == args.run).to_pylist() if table.num_rows else []
        out = {"run": args.run, "axes": st.axis_values(args.run), "result": rows[0] if rows else None}
        if not args.json:
            print(json.dumps(out, indent=2, default=str))
        return out
    if args.scenario:
        raise InputError("--scenario needs --run K")
    done = table.num_rows
    completed = int(np.sum(np.asarray(table.column("completed")))) if done else 0
    out = {
        "store": str(args.store),
        "name": st.name,
        "runs_total": st.total,
        "runs_done": done,
        "runs_completed": completed,
        "grid": {k: list(v) for k, v in st.grid},
        "random": {k: {d: list(p)} for k, d, p in st.random},
        "toolkit_version": info.get("toolkit_version"),
        "columns": table.column_names,
    }
    if done and "max_abs_xi_1" in table.column_names:
        xi = np.maximum(np.asarray(table.column("max_abs_xi_1")), np.asarray(table.column("max_abs_xi_2")))
        out["fraction_leaving_funnel"] = float(np.mean(~np.asarray(table.column("completed")) | (xi >= 1)))
    if not args.json:
        print(f"{st.name}: {done}/{st.total} runs done, {completed} completed; store {args.store}")
        for k, v in out["grid"].items():
            print(f"  grid   {k} = {v}")
        for k, v in out["random"].items():
            print(f"  random {k} ~ {v}")
        if "fraction_leaving_funnel" in out:
            print(f"  fraction of runs leaving the funnel (|xi| >= 1 or stopped): {out['fraction_leaving_funnel']:.3f}")
    return out
