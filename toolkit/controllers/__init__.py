"""Controllers sharing one protocol (:class:`~toolkit.controllers.base.Controller`), one law per file.

:data:`CONTROLLERS` maps a CLI name to a factory ``f(robot, reading) -> controller``.
"""

from .base import Controller, ZeroTorque
from .bsmc import BSMC
from .ftsmc import FTSMC
from .known_model import KnownModel
from .pd import PDGravity
from .smc import SMC

CONTROLLERS = {
    "pd": lambda robot, reading="printed": PDGravity(robot),
    "zero": lambda robot, reading="printed": ZeroTorque(robot.model.nv),
    "smc": lambda robot, reading="printed": SMC(robot),
    "ftsmc": lambda robot, reading="printed": FTSMC(robot),
    "bsmc": lambda robot, reading="printed": BSMC(robot, reading=reading),
}

__all__ = ["BSMC", "CONTROLLERS", "Controller", "FTSMC", "KnownModel", "PDGravity", "SMC", "ZeroTorque"]
