"""The commands behind ``scorbot`` (one function per subcommand, each returning the JSON
object it prints with ``--json``). Thin over the toolkit; :mod:`toolkit.cli` parses arguments.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np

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

UNITS = {
    "q": "rad",
    "dq": "rad/s",
    "M": "kg m^2",
    "C": "kg m^2/s",
    "G": "N m",
    "mass": "kg",
    "limits": "rad",
    "velocity_limit": "rad/s",
    "effort_limit": "N m",
}


MAX_CHECK_STATES = 1_000_000  # choice: scorbot model --states; 10^6 states take ~30 s and ~0.7 GB
MAX_FPS = 240.0  # choice: scorbot replay --fps [1/s] (a fast display's refresh rate)
MAX_REPLAY_FRAMES = 20_000  # choice: frames x runs of one replay (~1.7 kB and ~1.3 ms each: <= ~35 MB, ~30 s)
REPLAY_DEFAULT_PORT = 7000  # choice: the first port scorbot replay --serve tries
REPLAY_DEFAULT_HTML = "replay.html"  # scorbot replay without --html: in the current folder, never replaced
COUPLING_RATE = 1000.0  # Hz: the grid of scorbot coupling (toolkit.coupling's default rate)


def _finite_pair(values, name) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.shape != (2,):
        raise InputError(f"--{name} needs exactly 2 numbers, got {len(values)}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"--{name} must be finite, got {list(values)}")
    return a


def _load(args, geometry=False):
    """The model of ``--urdf`` (``--tip`` where the command has it): a 2-DoF revolute chain,
    checked before any number or mass in the file (toolkit.model.load_model)."""
    from .model import load_model, require_revolute_2dof

    robot = load_model(args.urdf, geometry=geometry, dof=2, tip=getattr(args, "tip", None))
    require_revolute_2dof(robot)
    return robot


@np.errstate(over="ignore", invalid="ignore", divide="ignore")  # an overflow is refused below, not warned about
def cmd_dynamics(args) -> dict:
    from .consistency import closed_form_at
    from .dynamics import Dynamics

    q, dq = _finite_pair(args.q, "q"), _finite_pair(args.dq, "dq")
    robot = _load(args)
    cf = closed_form_at(robot, q, dq)  # kind "not applicable" (with a reason) for a non-planar arm
    dyn = Dynamics(robot)
    M, C, G = dyn.mass_matrix(q), dyn.coriolis(q, dq), dyn.gravity(q)
    out = {
        "urdf": str(robot.urdf_path),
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
        "units": {k: UNITS[k] for k in ("q", "dq", "M", "C", "G")},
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
    """Links, joints, masses and limits of a loaded model (SI units)."""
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
    import pinocchio as pin

    links = [f.name for f in m.frames if f.type == pin.FrameType.BODY]
    return {
        "urdf": str(robot.urdf_path),
        "sha256": robot.urdf_sha256,
        "links": links,
        "tip_frame": robot.tip_frame,
        "joints": joints,
        "gravity": [float(x) for x in m.gravity.linear],
        "units": {
            "mass": "kg",
            "com": "m",
            "lower": "rad",
            "upper": "rad",
            "velocity_limit": "rad/s",
            "effort_limit": "N m",
            "gravity": "m/s^2",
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
    out = model_summary(robot)
    report = consistency_check(robot, n=args.states, seed=args.seed)
    out["consistency"] = report.as_dict()
    if not args.json:
        print(f"URDF: {out['urdf']} (sha256 {out['sha256'][:12]}…)")
        print(f"links: {', '.join(out['links'])}; tip frame: {out['tip_frame']}")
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
    return "\n".join(lines)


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
    )
    from .decentralized import Split

    if args.sweep:
        given = [f"--{n}" for n in ("amplitude", "frequency") if getattr(args, n) is not None]
        if given:
            verb = "does" if len(given) == 1 else "do"
            raise InputError(f"{' and '.join(given)} {verb} not apply to --sweep (its grid is fixed); drop it")
    else:
        if args.amplitude is None:
            args.amplitude = float(PAPER_AMPLITUDE)
        if args.frequency is None:
            args.frequency = float(PAPER_FREQUENCY)
        for name in ("amplitude", "frequency"):
            x = getattr(args, name)
            if not (math.isfinite(x) and x > 0):
                raise InputError(f"--{name} must be a positive finite number, got {x}")
        nyquist = COUPLING_RATE / 2
        if args.frequency >= nyquist:
            raise InputError(
                f"--frequency {args.frequency:g} Hz is at or above {nyquist:g} Hz, the Nyquist frequency of the "
                f"{COUPLING_RATE:g} Hz grid (the peak would be aliased)"
            )
    robot = _load(args)
    lo, hi = np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
    ranged = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)  # no range given (continuous, lower = upper): none
    a_max = float(np.min(np.minimum(-lo, hi)[ranged])) if ranged.any() else math.inf
    limits = "; ".join(
        f"{n} [{lo[i]:+.4g}, {hi[i]:+.4g}] rad" if ranged[i] else f"{n} unlimited"
        for i, n in enumerate(robot.joint_names)
    )
    if not args.sweep and args.amplitude > a_max:
        raise InputError(
            f"--amplitude {args.amplitude:g} rad takes q_d = A sin(2 pi f t) outside the joint limits ({limits}): "
            f"at most {a_max:.6g} rad, as --nominal must stay inside them"
        )
    _, arm = closed_form_for(robot)  # equal to Pinocchio to ~1e-14 (tests, results/coupling/check.json)
    split = Split(args.split, check_nominal(robot, args.nominal), args.coriolis)
    if args.sweep:  # the amplitudes --amplitude accepts: those keeping q_d inside the joint limits
        amps = SWEEP_AMPLITUDES[SWEEP_AMPLITUDES <= a_max]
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
                    f"[{sw.amplitudes[0]:g}, {sw.amplitudes[-1]:.4g}] rad, f in [{sw.frequencies[0]:g}, "
                    f"{sw.frequencies[-1]:g}] Hz"
                )
        return out
    rep = coupling_on_reference(arm, split, args.amplitude, args.frequency)
    out = rep.as_dict(robot.joint_names)
    if not args.json:
        print(
            f"q_d = {args.amplitude:g} sin(2 pi {args.frequency:.6g} t) rad on both joints, 10 s at 1 kHz; "
            f"split {args.split}, nominal {list(split.nominal)} rad, {args.coriolis} C"
        )
        for j in out["joints"]:
            print(f"{j['name']}: peak |R|/|tau| = {j['peak_ratio_R_tau']:.4g}")
            print(f"  {'':<12}" + "".join(f"{k:>12}" for k in j["peak"]))
            for what in ("peak", "rms"):
                print(f"  {what + ' [N m]':<12}" + "".join(f"{v:>12.4g}" for v in j[what].values()))
    return out


def cmd_replay(args) -> dict:
    from .io import check_writable, write_text
    from .record import load_record
    from .replay import replay_html, serve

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
