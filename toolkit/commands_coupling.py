"""The ``coupling`` command of ``scorbot``: peak and RMS of the coupling term R_i against tau_i
per joint along a per-joint sine reference, and the bounds of eqs. 4-5, for any serial chain of
1 to 12 revolute joints (the model commands' loading, :mod:`toolkit.commands_model`).
"""

from __future__ import annotations

import math

import numpy as np

from .commands_model import COUPLING_RATE, LOCK_HELP, _load, _vector, _where
from .errors import InputError

__all__ = ["BOUND_SAMPLES", "add_coupling_parser", "cmd_coupling"]

BOUND_SAMPLES = 2000  # choice: default seeded samples of the eq. 4-5 bounds of scorbot coupling
MAX_BOUND_SAMPLES = 1_000_000  # choice: cap on --bound-samples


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
    cap = MAX_BOUND_SAMPLES * 4 // robot.n**2  # the memory of MAX_BOUND_SAMPLES samples of 2 joints
    if args.bound_samples > cap:
        raise InputError(
            f"--bound-samples must be at most {cap} for a chain of {robot.n} joints (MAX_BOUND_SAMPLES x 4 / n^2), "
            f"got {args.bound_samples}"
        )
    kind, arm = closed_form_for(robot, required=False)  # closed form: Pinocchio to ~1e-14 (results/coupling/check.json)
    if args.sweep and arm is None:
        raise InputError(f"--sweep runs on the planar 2R closed form; {_where(robot)} is {kind.split(': ', 1)[-1]}")
    source = arm if arm is not None else Dynamics(robot)
    if args.sweep:
        split = Split(args.split, check_nominal(robot, args.nominal or [0.0] * robot.n), args.coriolis)
        lo, hi = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
        ranged = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)  # no range given (continuous): no limit
        a_max = float(np.min(np.minimum(-lo, hi)[ranged])) if ranged.any() else math.inf
        limits = "; ".join(
            f"{n} [{lo[i]:+.4g}, {hi[i]:+.4g}] rad" if ranged[i] else f"{n} unlimited"
            for i, n in enumerate(robot.joint_names)
        )
        amps = SWEEP_AMPLITUDES[SWEEP_AMPLITUDES <= a_max]  # those keeping q_d = A sin(2 pi f t) inside the limits
        if amps.size == 0:
            raise InputError(f"no sweep amplitude (from {SWEEP_AMPLITUDES[0]:g} rad) keeps q_d inside {limits}")
        sw = coupling_sweep(arm, split, amps, SWEEP_FREQUENCIES, lower=robot.lower, upper=robot.upper)
        out = sw.as_dict()
        out["joints"] = list(robot.joint_names)
        out["amplitudes_dropped"] = SWEEP_AMPLITUDES[SWEEP_AMPLITUDES > a_max].tolist()
        if not args.json:
            if out["amplitudes_dropped"]:
                print(
                    f"{len(amps)} of the {len(SWEEP_AMPLITUDES)} amplitudes: those above {a_max:.4g} rad take q_d "
                    f"outside the joint limits ({limits})"
                )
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
