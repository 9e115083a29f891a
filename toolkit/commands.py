"""The commands behind ``scorbot`` (one function per subcommand, each returning the JSON
object it prints with ``--json``). Thin over the toolkit; :mod:`toolkit.cli` parses arguments.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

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


def _finite_pair(values, name) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.shape != (2,):
        raise InputError(f"--{name} needs exactly 2 numbers, got {len(values)}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"--{name} must be finite, got {list(values)}")
    return a


def _load(args, geometry=False):
    from .model import load_model

    return load_model(args.urdf, geometry=geometry)


def cmd_dynamics(args) -> dict:
    from .closed_form import eq40_coriolis_printed, eq40_gravity, eq40_mass_matrix
    from .consistency import closed_form_for
    from .dynamics import Dynamics

    q, dq = _finite_pair(args.q, "q"), _finite_pair(args.dq, "dq")
    robot = _load(args)
    kind, arm = closed_form_for(robot)  # raises ModelStructureError unless planar 2R
    dyn = Dynamics(robot)
    M, C, G = dyn.mass_matrix(q), dyn.coriolis(q, dq), dyn.gravity(q)
    if kind == "eq40":
        cf = {"kind": "eq40", "M": eq40_mass_matrix(q), "C": eq40_coriolis_printed(q, dq), "G": eq40_gravity(q)}
    else:
        cf = {"kind": "general planar 2R", "M": arm.mass_matrix(q), "C": arm.coriolis(q, dq), "G": arm.gravity(q)}
    cf["C_christoffel"] = arm.coriolis(q, dq)
    out = {
        "urdf": str(robot.urdf_path),
        "q": q.tolist(),
        "dq": dq.tolist(),
        "M": M.tolist(),
        "C": C.tolist(),
        "G": G.tolist(),
        "closed_form": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in cf.items()},
        "difference": {
            "M": (M - cf["M"]).tolist(),
            "C": (C - cf["C"]).tolist(),
            "C_christoffel": (C - cf["C_christoffel"]).tolist(),
            "G": (G - cf["G"]).tolist(),
        },
        "units": {k: UNITS[k] for k in ("q", "dq", "M", "C", "G")},
    }
    if not args.json:
        _print_dynamics(out)
    return out


def _fmt_mat(a) -> str:
    a = np.atleast_2d(a)
    return "\n".join("    [" + ", ".join(f"{x: .9g}" for x in row) + "]" for row in a)


def _print_dynamics(out: dict) -> None:
    print(f"URDF: {out['urdf']}")
    print(f"q = {out['q']} rad, dq = {out['dq']} rad/s")
    cf = out["closed_form"]
    for key, unit in (("M", "kg m^2"), ("C", "kg m^2/s"), ("G", "N m")):
        print(f"{key} (Pinocchio) [{unit}]:\n{_fmt_mat(out[key])}")
        print(f"{key} (closed form, {cf['kind']}) [{unit}]:\n{_fmt_mat(cf[key])}")
        print(f"{key} difference [{unit}]:\n{_fmt_mat(out['difference'][key])}")
    print(f"C difference from the Christoffel closed form [kg m^2/s]:\n{_fmt_mat(out['difference']['C_christoffel'])}")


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
                "lower": float(m.lowerPositionLimit[m.joints[j].idx_q]),
                "upper": float(m.upperPositionLimit[m.joints[j].idx_q]),
                "velocity_limit": float(m.velocityLimit[m.joints[j].idx_v]),
                "effort_limit": float(m.effortLimit[m.joints[j].idx_v]),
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

    if args.states < 1:
        raise InputError(f"--states must be positive, got {args.states}")
    robot = _load(args)
    out = model_summary(robot)
    report = consistency_check(robot, n=args.states, seed=args.seed)
    out["consistency"] = report.as_dict()
    if not args.json:
        print(f"URDF: {out['urdf']} (sha256 {out['sha256'][:12]}…)")
        print(f"links: {', '.join(out['links'])}")
        for jt in out["joints"]:
            print(
                f"joint {jt['name']:<10} {jt['type']:<22} parent {jt['parent']:<10} "
                f"limits [{jt['lower']:+.4f}, {jt['upper']:+.4f}] rad, body mass {jt['mass']:.4g} kg"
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


def run_summary(rec, out) -> dict:
    """The summary object of a run record (``scorbot simulate --json``)."""
    err = np.abs(rec.q - rec.q_des).max(axis=0) if len(rec.t) else np.full(rec.q.shape[1], np.nan)
    return {
        "controller": rec.meta["controller"]["name"],
        "duration": float(rec.t[-1] - rec.t[0]),
        "steps": rec.steps,
        "wall_time": rec.meta.get("wall_time"),
        "complete": rec.complete,
        "stop_reason": rec.meta.get("stop_reason"),
        "max_abs_error": [float(x) for x in err],
        "out": str(out) if out is not None else None,
        "units": {"duration": "s", "wall_time": "s", "max_abs_error": "rad"},
    }


def cmd_simulate(args) -> dict:
    from .controllers import CONTROLLERS
    from .friction import LuGre
    from .plant import Plant
    from .simulate import simulate

    for name in ("duration", "period"):
        x = getattr(args, name)
        if not (math.isfinite(x) and x > 0):
            raise InputError(f"--{name} must be a positive number of seconds, got {x}")
    robot = _load(args)
    controller = CONTROLLERS[args.controller](
        robot, reading=args.reading, varsigma=args.varsigma, rbf_grid=args.rbf_grid
    )
    plant = Plant(robot, None if args.no_friction else LuGre())
    rec = simulate(plant, controller, duration=args.duration, sample_period=args.period)
    out = Path(args.out) if args.out else Path("results") / "runs" / f"{args.controller}.npz"
    rec.save(out)  # saved also when incomplete: the record says where and why it stopped
    summary = run_summary(rec, out)
    if not args.json:
        state = "complete" if rec.complete else f"INCOMPLETE ({rec.meta['stop_reason']})"
        print(
            f"{args.controller}: {rec.steps} steps, {summary['duration']:.3f} s simulated in "
            f"{summary['wall_time']:.3f} s, {state}"
        )
        print(f"max |q - q_des| = {summary['max_abs_error']} rad; record: {out}")
    return summary


def cmd_inspect(args) -> dict:
    from .record import load_record

    rec = load_record(args.record)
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


def cmd_coupling(args) -> dict:
    from .consistency import closed_form_for
    from .coupling import (
        SWEEP_AMPLITUDES,
        SWEEP_FREQUENCIES,
        check_nominal,
        coupling_on_reference,
        coupling_sweep,
    )
    from .decentralized import Split
    from .model import load_model

    robot = load_model(geometry=False)
    _, arm = closed_form_for(robot)  # equal to Pinocchio to ~1e-14 (tests, results/coupling/check.json)
    split = Split(args.split, check_nominal(robot, args.nominal), args.coriolis)
    if args.sweep:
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
    for name in ("amplitude", "frequency"):
        x = getattr(args, name)
        if not (math.isfinite(x) and x > 0):
            raise InputError(f"--{name} must be a positive finite number, got {x}")
    rep = coupling_on_reference(arm, split, args.amplitude, args.frequency)
    out = rep.as_dict(robot.joint_names)
    if not args.json:
        print(
            f"q_d = {args.amplitude:g} sin(2 pi {args.frequency:.6g} t) rad on both joints, 10 s at 1 kHz; "
            f"split {args.split}, nominal {list(split.nominal)} rad, {args.coriolis} C"
        )
        for j in out["joints"]:
            peaks = ", ".join(f"{k} {v:.4g}" for k, v in j["peak"].items())
            print(f"{j['name']}: peak [N m]: {peaks}; peak |R|/|tau| = {j['peak_ratio_R_tau']:.4g}")
    return out


def cmd_replay(args) -> dict:
    from .io import write_text
    from .record import load_record
    from .replay import replay_html, serve

    if not (math.isfinite(args.fps) and args.fps > 0):
        raise InputError(f"--fps must be a positive number, got {args.fps}")
    records = {}
    for path in args.records:
        name = Path(path).stem
        while name in records:
            name += "_"
        records[name] = load_record(path)
    page, info = replay_html(records, fps=args.fps)
    out = {
        "runs": info.runs,
        "duration": info.duration,
        "fps": info.fps,
        "size_bytes": len(page.encode("utf-8")),
        "units": {"duration": "s", "fps": "1/s"},
    }
    if args.html or not args.open:
        path = Path(args.html or "results/replay/replay.html")
        write_text(path, page)
        out["html"] = str(path)
        if not args.json:
            print(f"wrote {path} ({out['size_bytes'] / 1e6:.2f} MB, {info.duration:.3f} s at {info.fps:g} fps)")
    if args.open:
        server = serve(page, args.port)
        host, port = server.server_address[:2]
        url = f"http://{host}:{port}/"
        print(f"serving the replay at {url} (127.0.0.1 only); Ctrl-C stops", flush=True)
        try:
            import time

            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            server.shutdown()
        out["url"] = url
    return out
