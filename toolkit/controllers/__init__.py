"""Controllers sharing one protocol (:class:`~toolkit.controllers.base.Controller`).

:data:`CONTROLLERS` maps a name to a factory ``f(robot) -> controller`` (used by the CLI).
"""

from .base import Controller, ZeroTorque
from .pd import PDGravity

CONTROLLERS = {
    "pd": PDGravity,
    "zero": lambda robot: ZeroTorque(robot.model.nv),
}

__all__ = ["CONTROLLERS", "Controller", "PDGravity", "ZeroTorque"]
