"""The ``scorbot`` command: thin over the toolkit.

Every :class:`~toolkit.errors.ToolkitError`, every usage error and every OS error becomes one
line on stderr, never a traceback. Exit statuses (also in README.md, "Bad input"):

    0    success
    2    bad input or a refused operation (one line on stderr: what and why); also ``scorbot``
         alone (usage and the subcommands on stderr)
    3    EXIT_INCOMPLETE: a run stopped before its end (non-finite value, |xi| reaching 1,
         Ctrl-C or SIGTERM during the run); its record was saved, marked incomplete
    130  EXIT_INTERRUPTED: Ctrl-C (SIGINT) before any record was written, or during a save (the
         file being saved is written completely first); 143 for SIGTERM
    141  EXIT_BROKEN_PIPE: stdout was closed early (``scorbot ... | head``), as a SIGPIPE'd tool
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import sys

from . import __version__
from .commands import (
    cmd_inspect,
    cmd_replay,
    cmd_scenario,
    cmd_simulate,
)
from .commands_coupling import add_coupling_parser
from .commands_model import add_model_parsers
from .errors import ToolkitError

__all__ = ["main", "EXIT_OK", "EXIT_BAD_INPUT", "EXIT_INCOMPLETE", "EXIT_INTERRUPTED", "EXIT_BROKEN_PIPE"]

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_INCOMPLETE = 3
EXIT_INTERRUPTED = 128 + signal.SIGINT  # 130; 128 + SIGTERM = 143 after SIGTERM
EXIT_BROKEN_PIPE = 128 + signal.SIGPIPE  # 141

# argparse takes only '-1' and '-1.5' for negative numbers; '-1e3', '-inf' and '-nan' would be
# read as options. Numbers in every spelling float() accepts are values; anything else that
# starts with '-' (a file name '-7.npz' included) stays an option, as argparse intends
# (write '--out=-7.npz' or './-7.npz'). No argument is ever rewritten.
_NEGATIVE_NUMBER = re.compile(
    r"^-(?:(?:\d[\d_]*\.?[\d_]*|\.\d[\d_]*)(?:[eE][-+]?\d+)?|inf|infinity|nan)$", re.IGNORECASE
)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER  # argparse's own hook (see _NEGATIVE_NUMBER)

    def error(self, message):  # one line, exit 2 (argparse prints usage + message otherwise)
        for action in self._actions:  # a missing subcommand: name them, not the internal dest
            named = {action.dest, action.metavar} - {None}
            if isinstance(action, argparse._SubParsersAction) and any(message.endswith(f": {n}") for n in named):
                names = ", ".join(action.choices)
                message = f"a subcommand is required: one of {names} ({self.prog} SUBCOMMAND --help for each)"
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    from .commands import MAX_FPS, MAX_REPLAY_FRAMES, REPLAY_DEFAULT_HTML

    p = _Parser(
        prog="scorbot",
        description="Model-based analysis of the two-link Scorbot (Han et al. 2013); the equations and every "
        "reading of the paper: toolkit/PAPER.md. Exit status: 0 ok, 2 bad input, 3 run incomplete (record "
        "saved), 130/143 interrupted (SIGINT/SIGTERM), 141 output pipe closed.",
    )
    p.add_argument("--version", action="version", version=f"scorbot {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=_Parser)

    add_model_parsers(sub)  # dynamics, model (toolkit.commands_model)

    from .controllers import LAWS

    def scenario_options(a, what):
        a.add_argument("--controller", choices=sorted(LAWS), help="the law (default bsmc, the paper's)")
        a.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="change one scenario key (repeatable), e.g. controller.varsigma=3, initial.q=[0.1,-0.1], "
            "plant.friction.sigma2=[5,5], robot.link_mass.forearm=4.0; a value may carry its unit ('3 1/s'); "
            "keys: scorbot scenario --keys, README 'Scenario keys'",
        )
        a.add_argument("--scenario", metavar="FILE.json", help=f"start from a scenario file ({what})")
        a.add_argument(
            "--urdf",
            help="URDF of a serial arm of 1-12 revolute joints after --lock (shorthand for robot.urdf; default: "
            "the bundled Scorbot)",
        )
        a.add_argument(
            "--lock",
            action="append",
            metavar="JOINT[=VALUE]",
            help="hold a joint fixed (repeatable; shorthand for robot.lock.JOINT): at 0 clipped into its limits, "
            "or at VALUE [rad, or m for a prismatic joint]",
        )

    sc = sub.add_parser("scenario", help="print a scenario (the paper's, changed by --set), or list its keys")
    scenario_options(sc, "e.g. scorbot inspect RUN --scenario --json > FILE.json")
    sc.add_argument("--keys", action="store_true", help="list every key with its unit and default (markdown)")
    sc.add_argument("--json", action="store_true", help="print the scenario as JSON (what --scenario reads)")
    sc.set_defaults(func=cmd_scenario)

    s = sub.add_parser(
        "simulate",
        help="a sampled-data run of a scenario (default: the paper's, Section 4, with BSMC); writes a run record",
    )
    scenario_options(s, "a rerun of a recorded run: scorbot inspect RUN --scenario --json")
    s.add_argument("--duration", type=float, help="simulated time [s] (shorthand for duration; paper: 10)")
    s.add_argument("--period", type=float, help="control sample period [s] (shorthand for period; paper: 1e-3)")
    s.add_argument(
        "--reading",
        help="the law's reading or form: BSMC printed | consistent (eqs. 27-28, toolkit/PAPER.md §7), SMC and "
        "FTSMC consistent | printed (§8); shorthand for controller.reading / controller.form",
    )
    s.add_argument(
        "--form",
        help="the law's form, the same as --reading (SMC and FTSMC name it form: consistent | printed, "
        "toolkit/PAPER.md §8); shorthand for controller.form",
    )
    s.add_argument("--varsigma", type=float, help="boundary layer of the sigma^ term (controller.varsigma)")
    s.add_argument("--rbf-grid", type=int, help="RBF lattice points per input axis (controller.rbf.grid; default 5)")
    s.add_argument("--no-friction", action="store_true", help="plant without friction (plant.friction.model=none)")
    s.add_argument(
        "--engine",
        choices=["pinocchio", "kernels"],
        default="pinocchio",
        help="the rigid-body solve of the one compiled loop: pinocchio, Pinocchio's ABA (the reference path; "
        "default); kernels, the planar closed form (same numbers to 1e-12 rad, FTSMC to 1e-5; ~20x faster)",
    )
    s.add_argument("--out", help="run record (.npz); default results/runs/<controller>.npz")
    s.add_argument("--json", action="store_true", help="print a summary object")
    s.set_defaults(func=cmd_simulate)

    add_coupling_parser(sub)  # toolkit.commands_coupling

    r = sub.add_parser("replay", help="3-D replay of run records in the browser (Meshcat)")
    r.add_argument("records", nargs="+", help="run records (.npz) of the same model")
    r.add_argument(
        "--html",
        help=f"write a self-contained offline HTML file here (replaced if it is a regular file); default "
        f"{REPLAY_DEFAULT_HTML} in the current folder, which is never replaced (nor written with --open/--serve)",
    )
    r.add_argument(
        "--open", action="store_true", help="serve the replay on 127.0.0.1 and open it in the web browser; Ctrl-C stops"
    )
    r.add_argument("--serve", action="store_true", help="serve the replay on 127.0.0.1 and print its URL; Ctrl-C stops")
    r.add_argument(
        "--port",
        type=int,
        default=None,
        help="first port tried by --open/--serve, 1-65535, or 0 for any (default 7000); only with --open/--serve",
    )
    r.add_argument(
        "--fps",
        type=float,
        default=30.0,
        help=f"animation frames per second, > 0 and at most {MAX_FPS:g} (default 30); frames x runs at most "
        f"{MAX_REPLAY_FRAMES}",
    )
    r.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object: runs, duration [s], fps, size_bytes, html (the file written) or url (served)",
    )
    r.set_defaults(func=cmd_replay)

    i = sub.add_parser("inspect", help="check and summarise a run record")
    i.add_argument("record", help="run record (.npz)")
    i.add_argument(
        "--scenario", action="store_true", help="print the run's scenario (with --json: what --scenario reads)"
    )
    i.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object: the summary (max |e|, RMS e, max |xi|, the funnel verdict), the meta and the "
        "signals' shapes; with --scenario, the scenario file simulate --scenario reads",
    )
    i.set_defaults(func=cmd_inspect)

    from .commands_study import add_study_parser

    add_study_parser(sub, _Parser)
    from .commands_claims import add_claims_parser

    add_claims_parser(sub, _Parser)
    return p


def _one_line(x) -> str:
    return " ".join(str(x).split())


def main(argv=None) -> int:
    """Run ``scorbot`` with ``argv`` (default: the command line); returns the exit status
    (module docstring: 0, 2, EXIT_INCOMPLETE, EXIT_INTERRUPTED, EXIT_BROKEN_PIPE)."""
    caught = {"signal": signal.SIGINT}

    def on_sigterm(signum, frame):  # SIGTERM (timeout, kill, job schedulers) stops a run like Ctrl-C
        caught["signal"] = signal.SIGTERM
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, on_sigterm)
    except ValueError:  # not the main thread (main() called from a thread): leave signals alone
        return _main(argv, caught)
    try:
        return _main(argv, caught)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _main(argv, caught: dict) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    import warnings

    # numpy's overflow/invalid notices are not the user's one line: every result is checked for
    # finiteness by the toolkit itself (a run stops with the reason, a number is refused)
    warnings.simplefilter("ignore", RuntimeWarning)
    for name in ("stdout", "stderr"):  # started with fd 1 or 2 closed (scorbot ... >&-): write nowhere
        if getattr(sys, name) is None:
            setattr(sys, name, open(os.devnull, "w"))  # noqa: SIM115 (lives as long as the process)
    command = "scorbot"
    try:
        parser = build_parser()
        if not argv:
            parser.print_help(sys.stderr)
            return EXIT_BAD_INPUT
        args = parser.parse_args(argv)
        command = f"scorbot {args.command}"
        out = args.func(args)
        if getattr(args, "json", False):
            try:
                text = json.dumps(out, indent=2, allow_nan=False, default=_json_default)
            except ValueError as exc:  # a non-finite number: never print invalid JSON
                raise ToolkitError(f"the result holds a non-finite number ({exc}); refused") from None
            print(text)
        sys.stdout.flush()  # a closed pipe is reported here, not at exit
    except ToolkitError as exc:
        sys.stderr.write(f"{command}: error: {_one_line(exc)}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        name = "SIGTERM" if caught["signal"] == signal.SIGTERM else "Ctrl-C"
        sys.stderr.write(f"{command}: interrupted ({name})\n")
        return 128 + caught["signal"]
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)  # Python flushes stdout at exit: let it go nowhere
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except MemoryError:
        sys.stderr.write(f"{command}: error: out of memory\n")
        return EXIT_BAD_INPUT
    except OSError as exc:  # an OS error not turned into a ToolkitError by the command
        where = f"{exc.filename}: " if exc.filename else ""
        sys.stderr.write(f"{command}: error: {where}{_one_line(exc.strerror or exc)}\n")
        return EXIT_BAD_INPUT
    if isinstance(out, dict) and out.get("complete") is False and args.command != "inspect":
        return EXIT_INCOMPLETE  # a run stopped early; its record was saved (inspect only reports one)
    return EXIT_OK


def _json_default(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    raise TypeError(type(x))


if __name__ == "__main__":
    sys.exit(main())
