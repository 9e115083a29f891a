"""The run commands behind ``scorbot scenario``, ``simulate`` and ``inspect`` (each returning the
JSON object it prints with ``--json``), and the scenario they build from the command line.
Thin over the toolkit; :mod:`toolkit.cli` parses arguments, :mod:`toolkit.summary` computes what
the summaries say from the record.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from .errors import InputError

__all__ = ["cmd_inspect", "cmd_scenario", "cmd_simulate", "default_record_path", "run_summary", "scenario_from_args"]


def run_summary(rec, out) -> dict:
    """The summary object of a run record (``scorbot simulate --json``): max |e|, RMS e, max |xi|
    and the funnel verdict computed from the record's arrays (toolkit.summary.run_metrics)."""
    from .summary import run_metrics

    return {
        "controller": rec.meta["controller"]["name"],
        "variant": rec.meta["controller"].get("reading") or rec.meta["controller"].get("form"),
        "duration": float(rec.t[-1] - rec.t[0]),
        "steps": rec.steps,
        "wall_time": rec.meta.get("wall_time"),
        "complete": rec.complete,
        "stop_reason": rec.meta.get("stop_reason"),
        **run_metrics(rec),
        "warnings": list(rec.meta.get("warnings") or []),
        "out": str(out) if out is not None else None,
        "units": {
            "duration": "s",
            "wall_time": "s",
            "max_abs_error": "rad",
            "rms_error": "rad",
            "max_abs_xi": "1",
            "left_at": "s",
        },
    }


def default_record_path(name: str, folder: Path = Path("results") / "runs") -> tuple[Path, Path | None]:
    """(where ``scorbot simulate`` without --out writes, the existing file it did not replace):
    ``results/runs/<law>.npz``, or when that exists ``<law>-2.npz``, ``<law>-3.npz``, ... (an
    existing record is replaced only when named with --out, as replay.html)."""
    first = folder / f"{name}.npz"
    if not os.path.lexists(first):
        return first, None
    k = 2
    while os.path.lexists(folder / f"{name}-{k}.npz"):
        k += 1
    return folder / f"{name}-{k}.npz", first


def scenario_from_args(args):
    """The scenario of ``scorbot scenario|simulate``: --scenario FILE (else the paper's, with
    --controller and --urdf), then the shorthand options, then every --set KEY=VALUE in order."""
    from .scenario import Scenario, is_element_key, paper_scenario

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
        sets.append((k.strip(), _parse_value(v.strip(), k.strip())))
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
    if getattr(args, "lock", None):
        shorthands.extend(_lock_shorthands(sc, args.lock))
    for key, v, src in shorthands:
        sc = sc.set(key, v, src)
    fitted = False
    for k, v in sets:
        if k != "controller.name":
            if is_element_key(k) and not fitted:  # KEY[i]: joint i, once the scenario has the arm's n joints
                from .loading import fit_to_robot, load_robot

                sc, fitted = fit_to_robot(sc, load_robot(sc)), True
            sc = sc.set(k, v)
    return sc


def _lock_shorthands(sc, lock) -> list:
    """robot.lock.JOINT for each --lock JOINT[=VALUE]; a joint given without a value at its
    default position (0 clipped into its limits), read off the URDF."""
    from .chain import parse_locks
    from .model import load_model
    from .scenario import BUNDLED

    wanted = parse_locks(lock)
    if any(v is None for v in wanted.values()):
        urdf = sc.robot.urdf.value
        resolved = dict(load_model(None if urdf == BUNDLED else urdf, geometry=False, lock=wanted, chain=True).locked)
        wanted = {k: resolved[k] if v is None else v for k, v in wanted.items()}
    return [(f"robot.lock.{k}", float(v), "choice: user (--lock)") for k, v in wanted.items()]


MAX_SCENARIO_BYTES = 1_000_000  # choice: a scenario is a few kB


def cmd_scenario(args) -> dict:
    from .loading import fit_to_robot
    from .runner import load_robot
    from .scenario import keys_markdown

    sc = scenario_from_args(args)
    # refuses a missing URDF, a changed file, an unknown link or a per-joint value of the wrong count
    sc = fit_to_robot(sc, load_robot(sc))
    out = sc.to_dict()
    if args.keys:
        print(keys_markdown(), end="")
    elif not args.json:
        _print_scenario(sc)
    return out


def cmd_simulate(args) -> dict:
    from .io import check_writable
    from .runner import run

    sc = scenario_from_args(args)
    name = sc.controller_name.value
    if args.out is not None and not args.out.strip():
        raise InputError("--out needs a file name")
    kept = None
    out = Path(args.out) if args.out else None
    if out is None:
        out, kept = default_record_path(name)
    check_writable(out)  # a bad --out is refused before the run, not after it
    rec = run(sc, engine=getattr(args, "engine", "pinocchio"))
    warning = _limit_warning(sc, rec)
    if warning is not None:
        rec.meta.setdefault("warnings", []).append(warning)
        print(f"scorbot simulate: warning: {warning}", file=sys.stderr, flush=True)
    rec.save(out)  # saved also when incomplete: the record says where and why it stopped
    summary = run_summary(rec, out)
    if kept is not None:
        summary["not_replaced"] = str(kept)
    if not args.json:
        from .summary import format_metrics

        state = "complete" if rec.complete else f"INCOMPLETE ({rec.meta['stop_reason']})"
        print(
            f"{sc.name}: {rec.steps} steps, {summary['duration']:.3f} s simulated in "
            f"{summary['wall_time']:.3f} s, {state}"
        )
        print(format_metrics(summary))
        note = f" ({kept} exists and is not replaced; name it with --out to replace it)" if kept else ""
        print(f"record: {out}{note}")
    return summary


def _limit_warning(sc, rec) -> str | None:
    """The joint-limit warning of a run (toolkit.summary.joint_limit_warning) on the scenario's robot."""
    from .runner import load_robot
    from .summary import joint_limit_warning

    robot = load_robot(sc)
    return joint_limit_warning(rec, list(robot.joint_names), robot.lower, robot.upper)


def cmd_inspect(args) -> dict:
    from .record import load_record

    rec = load_record(args.record)
    if getattr(args, "scenario", False):
        from .scenario import Scenario

        if "scenario" not in rec.meta:
            raise InputError(f"{args.record}: the record holds no scenario (made before scenarios, or by hand)")
        sc = Scenario.from_dict(rec.meta["scenario"])
        if not args.json:
            print(f"{args.record}: the scenario of the run (--json: the file simulate --scenario reads)")
            _print_scenario(sc)
        return sc.to_dict()
    from .summary import format_metrics

    summary = run_summary(rec, args.record)
    summary["meta"] = rec.meta
    summary["signals"] = {k: list(v.shape) for k, v in rec.signals.items()}
    if not args.json:
        print(
            f"{args.record}: controller {_printable(summary['controller'])}, {rec.steps} steps, "
            f"{'complete' if rec.complete else 'INCOMPLETE: ' + _printable(rec.meta.get('stop_reason'))}"
        )
        print(format_metrics(summary))
        for w in summary["warnings"]:
            print(f"warning (recorded): {_printable(w)}")
        print(f"signals: {', '.join(f'{k} {v}' for k, v in summary['signals'].items()) or 'none'}")
    return summary


def _print_scenario(sc) -> None:
    """The scenario as text: one line per key, value [unit] (provenance)."""
    from .spec import plain

    print(f"scenario: {sc.name}")
    for k, info, v in sc.keys():
        first = v[0] if isinstance(v, tuple) and v else v
        print(f"  {k} = {json.dumps(plain(v))} [{info.unit}]  ({getattr(first, 'source', '')})")


def _printable(x) -> str:
    """``str(x)`` with control characters escaped (a record's strings are data: a newline or a
    terminal escape in them must not reach the terminal as such)."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(x))
