"""The model commands of ``scorbot``: ``dynamics``, ``model`` and (in
:mod:`toolkit.commands_coupling`) ``coupling``: one function per subcommand, each returning the
JSON object it prints with ``--json``, and their options.

They serve any serial chain of 1 to 12 revolute joints (``--lock`` holds joints fixed, see
:mod:`toolkit.chain`); the 2-DoF Scorbot is the default and its closed form (eq. 40) is shown
beside Pinocchio's numbers. Thin over the toolkit.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError

__all__ = [
    "COUPLING_RATE",
    "LOCK_HELP",
    "MAX_CHECK_STATES",
    "add_model_parsers",
    "cmd_dynamics",
    "cmd_model",
    "format_report",
    "model_summary",
]

UNITS = {"q": "rad", "dq": "rad/s", "M": "kg m^2", "C": "kg m^2/s", "G": "N m"}
MAX_CHECK_STATES = 1_000_000  # choice: scorbot model --states; 10^6 states take ~30 s and ~0.7 GB (2 joints)
COUPLING_RATE = 1000.0  # Hz: the grid of scorbot coupling (toolkit.coupling's default rate)
LOCK_HELP = (
    "hold a joint fixed (repeatable): NAME at 0 clipped into its limits, or NAME=VALUE [rad, or m for a "
    "prismatic joint] inside them (Pinocchio's buildReducedModel)"
)


def max_check_states(n: int) -> int:
    """The most states ``model`` checks on n joints: the memory of MAX_CHECK_STATES states of 2
    (the arrays are (states, n, n))."""
    return MAX_CHECK_STATES * 4 // (n * n)


def _vector(values, name: str, n: int, where: str) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.shape != (n,):
        raise InputError(
            f"--{name} needs {n} number{'s' if n != 1 else ''} (one per joint of {where}), got {len(values)}"
        )
    if not np.all(np.isfinite(a)):
        raise InputError(f"--{name} must be finite, got {list(values)}")
    return a


def _load(args):
    """The model of ``--urdf`` with ``--lock`` (and ``--tip`` where the command has it): one
    serial chain of 1 to 12 revolute joints, checked before any number or mass in the file."""
    from .model import load_model, require_serial_chain

    robot = load_model(
        args.urdf, geometry=False, tip=getattr(args, "tip", None), lock=getattr(args, "lock", None), chain=True
    )
    require_serial_chain(robot)
    return robot


def _where(robot) -> str:
    return robot.urdf_path.name if robot.urdf_path else "the model"


@np.errstate(over="ignore", invalid="ignore", divide="ignore")  # an overflow is refused below, not warned about
def cmd_dynamics(args) -> dict:
    from .consistency import closed_form_at
    from .dynamics import Dynamics

    for name in ("q", "dq"):  # finiteness first: said before the file is read
        if not all(math.isfinite(x) for x in getattr(args, name)):
            raise InputError(f"--{name} must be finite, got {list(getattr(args, name))}")
    robot = _load(args)
    q, dq = _vector(args.q, "q", robot.n, _where(robot)), _vector(args.dq, "dq", robot.n, _where(robot))
    cf = closed_form_at(robot, q, dq)  # kind "not applicable" (with a reason) for a non-planar arm or n != 2
    dyn = Dynamics(robot)
    M, C, G = dyn.mass_matrix(q), dyn.coriolis(q, dq), dyn.gravity(q)
    out = {
        "urdf": str(robot.urdf_path),
        "joints": list(robot.joint_names),
        "locked": {n: v for n, v in robot.locked},
        "q": q.tolist(),
        "dq": dq.tolist(),
        "M": M.tolist(),
        "C": C.tolist(),
        "G": G.tolist(),
        "closed_form": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in cf.items()},
        "difference": None
        if "M" not in cf
        else {
            "M": (M - cf["M"]).tolist(),
            "C": (C - cf["C"]).tolist(),
            "C_christoffel": (C - cf["C_christoffel"]).tolist(),
            "G": (G - cf["G"]).tolist(),
        },
        "units": dict(UNITS),
    }
    _refuse_non_finite(out, "M, C, G", f"q = {q.tolist()} rad, dq = {dq.tolist()} rad/s")
    if not args.json:
        _print_dynamics(out)
    return out


def _refuse_non_finite(out: dict, what: str, where: str) -> None:
    """InputError unless every number in ``out`` is finite (JSON cannot hold NaN; a NaN is no answer)."""

    def numbers(x):
        if isinstance(x, dict):
            for v in x.values():
                yield from numbers(v)
        elif isinstance(x, (list, tuple)):
            for v in x:
                yield from numbers(v)
        elif isinstance(x, float):
            yield x

    if not all(math.isfinite(x) for x in numbers(out)):
        raise InputError(f"{what} at {where} are not finite (overflow); refused")


def _fmt_mat(a) -> str:
    a = np.atleast_2d(a)
    return "\n".join("    [" + ", ".join(f"{x: .9g}" for x in row) + "]" for row in a)


def _print_dynamics(out: dict) -> None:
    print(f"URDF: {out['urdf']}")
    if out["locked"]:
        print("locked: " + ", ".join(f"{k} = {v:g}" for k, v in out["locked"].items()))
    print(f"joints: {', '.join(out['joints'])}")
    print(f"q = {out['q']} rad, dq = {out['dq']} rad/s")
    cf = out["closed_form"]
    if out["difference"] is None:
        for key, unit in (("M", "kg m^2"), ("C", "kg m^2/s"), ("G", "N m")):
            print(f"{key} (Pinocchio) [{unit}]:\n{_fmt_mat(out[key])}")
        print(f"closed form: not applicable ({cf['reason']})")
        return
    for key, unit in (("M", "kg m^2"), ("C", "kg m^2/s"), ("G", "N m")):
        print(f"{key} (Pinocchio) [{unit}]:\n{_fmt_mat(out[key])}")
        print(f"{key} (closed form, {cf['kind']}) [{unit}]:\n{_fmt_mat(cf[key])}")
        print(f"{key} difference [{unit}]:\n{_fmt_mat(out['difference'][key])}")
    print(f"C difference from the Christoffel closed form [kg m^2/s]:\n{_fmt_mat(out['difference']['C_christoffel'])}")


def _finite_or_none(x):
    return float(x) if math.isfinite(x) else None


def model_summary(robot) -> dict:
    """Links, joints, masses and limits of a loaded model (SI units), and the locked joints."""
    import pinocchio as pin

    m = robot.model
    joints = []
    for j in range(1, m.njoints):
        joints.append(
            {
                "name": m.names[j],
                "type": m.joints[j].shortname(),
                "parent": m.names[m.parents[j]],
                "continuous": m.names[j] in robot.continuous,  # limits None: unbounded
                "lower": _finite_or_none(m.lowerPositionLimit[m.joints[j].idx_q]),
                "upper": _finite_or_none(m.upperPositionLimit[m.joints[j].idx_q]),
                "velocity_limit": _finite_or_none(m.velocityLimit[m.joints[j].idx_v]),
                "effort_limit": _finite_or_none(m.effortLimit[m.joints[j].idx_v]),
                "mass": float(m.inertias[j].mass),
                "com": [float(x) for x in m.inertias[j].lever],
            }
        )
    links = [f.name for f in m.frames if f.type == pin.FrameType.BODY]
    return {
        "urdf": str(robot.urdf_path),
        "sha256": robot.urdf_sha256,
        "n_joints": m.nv,
        "links": links,
        "tip_frame": robot.tip_frame,
        "joints": joints,
        "locked": [{"name": n, "position": v} for n, v in robot.locked],
        "total_mass": float(sum(m.inertias[j].mass for j in range(m.njoints))),
        "gravity": [float(x) for x in m.gravity.linear],
        "units": {
            "mass": "kg",
            "total_mass": "kg",
            "com": "m",
            "lower": "rad",
            "upper": "rad",
            "velocity_limit": "rad/s",
            "effort_limit": "N m",
            "gravity": "m/s^2",
            "position": "rad (m for a prismatic joint)",
        },
    }


def cmd_model(args) -> dict:
    from .consistency import consistency_check

    if not 1 <= args.states <= MAX_CHECK_STATES:
        raise InputError(
            f"--states must be from 1 to {MAX_CHECK_STATES} (the limit on random states: 10^6 take ~30 s "
            f"and ~0.7 GB), got {args.states}"
        )
    if args.seed < 0:
        raise InputError(f"--seed must be an integer >= 0, got {args.seed}")
    robot = _load(args)
    cap = max_check_states(robot.n)
    if args.states > cap:
        raise InputError(
            f"--states must be at most {cap} for a chain of {robot.n} joints (MAX_CHECK_STATES x 4 / n^2: the "
            f"memory of {MAX_CHECK_STATES} states of 2 joints), got {args.states}"
        )
    out = model_summary(robot)
    report = consistency_check(robot, n=args.states, seed=args.seed)
    out["consistency"] = report.as_dict()
    if not args.json:
        print(f"URDF: {out['urdf']} (sha256 {out['sha256'][:12]}…)")
        print(f"links: {', '.join(out['links'])}; tip frame: {out['tip_frame']}")
        for lk in out["locked"]:
            print(f"locked joint {lk['name']} at {lk['position']:g}")
        for jt in out["joints"]:
            print(
                f"joint {jt['name']:<10} {jt['type']:<22} parent {jt['parent']:<10} "
                + (
                    f"limits [{jt['lower']:+.4f}, {jt['upper']:+.4f}] rad"
                    if jt["lower"] is not None and jt["upper"] is not None
                    else "continuous (no limits)"
                )
                + f", body mass {jt['mass']:.4g} kg"
            )
        print(format_report(report))
    return out


def format_report(report) -> str:
    lines = [
        f"consistency over {report.n_states} states (seed {report.seed}), closed form: {report.closed_form}",
        f"{'quantity':<28}{'reference':<38}{'max abs':>12}{'max rel':>12}  unit",
    ]
    for r in report.rows:
        flag = "" if r.expect == "equal" else "  (expected to differ)"
        lines.append(f"{r.quantity:<28}{r.reference:<38}{r.max_abs:>12.3e}{r.max_rel:>12.3e}  {r.unit}{flag}")
    sk = report.skew
    lines.append(
        f"skew residual max|N+N^T|, N = dM/dt - 2C: Pinocchio C {sk['pinocchio']:.3e} kg m^2/s"
        + (f", printed C {sk['printed']:.3e} kg m^2/s" if sk["printed"] is not None else "")
    )
    if report.spd:
        lines.append(
            f"M: smallest eigenvalue {report.spd['min_eigenvalue']:.6g} kg m^2 (> 0: positive definite), "
            f"max |M - M^T| {report.spd['max_asymmetry']:.3e} kg m^2"
        )
    return "\n".join(lines)


def add_model_parsers(sub) -> None:
    """The ``dynamics`` and ``model`` subcommands on ``sub`` (argparse subparsers)."""
    d = sub.add_parser("dynamics", help="M, C, G from Pinocchio (and the closed form for a planar 2R) at one state")
    d.add_argument("--q", nargs="+", type=float, required=True, metavar="Q", help="joint angles [rad], one per joint")
    d.add_argument("--dq", nargs="+", type=float, required=True, metavar="V", help="joint rates [rad/s], one per joint")
    d.add_argument("--urdf", help="URDF of a serial chain of 1 to 12 revolute joints (default: the bundled Scorbot)")
    d.add_argument("--lock", action="append", metavar="JOINT[=VALUE]", help=LOCK_HELP)
    d.add_argument("--json", action="store_true", help="print one JSON object")
    d.set_defaults(func=cmd_dynamics)

    m = sub.add_parser("model", help="links, joints, masses, limits and the consistency table")
    m.add_argument("--urdf", help="URDF of a serial chain of 1 to 12 revolute joints (default: the bundled Scorbot)")
    m.add_argument("--lock", action="append", metavar="JOINT[=VALUE]", help=LOCK_HELP)
    m.add_argument(
        "--states",
        type=int,
        default=10_000,
        help=f"random states of the check, 1 to {MAX_CHECK_STATES} (default 10000; 10^6 take ~30 s and 0.7 GB)",
    )
    m.add_argument("--seed", type=int, default=0, help="seed of the random states, an integer >= 0 (default 0)")
    m.add_argument("--tip", metavar="FRAME", help="tip frame (default: the deepest body frame of the last joint)")
    m.add_argument("--json", action="store_true", help="print one JSON object")
    m.set_defaults(func=cmd_model)
