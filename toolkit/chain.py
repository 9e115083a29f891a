"""Locked joints and the serial-chain rule, checked on a URDF's XML before Pinocchio sees it.

A model the toolkit's model commands serve is one serial chain of 1 to :data:`MAX_CHAIN_DOF`
revolute (or continuous) joints once the joints the user names are *locked*: held at a stated
position and folded into their parent body by Pinocchio's ``buildReducedModel``. A lock is
written ``NAME`` (the joint's neutral position, 0, clipped into its limits) or ``NAME=VALUE``
(VALUE in the joint's own unit: [rad] for a revolute or continuous joint, [m] for a prismatic
one), and must lie inside the joint's limits.

The reasons a model is refused, in the order they are looked for (the first one found is
said, in one line): a locked joint that does not exist, is fixed, or is locked twice; a lock
position that is not a number or lies outside the limits; a floating or planar joint (a free
base is no fixed-base arm); a prismatic joint left moving (the toolkit writes angles [rad]
and torques [N m]); moving joints on more than one branch (a tree, not a chain); a mimic
joint left moving (it is no independent degree of freedom); no moving joint, or more than
:data:`MAX_CHAIN_DOF`. Needs :func:`toolkit.urdf_checks.check_tree` to have passed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path

from lxml import etree

from .errors import InputError, ModelStructureError
from .urdf_checks import one_line, strict_float

__all__ = ["MAX_CHAIN_DOF", "chain_joints", "lock_positions", "parse_locks"]

MAX_CHAIN_DOF = 12  # choice: the largest serial chain the model commands serve (issue's 1 <= n <= 12)


def parse_locks(lock) -> dict[str, float | None]:
    """The locks as {joint name: position or None (the default position)}.

    lock: None; an iterable of ``"NAME"`` / ``"NAME=VALUE"`` strings (the ``--lock`` option);
    or a mapping {name: value or None}. A VALUE is a finite number [rad or m]. Raises
    :class:`InputError` on an empty name, a name given twice or a value that is no number.
    """
    if lock is None:
        return {}
    items = lock.items() if isinstance(lock, Mapping) else (_split(x) for x in _strings(lock))
    out: dict[str, float | None] = {}
    for name, value in items:
        if not name:
            raise InputError("--lock needs a joint name (NAME or NAME=VALUE)")
        if name in out:
            raise InputError(f"joint '{name}' is locked twice (--lock)")
        if value is not None:
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise InputError(f"--lock {name}={value}: the position is not a number") from None
            if not math.isfinite(value):
                raise InputError(f"--lock {name}={value:g}: the position must be finite")
        out[name] = value
    return out


def _strings(lock: Iterable) -> list[str]:
    if isinstance(lock, (str, bytes)):
        lock = [lock]
    return [str(x) for x in lock]


def _split(text: str) -> tuple[str, str | None]:
    name, sep, value = text.partition("=")
    return name.strip(), (value.strip() if sep else None)


def _limits(joint: etree._Element) -> tuple[float, float]:
    """(lower, upper) of a revolute or prismatic joint [rad or m] (urdfdom's default 0, 0 for a
    missing attribute); (-inf, inf) for a continuous joint or one without <limit>."""
    limit = joint.find("limit")
    if joint.get("type") == "continuous" or limit is None:
        return -math.inf, math.inf
    lo, hi = strict_float(limit.get("lower", "0")), strict_float(limit.get("upper", "0"))
    return (lo if lo is not None else 0.0), (hi if hi is not None else 0.0)


def lock_positions(root: etree._Element, path: Path, lock) -> dict[str, float]:
    """{locked joint: position [rad or m]}: the stated value, or 0 clipped into the joint's
    limits. Raises :class:`ModelStructureError` for a joint that does not exist or is fixed,
    :class:`InputError` for a position outside the joint's limits."""
    locks = parse_locks(lock)
    joints = {j.get("name"): j for j in root.findall("joint")}
    out = {}
    for name, value in locks.items():
        joint = joints.get(name)
        if joint is None:
            shown = ", ".join(n for n, j in joints.items() if j.get("type") != "fixed")
            raise ModelStructureError(
                f"{path.name}: no joint named '{name}' to lock (moving joints: {one_line(shown, 200) or 'none'})"
            )
        jtype = joint.get("type")
        if jtype == "fixed":
            raise ModelStructureError(f"{path.name}: joint '{name}' is fixed; there is nothing to lock")
        if jtype in ("floating", "planar"):
            raise ModelStructureError(f"{path.name}: joint '{name}' is {jtype}; only 1-DoF joints can be locked")
        lo, hi = _limits(joint)
        unit = "m" if jtype == "prismatic" else "rad"
        if value is None:
            value = min(max(0.0, lo), hi)
        elif not lo <= value <= hi:
            raise InputError(
                f"{path.name}: lock position {name}={value:g} {unit} is outside the joint's limits "
                f"[{lo:g}, {hi:g}] {unit}"
            )
        out[name] = float(value)
    return out


def _joint_path(root: etree._Element) -> dict[str, list[str]]:
    """{joint name: names of the joints from the root link down to it, itself last}."""
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    paths = {}
    for joint in root.findall("joint"):
        chain, cur = [], joint
        for _ in range(len(by_child) + 1):
            chain.append(cur.get("name"))
            cur = by_child.get(cur.find("parent").get("link"))
            if cur is None:
                break
        paths[joint.get("name")] = chain[::-1]
    return paths


def chain_joints(
    root: etree._Element, path: Path, locked: Iterable[str] = (), max_dof: int = MAX_CHAIN_DOF
) -> list[str]:
    """Names of the moving joints, root to tip, when the joints not in ``locked`` form one
    serial chain of 1 to ``max_dof`` revolute or continuous joints; else
    :class:`ModelStructureError` with the reason (module docstring, in that order)."""
    locked = set(locked)
    where = path.name
    moving = [j for j in root.findall("joint") if j.get("type") != "fixed" and j.get("name") not in locked]
    for j in moving:
        if j.get("type") in ("floating", "planar"):
            what = "a floating base (6 DoF)" if j.get("type") == "floating" else "a planar joint (3 DoF)"
            raise ModelStructureError(f"{where}: joint '{j.get('name')}' is {what}; the toolkit serves fixed-base arms")
    for j in moving:
        if j.get("type") == "prismatic":
            name = j.get("name")
            raise ModelStructureError(
                f"{where}: joint '{name}' is prismatic (a length [m], not an angle [rad]), not revolute; lock it "
                f"(--lock {name})"
            )
    paths = _joint_path(root)
    names = sorted((j.get("name") for j in moving), key=lambda n: len(paths[n]))
    for a, b in zip(names, names[1:], strict=False):
        if a not in paths[b]:
            raise ModelStructureError(
                f"{where}: a tree with branches, not a serial chain: moving joints '{a}' and '{b}' are on "
                f"different branches ({len(names)} moving joints); lock the joints off the chain (--lock)"
            )
    for j in moving:
        mimic = j.find("mimic")
        if mimic is not None:
            raise ModelStructureError(
                f"{where}: joint '{j.get('name')}' mimics '{mimic.get('joint')}' (not an independent degree of "
                f"freedom); lock it (--lock {j.get('name')})"
            )
    if not names:
        raise ModelStructureError(f"{where}: no moving joint left (every joint fixed or locked)")
    if len(names) > max_dof:
        raise ModelStructureError(
            f"{where}: a serial chain of {len(names)} joints, above the cap of {max_dof} (MAX_CHAIN_DOF); "
            "lock some (--lock)"
        )
    return names
