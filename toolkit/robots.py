"""Models shipped by other packages, found through their installed files."""

from __future__ import annotations

import importlib.metadata as md
from pathlib import Path

from .errors import UrdfError

__all__ = ["ERD_ARMS", "erd_relative", "example_robot_data_urdf", "example_robot_data_urdfs"]

# Serial arms of example-robot-data the model commands serve: (name, path under robots/, joints to lock)
ERD_ARMS = (
    ("ur5", "ur_description/urdf/ur5_robot.urdf", ()),
    ("xarm7", "xarm_description/urdf/xarm7.urdf", ()),
    ("panda", "panda_description/urdf/panda.urdf", ("panda_finger_joint1", "panda_finger_joint2")),
    ("z1", "z1_description/urdf/z1.urdf", ()),
    ("so101", "so_arm_description/urdf/so101.urdf", ()),
)


def example_robot_data_urdfs() -> list[Path]:
    """Every ``.urdf`` file of the installed example-robot-data, sorted by path."""
    try:
        files = md.distribution("example-robot-data").files or []
    except md.PackageNotFoundError:
        raise UrdfError("example-robot-data is not installed") from None
    return sorted(Path(f.locate()) for f in files if str(f).endswith(".urdf"))


def example_robot_data_urdf(name: str = "double_pendulum") -> Path:
    """Path of an URDF installed by the ``example-robot-data`` package (robot files only; its
    Python loader lives in another package, example-robot-data-loaders): ``name`` is a file name without
    ``.urdf`` (the first in path order where two packages share it) or a path under
    ``robots/``, e.g. ``ur_description/urdf/ur5_robot.urdf``."""
    for path in example_robot_data_urdfs():
        rel = erd_relative(path)
        if rel == name or ("/" not in name and path.name == f"{name}.urdf"):
            return path
    raise UrdfError(f"example-robot-data has no {name if '/' in name else name + '.urdf'}")


def erd_relative(path: Path) -> str:
    """The part of an example-robot-data path under its ``robots/`` folder (the first one
    after ``example-robot-data``), e.g. ``ur_description/urdf/ur5_robot.urdf``."""
    parts = path.parts
    start = parts.index("example-robot-data") + 1 if "example-robot-data" in parts else 0
    if "robots" in parts[start:]:
        start = parts.index("robots", start) + 1
    return "/".join(parts[start:])
