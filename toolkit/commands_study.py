"""``scorbot study run|example|show``: studies of many runs (toolkit.study), thin over the toolkit."""

from __future__ import annotations

import sys

from .errors import InputError

__all__ = ["cmd_study_run", "cmd_study_example", "cmd_study_show", "add_study_parser"]


def add_study_parser(sub, parser_class) -> None:
    st = sub.add_parser("study", help="studies of many runs (in-process or on Dask), into a resumable Parquet store")
    ss = st.add_subparsers(
        dest="study_command", required=True, parser_class=parser_class, metavar="{run,example,show}",
        title="subcommands",
    )  # fmt: skip
    r = ss.add_parser("run", help="run a study spec (TOML) into a store; a store that exists is resumed")
    r.add_argument("spec", metavar="SPEC.toml", help="the study spec (scorbot study example prints one)")
    r.add_argument("--out", required=True, metavar="DIR", help="the store (a folder; resumed when it holds this study)")
    r.add_argument("--runs", type=int, help="draws of the random axes per grid point (overrides [study] runs)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="change a base scenario key")
    r.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://HOST:8786")
    r.add_argument(
        "--workers", type=int, metavar="N",
        help="run on a local Dask cluster of N worker processes (default: in this process, on numba's threads)",
    )  # fmt: skip
    r.add_argument(
        "--chunk-size", type=int, help="runs per chunk (default: about 2 s of one core's work, at most 1/8 of the runs)"
    )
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
    s.add_argument(
        "--threshold", type=float, metavar="P",
        help="decide 'P(leave the funnel) <= P' per grid point from its 95 %% interval (and how many more runs would)",
    )  # fmt: skip
    s.add_argument("--json", action="store_true", help="print one JSON object (the same figures)")
    s.set_defaults(func=cmd_study_show)


def cmd_study_example(args) -> dict:
    from .study import EXAMPLE_SPEC

    sys.stdout.write(EXAMPLE_SPEC)
    return {}


def cmd_study_run(args) -> dict:
    from .study import StudySpec
    from .study_run import parse_scheduler, run_study

    if args.workers is not None and not (1 <= args.workers <= 512):
        raise InputError(f"--workers must be between 1 and 512, got {args.workers}")
    if args.chunk_size is not None and not (1 <= args.chunk_size <= 100_000):
        raise InputError(f"--chunk-size must be between 1 and 100000, got {args.chunk_size}")
    if args.scheduler is not None:
        parse_scheduler(args.scheduler)
        if args.workers is not None:
            raise InputError(
                "--workers is for the local cluster; with --scheduler the scheduler's workers run the study"
            )
    if not args.out.strip():
        raise InputError("--out needs a folder name")
    import logging

    logging.getLogger("distributed").setLevel(logging.ERROR)  # its warnings on Ctrl-C are not the user's line
    changed = args.runs is not None or bool(args.set)  # then with_changes checks the changed spec's runs
    st = StudySpec.from_file(args.spec, check=not changed).with_changes(args.runs, args.set)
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
    if res.interrupted:
        out["resume"] = _resume_command(args)
    if not args.json:
        head = f"{st.name}: interrupted; " if res.interrupted else f"{st.name}: "
        print(
            f"{head}{res.runs_done}/{res.runs_total} runs in the store {res.out} ({res.runs_new} new): "
            f"{res.runs_left_funnel} left the funnel, {res.runs_failed} failed (an error; reasons in the 'error' "
            f"column); {res.sim_seconds:.1f} simulated s in {res.wall_time:.1f} s wall; engine {res.engine}; "
            f"scheduler {res.scheduler}"
        )
        if res.interrupted:
            print(f"to resume (only the missing runs run): {out['resume']}")
    return out


def _resume_command(args) -> str:
    import shlex

    cmd = ["scorbot", "study", "run", args.spec, "--out", args.out]
    if args.runs is not None:
        cmd += ["--runs", str(args.runs)]
    for s_ in args.set:
        cmd += ["--set", s_]
    for opt, v in (("--scheduler", args.scheduler), ("--workers", args.workers), ("--chunk-size", args.chunk_size)):
        if v is not None:
            cmd += [opt, str(v)]
    return shlex.join(cmd)


def cmd_study_show(args) -> dict:
    import numpy as np

    from .stats import fraction, runs_to_decide
    from .store import read_store

    if args.threshold is not None and not (0.0 <= args.threshold <= 1.0):
        raise InputError(f"--threshold must be a probability in [0, 1], got {args.threshold}")
    st, info, table = read_store(args.store)
    if args.run is not None:
        st.axis_values(args.run)  # refuses an index outside the study
        if args.scenario:
            try:
                sc = st.scenario(args.run)
            except InputError as exc:
                raise InputError(f"run {args.run} of the study cannot be made (a failed run): {exc}") from None
            if not args.json:
                print(sc.to_json())
            return sc.to_dict()
        rows = table.filter(np.asarray(table.column("run")) == args.run).to_pylist() if table.num_rows else []
        out = {"run": args.run, "axes": st.axis_values(args.run), "result": rows[0] if rows else None}
        if not args.json:
            r = out["result"]
            state = "not run yet" if r is None else ("failed: " + r["error"]) if r["failed"] else (
                "left the funnel" if r["left_funnel"] else "stayed inside the funnel")  # fmt: skip
            print(f"run {args.run} of {st.name}: {state}")
            for k, v in out["axes"].items():
                print(f"  {k} = {v}")
            for k, v in (r or {}).items():
                if k.startswith(("max_abs_xi_", "rms_error_", "stop_")) and v not in ("", None):
                    print(f"  {k} = {v}")
        return out
    if args.scenario:
        raise InputError("--scenario needs --run K")
    g = np.asarray(table.column("grid_point"))
    failed = np.asarray(table.column("failed"), dtype=bool)
    left = np.asarray(table.column("left_funnel"), dtype=bool)
    points = []
    for p in range(st.grid_points):
        m = g == p
        n_done, n_failed, k = int(m.sum()), int(failed[m].sum()), int(left[m].sum())
        fr = fraction(k, n_done - n_failed)
        pt = {"grid_point": p, "axes": dict(zip([k_ for k_, _ in st.grid], _grid_values(st, p), strict=True)),
              "runs": st.runs, "runs_done": n_done, "runs_failed": n_failed, "left_funnel": fr.as_dict()}  # fmt: skip
        if args.threshold is not None:
            more = runs_to_decide(fr, args.threshold)
            pt["decision"] = {"claim": f"P(leave the funnel) <= {args.threshold:g}",
                              "verdict": _verdict(fr, args.threshold), "more_runs_to_decide": more}  # fmt: skip
        points.append(pt)
    done = table.num_rows
    out = {
        "store": str(args.store),
        "name": st.name,
        "runs_total": st.total,
        "runs_done": done,
        "runs_failed": int(failed.sum()),
        "runs_left_funnel": int(left.sum()),
        "left_funnel": fraction(int(left.sum()), done - int(failed.sum())).as_dict(),
        "grid": {k: list(v) for k, v in st.grid},
        "random": {k: {d: list(p)} for k, d, p in st.random},
        "grid_points": points,
        "toolkit_version": info.get("toolkit_version"),
        "columns": table.column_names,
    }
    if not args.json:
        _print_show(st, out, args)
    return out


def _grid_values(st, p):
    from .study import _unravel

    return [v[j] for (_, v), j in zip(st.grid, _unravel(p, [len(v) for _, v in st.grid]), strict=True)]


def _verdict(fr, threshold) -> str:
    from .stats import decide_probability

    return decide_probability(fr, threshold) or "undecided"


def _print_show(st, out, args, limit: int = 40) -> None:
    from .stats import fraction

    total = fraction(out["runs_left_funnel"], out["runs_done"] - out["runs_failed"])
    print(f"{st.name}: {out['runs_done']}/{st.total} runs done, {out['runs_failed']} failed (an error), "
          f"left the funnel {total.text()} (95 % interval); store {args.store}")  # fmt: skip
    for k, v in out["grid"].items():
        print(f"  grid   {k} = {v}")
    for k, v in out["random"].items():
        print(f"  random {k} ~ {v}")
    print("  per grid point: runs done, failed, left the funnel k/n = p [95 % interval]")
    for pt in out["grid_points"][:limit]:
        fr = pt["left_funnel"]
        axes = ", ".join(f"{k}={v}" for k, v in pt["axes"].items() if k in out["grid"]) or "the base"
        line = f"  {pt['grid_point']:>4} {axes}: {pt['runs_done']}/{pt['runs']} done, {pt['runs_failed']} failed, "
        line += fraction(fr["k"], fr["n"]).text()
        if "decision" in pt:
            d = pt["decision"]
            more = ""
            if d["verdict"] == "undecided" and d["more_runs_to_decide"]:
                more = f" (about {d['more_runs_to_decide']} more runs would decide it)"
            line += f"; {d['claim']}: {d['verdict']}{more}"
        print(line)
    if len(out["grid_points"]) > limit:
        print(f"  ... {len(out['grid_points']) - limit} more grid points (--json lists every one)")
