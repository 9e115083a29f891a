"""The model commands of ``scorbot``: ``dynamics``, ``model``, ``coupling`` (one function per
subcommand, each returning the JSON object it prints with ``--json``), and their options.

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
    "MAX_CHECK_STATES",
    "add_coupling_parser",
    "add_model_parsers",
    "cmd_coupling",
    "cmd_dynamics",
    "cmd_model",
    "format_report",
    "model_summary",
]

UNITS = {"q": "rad", "dq": "rad/s", "M": "kg m^2", "C": "kg m^2/s", "G": "N m"}
MAX_CHECK_STATES = 1_000_000  # choice: scorbot model --states; 10^6 states take ~30 s and ~0.7 GB (2 joints)
COUPLING_RATE = 1000.0  # Hz: the grid of scorbot coupling (toolkit.coupling's default rate)
BOUND_SAMPLES = 2000  # choice: default seeded samples of the eq. 4-5 bounds of scorbot coupling
MAX_BOUND_SAMPLES = 1_000_000  # choice: cap on --bound-samples
LOCK_HELP = (
    "hold a joint fixed (repeatable): NAME at 0 clipped into its limits, or NAME=VALUE [rad, or m for a "
    "prismatic joint] inside them (Pinocchio's buildReducedModel)"
)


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
            f"--states must be from 1 to {MAX_CHECK_STATES} (the limit MAX_CHECK_STATES), got {args.states}"
        )
    if args.seed < 0:
        raise InputError(f"--seed must be an integer >= 0, got {args.seed}")
    robot = _load(args)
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


def _positive(values, name: str) -> list[float]:
    for x in values:
        if not (math.isfinite(x) and x > 0):
            raise InputError(f"--{name} must be a positive finite number, got {x}")
    return list(values)


def _reference(args, robot) -> tuple[object, object, np.ndarray]:
    """(A [rad], f [Hz], center c [rad] (n,)) of ``coupling``: A, f a float when one value is
    given (every joint), else (n,); every q_d,i = c_i + A_i sin(2 pi f_i t) inside joint i's limits."""
    from .coupling import _per_joint, reference_center

    n, where = robot.n, _where(robot)
    A = _per_joint("--amplitude", args.amplitude, n) if len(args.amplitude) > 1 else None
    f = _per_joint("--frequency", args.frequency, n) if len(args.frequency) > 1 else None
    lo, hi = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
    amp = np.full(n, args.amplitude[0]) if A is None else A
    center = reference_center(lo, hi, amp) if args.center is None else _vector(args.center, "center", n, where)
    ranged = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)  # no range given (continuous, lower = upper): none
    room = np.where(ranged, np.minimum(center - lo, hi - center), np.inf)
    bad = np.flatnonzero(amp > room)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"--amplitude {amp[i]:g} rad takes q_d = {center[i]:g} + A sin(2 pi f t) outside the joint limits of "
            f"{robot.joint_names[i]}, [{lo[i]:g}, {hi[i]:g}] rad (at most {max(room[i], 0):.6g} rad around that "
            "center), as --nominal must stay inside them"
        )
    return (args.amplitude[0] if A is None else A), (args.frequency[0] if f is None else f), center


def cmd_coupling(args) -> dict:
    from .consistency import closed_form_for
    from .coupling import (
        PAPER_AMPLITUDE,
        PAPER_FREQUENCY,
        SWEEP_AMPLITUDES,
        SWEEP_FREQUENCIES,
        check_nominal,
        coupling_on_reference,
        coupling_sweep,
        fu_bound_sampled,
        inertia_bounds_sampled,
        reference_envelope,
    )
    from .decentralized import Split
    from .dynamics import Dynamics

    if args.sweep:
        given = [f"--{n}" for n in ("amplitude", "frequency", "center") if getattr(args, n) is not None]
        if given:
            verb = "does" if len(given) == 1 else "do"
            raise InputError(f"{' and '.join(given)} {verb} not apply to --sweep (its grid is fixed); drop it")
    else:
        args.amplitude = _positive(args.amplitude or [float(PAPER_AMPLITUDE)], "amplitude")
        args.frequency = _positive(args.frequency or [float(PAPER_FREQUENCY)], "frequency")
        nyquist = COUPLING_RATE / 2
        for x in args.frequency:
            if x >= nyquist:
                raise InputError(
                    f"--frequency {x:g} Hz is at or above {nyquist:g} Hz, the Nyquist frequency of the "
                    f"{COUPLING_RATE:g} Hz grid (the peak would be aliased)"
                )
    if args.seed < 0:
        raise InputError(f"--seed must be an integer >= 0, got {args.seed}")
    if not 0 <= args.bound_samples <= MAX_BOUND_SAMPLES:
        raise InputError(f"--bound-samples must be from 0 to {MAX_BOUND_SAMPLES}, got {args.bound_samples}")
    robot = _load(args)
    kind, arm = closed_form_for(robot, required=False)  # closed form: Pinocchio to ~1e-14 (results/coupling/check.json)
    if args.sweep and arm is None:
        raise InputError(f"--sweep runs on the planar 2R closed form; {_where(robot)} is {kind.split(': ', 1)[-1]}")
    source = arm if arm is not None else Dynamics(robot)
    if args.sweep:
        split = Split(args.split, check_nominal(robot, args.nominal or [0.0] * robot.n), args.coriolis)
        sw = coupling_sweep(arm, split, SWEEP_AMPLITUDES, SWEEP_FREQUENCIES, lower=robot.lower, upper=robot.upper)
        out = sw.as_dict()
        out["joints"] = list(robot.joint_names)
        if not args.json:
            for i, name in enumerate(robot.joint_names):
                r = sw.ratio[..., i]
                print(
                    f"{name}: peak|R|/peak|tau| from {r.min():.2e} to {r.max():.2e} over A in "
                    f"[{sw.amplitudes[0]:g}, {sw.amplitudes[-1]:g}] rad, f in [{sw.frequencies[0]:g}, "
                    f"{sw.frequencies[-1]:g}] Hz"
                )
        return out
    amplitude, frequency, center = _reference(args, robot)
    nominal = center if args.nominal is None else args.nominal
    split = Split(args.split, check_nominal(robot, nominal), args.coriolis)
    rep = coupling_on_reference(source, split, amplitude, frequency, center=center)
    out = rep.as_dict(robot.joint_names)
    out["dynamics"] = "closed form (" + kind + ")" if arm is not None else "Pinocchio"
    out["locked"] = {k: v for k, v in robot.locked}
    if args.bound_samples:
        env = reference_envelope(amplitude, frequency, center, robot.lower, robot.upper)
        out["bounds"] = {
            "eq4": inertia_bounds_sampled(source, split, robot.lower, robot.upper, args.bound_samples, args.seed),
            "eq5": fu_bound_sampled(source, split, env, args.bound_samples, args.seed),
        }
    if not args.json:
        _print_coupling(out, split)
    return out


def _print_coupling(out: dict, split) -> None:
    ref = out["reference"]
    print(
        f"q_d = c + A sin(2 pi f t) per joint, A = {ref['amplitude']} rad, f = {ref['frequency']} Hz, "
        f"c = {ref['center']} rad; {ref['duration']:g} s at {ref['rate']:g} Hz; split {split.kind}, "
        f"nominal {list(split.nominal)} rad, {split.coriolis} C; dynamics: {out['dynamics']}"
    )
    b = out.get("bounds")
    head = f"{'joint':<22}{'peak tau':>10}{'peak R':>10}{'R/tau':>8}{'rms tau':>10}{'rms R':>10}{'R/tau':>8}"
    if b:
        head += f"{'lambda_l':>10}{'lambda_h':>10}{'rho_u':>10}"
    print(head + "   [N m; lambda kg m^2; rho_u rad/s^2]")
    for i, j in enumerate(out["joints"]):
        line = (
            f"{j['name']:<22}{j['peak']['tau']:>10.4g}{j['peak']['R']:>10.4g}{j['peak_ratio_R_tau']:>8.3f}"
            f"{j['rms']['tau']:>10.4g}{j['rms']['R']:>10.4g}{j['rms_ratio_R_tau']:>8.3f}"
        )
        if b:
            m = b["eq4"]["M_ii_over_joint_range"]
            line += f"{m['lambda_l'][i]:>10.4g}{m['lambda_h'][i]:>10.4g}{b['eq5']['rho_u'][i]:>10.4g}"
        print(line)


def add_coupling_parser(sub) -> None:
    """The ``coupling`` subcommand on ``sub`` (argparse subparsers)."""
    c = sub.add_parser("coupling", help="the coupling term R_i of the decentralized split (eqs. 2-5)")
    c.add_argument(
        "--amplitude",
        nargs="+",
        type=float,
        metavar="A",
        help="A of q_d = c + A sin(2 pi f t) [rad], one value (every joint) or one per joint, > 0 and keeping q_d "
        "inside the joint limits (default 0.1, paper)",
    )
    c.add_argument(
        "--frequency",
        nargs="+",
        type=float,
        metavar="F",
        help="f [Hz], one value or one per joint, > 0 and below 500 Hz, the Nyquist frequency of the 1 kHz grid "
        "(default 2.5132/(2 pi) = 0.4, paper)",
    )
    c.add_argument(
        "--center",
        nargs="+",
        type=float,
        metavar="C",
        help="c [rad], one per joint (default: 0 where 0 +- A is inside the joint's limits, else the middle of its "
        "range)",
    )
    c.add_argument(
        "--nominal",
        nargs="+",
        type=float,
        metavar="Q",
        help="nominal configuration of the frozen split [rad], one per joint, inside the joint limits "
        "(default: the center c; 0 0 for the Scorbot)",
    )
    c.add_argument(
        "--coriolis",
        choices=["christoffel", "printed"],
        default="christoffel",
        help="C matrix (default christoffel; printed: eq. 40's pattern, 2 joints only)",
    )
    c.add_argument("--split", choices=["frozen", "constant"], default="frozen", help="local parts (default frozen)")
    c.add_argument("--urdf", help="URDF of a serial chain of 1 to 12 revolute joints (default: the bundled Scorbot)")
    c.add_argument("--lock", action="append", metavar="JOINT[=VALUE]", help=LOCK_HELP)
    c.add_argument(
        "--bound-samples",
        type=int,
        default=BOUND_SAMPLES,
        help=f"seeded samples of the eq. 4-5 bounds, 0 to {MAX_BOUND_SAMPLES} (0: none; default {BOUND_SAMPLES})",
    )
    c.add_argument("--seed", type=int, default=0, help="seed of the bounds' samples (default 0)")
    c.add_argument(
        "--sweep",
        action="store_true",
        help="the 20 x 20 sweep of A in [0.01, 1] rad, f in [0.05, 2] Hz for a planar 2R arm (not with --amplitude, "
        "--frequency or --center)",
    )
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=cmd_coupling)
