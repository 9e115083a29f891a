"""The commands behind ``scorbot`` (one function per subcommand, each returning the JSON
object it prints with ``--json``). Thin over the toolkit; :mod:`toolkit.cli` parses arguments.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from .commands_coupling import cmd_coupling  # noqa: F401  (moved; the name is kept for importers)
from .commands_model import (  # noqa: F401  (the model commands live there; names kept for importers)
    COUPLING_RATE,
    MAX_CHECK_STATES,
    cmd_dynamics,
    cmd_model,
    format_report,
    model_summary,
)
from .errors import InputError

__all__ = [
    "cmd_coupling",
    "cmd_dynamics",
    "cmd_inspect",
    "cmd_model",
    "cmd_replay",
    "cmd_simulate",
    "format_report",
    "model_summary",
    "run_summary",
]

MAX_FPS = 240.0  # choice: scorbot replay --fps [1/s] (a fast display's refresh rate)
MAX_REPLAY_FRAMES = 20_000  # choice: frames x runs of one replay (~1.7 kB and ~1.3 ms each: <= ~35 MB, ~30 s)
REPLAY_DEFAULT_HTML = "replay.html"  # scorbot replay without --html: in the current folder, never replaced


def run_summary(rec, out) -> dict:
    """The summary object of a run record (``scorbot simulate --json``)."""
    err = np.abs(rec.q - rec.q_des).max(axis=0) if len(rec.t) else np.full(rec.q.shape[1], np.nan)
    return {
        "controller": rec.meta["controller"]["name"],
        "variant": rec.meta["controller"].get("reading") or rec.meta["controller"].get("form"),
        "duration": float(rec.t[-1] - rec.t[0]),
        "steps": rec.steps,
        "wall_time": rec.meta.get("wall_time"),
        "complete": rec.complete,
        "stop_reason": rec.meta.get("stop_reason"),
        "max_abs_error": [float(x) for x in err],
        "out": str(out) if out is not None else None,
        "units": {"duration": "s", "wall_time": "s", "max_abs_error": "rad"},
    }


def scenario_from_args(args):
    """The scenario of ``scorbot scenario|simulate``: --scenario FILE (else the paper's, with
    --controller and --urdf), then the shorthand options, then every --set KEY=VALUE in order."""
    from .scenario import Scenario, paper_scenario

    if args.scenario:
        path = Path(args.scenario)
        try:  # read at most the cap (a pipe such as <(scorbot inspect ...) has no size; /dev/zero never ends)
            with open(path, "rb") as f:
                raw = f.read(MAX_SCENARIO_BYTES + 1)
            text = raw.decode("utf-8") if len(raw) <= MAX_SCENARIO_BYTES else None
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot read scenario {path}: {getattr(exc, 'strerror', None) or exc}") from None
        if text is None:
            raise InputError(f"scenario {path} is larger than {MAX_SCENARIO_BYTES} bytes")
        sc = Scenario.from_json(text)
        if args.controller and args.controller != sc.controller_name.value:
            sc = sc.set("controller.name", args.controller, "choice: user (--controller)")
        if args.urdf:
            sc = sc.set("robot.urdf", args.urdf, "choice: user (--urdf)")
    else:
        sc = paper_scenario(args.controller or "bsmc", urdf=args.urdf)
    from .scenario import _parse_value

    sets = []
    for c in args.set:
        k, sep, v = c.partition("=")
        if not sep:
            raise InputError(f"--set needs KEY=VALUE, got {c!r}")
        sets.append((k.strip(), _parse_value(v.strip())))
    for k, v in sets:  # the law first: the shorthands and the other keys then apply to it
        if k == "controller.name":
            sc = sc.set(k, v)
    shorthands = []
    for opt, key in (
        ("duration", "duration"),
        ("period", "period"),
        ("reading", None),
        ("form", None),
        ("varsigma", "controller.varsigma"),
        ("rbf_grid", "controller.rbf.grid"),
    ):
        v = getattr(args, opt, None)
        if v is not None:
            if key is None:  # --reading / --form: the law's variant, whichever name it has
                vk = sc.law.variant_key
                if vk is None:
                    raise InputError(f"--{opt} does not apply: {sc.controller_name.value} has a single form")
                key = f"controller.{vk}"
            shorthands.append((key, v, f"choice: user (--{opt.replace('_', '-')})"))
    if getattr(args, "no_friction", False):
        shorthands.append(("plant.friction.model", "none", "choice: user (--no-friction)"))
    for key, v, src in shorthands:
        sc = sc.set(key, v, src)
    for k, v in sets:
        if k != "controller.name":
            sc = sc.set(k, v)
    return sc


MAX_SCENARIO_BYTES = 1_000_000  # choice: a scenario is a few kB


def cmd_scenario(args) -> dict:
    from .runner import load_robot
    from .scenario import keys_markdown

    sc = scenario_from_args(args)
    load_robot(sc)  # refuses a missing URDF, a changed file or an unknown link before the scenario is shown
    out = sc.to_dict()
    if args.keys:
        print(keys_markdown(), end="")
    elif not args.json:
        print(f"scenario: {sc.name}")
        for k, info, v in sc.keys():
            from .spec import plain

            val = plain(v)
            first = v[0] if isinstance(v, tuple) and v else v
            src = getattr(first, "source", "")
            print(f"  {k} = {json.dumps(val)} [{info.unit}]  ({src})")
    return out


def cmd_simulate(args) -> dict:
    from .io import check_writable
    from .runner import run

    sc = scenario_from_args(args)
    name = sc.controller_name.value
    if args.out is not None and not args.out.strip():
        raise InputError("--out needs a file name")
    out = Path(args.out) if args.out else Path("results") / "runs" / f"{name}.npz"
    check_writable(out)  # a bad --out is refused before the run, not after it
    rec = run(sc, engine=getattr(args, "engine", "pinocchio"))
    rec.save(out)  # saved also when incomplete: the record says where and why it stopped
    summary = run_summary(rec, out)
    if not args.json:
        state = "complete" if rec.complete else f"INCOMPLETE ({rec.meta['stop_reason']})"
        print(
            f"{sc.name}: {rec.steps} steps, {summary['duration']:.3f} s simulated in "
            f"{summary['wall_time']:.3f} s, {state}"
        )
        print(f"max |q - q_des| = {summary['max_abs_error']} rad; record: {out}")
    return summary


def cmd_inspect(args) -> dict:
    from .record import load_record

    rec = load_record(args.record)
    if getattr(args, "scenario", False):
        from .scenario import Scenario

        if "scenario" not in rec.meta:
            raise InputError(f"{args.record}: the record holds no scenario (made before scenarios, or by hand)")
        sc = Scenario.from_dict(rec.meta["scenario"])
        if not args.json:
            print(sc.to_json())
        return sc.to_dict()
    summary = run_summary(rec, args.record)
    summary["meta"] = rec.meta
    summary["signals"] = {k: list(v.shape) for k, v in rec.signals.items()}
    if not args.json:
        print(
            f"{args.record}: controller {summary['controller']}, {rec.steps} steps, "
            f"{'complete' if rec.complete else 'INCOMPLETE: ' + str(rec.meta.get('stop_reason'))}"
        )
        print(f"max |q - q_des| = {summary['max_abs_error']} rad; signals: {summary['signals']}")
    return summary


def cmd_replay(args) -> dict:
    from .io import check_writable, write_text
    from .record import load_record
    from .replay import replay_html, serve

    serving = args.open or args.serve
    if not (math.isfinite(args.fps) and 0 < args.fps <= MAX_FPS):
        raise InputError(f"--fps must be a positive number of at most {MAX_FPS:g} (the limit MAX_FPS), got {args.fps}")
    if not 0 <= args.port <= 65535:
        raise InputError(f"--port must be from 1 to 65535 (0: any free port), got {args.port}")
    html_path = Path(args.html) if args.html else None
    if html_path is None and not serving:
        html_path = Path(REPLAY_DEFAULT_HTML)
        if os.path.lexists(html_path):
            raise InputError(
                f"{html_path} exists in the current folder and is not replaced by default; "
                f"name the output with --html (a regular file there is replaced)"
            )
    if html_path is not None:
        check_writable(html_path)  # before the records are read and the page is built
    records = {}
    for path in args.records:
        name = Path(path).stem
        while name in records:
            name += "_"
        records[name] = load_record(path)
    longest = max(float(r.t[-1] - r.t[0]) for r in records.values())
    frames = (math.floor(longest * args.fps + 1e-9) + 2) * len(records)
    if frames > MAX_REPLAY_FRAMES:
        raise InputError(
            f"{len(records)} run(s) of up to {longest:.6g} s at {args.fps:g} fps need {frames} frames, more than the "
            f"limit of {MAX_REPLAY_FRAMES} (MAX_REPLAY_FRAMES); lower --fps or replay fewer runs"
        )
    page, info = replay_html(records, fps=args.fps)
    out = {
        "runs": info.runs,
        "duration": info.duration,
        "fps": info.fps,
        "size_bytes": len(page.encode("utf-8")),
        "units": {"duration": "s", "fps": "1/s"},
    }
    if html_path is not None:
        write_text(html_path, page)
        out["html"] = str(html_path)
        if not args.json:
            print(f"wrote {html_path} ({out['size_bytes'] / 1e6:.2f} MB, {info.duration:.3f} s at {info.fps:g} fps)")
    if serving:
        import time
        import webbrowser

        server = serve(page, args.port)
        host, port = server.server_address[:2]
        url = f"http://{host}:{port}/"
        out["url"] = url
        try:  # from here on, Ctrl-C or SIGTERM is the normal way to stop serving (exit 0)
            print(f"serving the replay at {url} (127.0.0.1 only); Ctrl-C stops", file=sys.stderr, flush=True)
            if args.open and not webbrowser.open(url):
                print(f"no web browser found: open {url} yourself", file=sys.stderr, flush=True)
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            pass
        finally:
            server.shutdown()
            server.server_close()
    return out
