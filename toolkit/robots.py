"""Models shipped by other packages, found through their installed files."""

from __future__ import annotations

import importlib.metadata as md
from pathlib import Path

from .errors import UrdfError

__all__ = ["example_robot_data_urdf"]


def example_robot_data_urdf(name: str = "double_pendulum") -> Path:
    """Path of ``<name>.urdf`` installed by the ``example-robot-data`` package (robot files only;
    its Python loader lives in another package, see DESIGN.md)."""
    try:
        files = md.distribution("example-robot-data").files or []
    except md.PackageNotFoundError:
        raise UrdfError("example-robot-data is not installed") from None
    for f in files:
        if f.name == f"{name}.urdf" and "robots" in f.parts:
            return Path(f.locate())
    raise UrdfError(f"example-robot-data has no {name}.urdf")
