"""Exceptions of the toolkit: one base class, specific subclasses.

The CLI turns any :class:`ToolkitError` into one line on stderr and exit status 2.
"""

from __future__ import annotations

__all__ = ["ToolkitError", "UrdfError", "ModelStructureError", "InputError", "ControllerStop"]


class ToolkitError(Exception):
    """Base class of every error this toolkit raises on purpose."""


class UrdfError(ToolkitError):
    """A URDF file is missing, unreadable, malformed, unsafe, or physically invalid."""


class ModelStructureError(ToolkitError):
    """A model does not have the structure an algorithm needs (e.g. not a planar 2R chain)."""


class InputError(ToolkitError):
    """A numeric input has the wrong shape, is not finite, or is out of range."""


class ControllerStop(ToolkitError):
    """Raised by a controller to stop a run on purpose (e.g. |xi_i| reached 1); the simulator
    keeps the record up to that sample and writes the reason into it."""
