"""The commands behind ``scorbot`` (one function per subcommand, each returning the JSON
object it prints with ``--json``). Thin over the toolkit; :mod:`toolkit.cli` parses arguments.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

from .commands_coupling import cmd_coupling  # noqa: F401  (moved; the name is kept for importers)
from .commands_model import (  # noqa: F401  (the model commands live there; names kept for importers)
    COUPLING_RATE,
    MAX_CHECK_STATES,
    cmd_dynamics,
    cmd_model,
    format_report,
    model_summary,
)
from .commands_run import cmd_inspect, cmd_scenario, cmd_simulate, run_summary, scenario_from_args
from .errors import InputError

__all__ = [
    "cmd_coupling",
    "cmd_dynamics",
    "cmd_inspect",
    "cmd_model",
    "cmd_replay",
    "cmd_scenario",
    "cmd_simulate",
    "format_report",
    "model_summary",
    "run_summary",
    "scenario_from_args",
]

MAX_FPS = 240.0  # choice: scorbot replay --fps [1/s] (a fast display's refresh rate)
MAX_REPLAY_FRAMES = 20_000  # choice: frames x runs of one replay (~1.7 kB and ~1.3 ms each: <= ~35 MB, ~30 s)
REPLAY_DEFAULT_PORT = 7000  # choice: the first port scorbot replay --serve tries
REPLAY_DEFAULT_HTML = "replay.html"  # scorbot replay without --html: in the current folder, never replaced


def cmd_replay(args) -> dict:
    from .io import check_writable, write_text
    from .record import load_record

    serving = args.open or args.serve
    if not (math.isfinite(args.fps) and 0 < args.fps <= MAX_FPS):
        raise InputError(f"--fps must be a positive number of at most {MAX_FPS:g}, got {args.fps}")
    if args.port is not None and not serving:
        raise InputError(f"--port {args.port} applies to --serve or --open only (a file is written otherwise); drop it")
    if args.port is None:
        args.port = REPLAY_DEFAULT_PORT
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
            f"limit of {MAX_REPLAY_FRAMES} frames per replay; lower --fps or replay fewer runs"
        )
    from .replay import replay_html, serve  # meshcat, Pinocchio's viewer, trimesh: ~1.5 s, once the records hold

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
