"""The ``scorbot`` command: thin over the toolkit.

Every :class:`~toolkit.errors.ToolkitError` and every usage error becomes one line on stderr
and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from .commands import cmd_coupling, cmd_dynamics, cmd_inspect, cmd_model, cmd_replay, cmd_simulate
from .errors import ToolkitError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage + message otherwise)
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="scorbot", description="Model-based analysis of the two-link Scorbot (Han et al. 2013).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    d = sub.add_parser("dynamics", help="M, C, G from Pinocchio and from the closed form at one state")
    d.add_argument("--q", nargs=2, type=float, required=True, metavar=("Q1", "Q2"), help="joint angles [rad]")
    d.add_argument("--dq", nargs=2, type=float, required=True, metavar=("V1", "V2"), help="joint rates [rad/s]")
    d.add_argument("--urdf", help="URDF of a planar 2R arm (default: the bundled Scorbot)")
    d.add_argument("--json", action="store_true", help="print one JSON object")
    d.set_defaults(func=cmd_dynamics)

    m = sub.add_parser("model", help="links, joints, masses, limits and the consistency table")
    m.add_argument("--urdf", help="URDF (default: the bundled Scorbot)")
    m.add_argument("--states", type=int, default=10_000, help="random states of the check (default 10000)")
    m.add_argument("--seed", type=int, default=0)
    m.add_argument("--json", action="store_true", help="print one JSON object")
    m.set_defaults(func=cmd_model)

    from .controllers import CONTROLLERS

    s = sub.add_parser("simulate", help="a sampled-data run of a controller on the Scorbot with LuGre friction")
    s.add_argument("--controller", required=True, choices=sorted(CONTROLLERS))
    s.add_argument("--duration", type=float, default=10.0, help="simulated time [s] (default 10, paper)")
    s.add_argument("--period", type=float, default=1e-3, help="control sample period [s] (default 1e-3, paper)")
    s.add_argument(
        "--reading",
        choices=["printed", "consistent"],
        default="printed",
        help="BSMC: eqs. 27-28 as printed or Lyapunov-consistent (PAPER.md §7)",
    )
    s.add_argument("--varsigma", type=float, help="BSMC [1/s] / SMC [rad/s] boundary layer of the sigma^ term")
    s.add_argument("--rbf-grid", type=int, help="RBF lattice points per input axis (default 5: 25 units)")
    s.add_argument("--no-friction", action="store_true", help="plant without LuGre friction")
    s.add_argument("--urdf", help="URDF of a 2-DoF arm (default: the bundled Scorbot)")
    s.add_argument("--out", help="run record (.npz); default results/runs/<controller>.npz")
    s.add_argument("--json", action="store_true", help="print a summary object")
    s.set_defaults(func=cmd_simulate)

    c = sub.add_parser("coupling", help="the coupling term R_i of the decentralized split (eq. 3)")
    c.add_argument("--amplitude", type=float, default=0.1, help="A of q_d = A sin(2 pi f t) [rad] (default 0.1, paper)")
    c.add_argument(
        "--frequency", type=float, default=2.5132 / (2 * math.pi), help="f [Hz] (default 2.5132/(2 pi) = 0.4, paper)"
    )
    c.add_argument(
        "--nominal",
        nargs=2,
        type=float,
        default=[0.0, 0.0],
        metavar=("Q1", "Q2"),
        help="nominal configuration of the frozen split [rad] (default 0 0)",
    )
    c.add_argument("--coriolis", choices=["christoffel", "printed"], default="christoffel")
    c.add_argument("--split", choices=["frozen", "constant"], default="frozen")
    c.add_argument("--sweep", action="store_true", help="the 20 x 20 sweep of A in [0.01, 1] rad, f in [0.05, 2] Hz")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=cmd_coupling)

    r = sub.add_parser("replay", help="3-D replay of run records in the browser (Meshcat)")
    r.add_argument("records", nargs="+", help="run records (.npz) of the same model")
    r.add_argument("--html", help="write a self-contained offline HTML file (default results/replay/replay.html)")
    r.add_argument("--open", action="store_true", help="serve the replay on 127.0.0.1 and print its URL")
    r.add_argument("--port", type=int, default=7000, help="first port tried by --open (default 7000)")
    r.add_argument("--fps", type=float, default=30.0, help="animation frames per second (default 30)")
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=cmd_replay)

    i = sub.add_parser("inspect", help="check and summarise a run record")
    i.add_argument("record", help="run record (.npz)")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=cmd_inspect)
    return p


def _protect_numbers(argv: list[str]) -> list[str]:
    """argparse takes '-inf', '-nan' or '-1e3' for options; a leading space keeps them values
    (float() ignores it), so that non-finite input reaches our own finite-ness check."""
    out = []
    for a in argv:
        try:
            float(a)
            out.append(" " + a if a.startswith("-") else a)
        except ValueError:
            out.append(a)
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(_protect_numbers(argv))
    try:
        out = args.func(args)
    except ToolkitError as exc:
        sys.stderr.write(f"scorbot {args.command}: error: {exc}\n")
        return 2
    if getattr(args, "json", False):
        print(json.dumps(out, indent=2, allow_nan=False, default=_json_default))
    return 0


def _json_default(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    raise TypeError(type(x))


if __name__ == "__main__":
    sys.exit(main())
