"""Controllers sharing one protocol (:class:`~toolkit.controllers.base.Controller`), one law per file.

:data:`CONTROLLERS` maps a CLI name to a factory ``f(robot, reading=, varsigma=, rbf_grid=)``
(the options the CLI exposes; None keeps the scenario's value).
"""

import dataclasses

from ..params import Param
from ..rbf import RBFDesign
from ..scenario import PAPER_ADAPTIVE, PAPER_BSMC, PAPER_FTSMC, PAPER_SMC
from .base import Controller, ZeroTorque
from .bsmc import BSMC
from .ftsmc import FTSMC
from .known_model import KnownModel
from .pd import PDGravity
from .smc import SMC


def _options(gains, varsigma, rbf_grid, unit):
    """(gains, adaptive gains) of the scenario with the CLI's overrides (None: keep)."""
    if varsigma is not None:
        gains = dataclasses.replace(gains, varsigma=(Param(varsigma, unit, "choice: user (--varsigma)"),) * 2)
    adaptive = (
        PAPER_ADAPTIVE if rbf_grid is None else dataclasses.replace(PAPER_ADAPTIVE, design=RBFDesign(grid=rbf_grid))
    )
    return gains, adaptive


def _bsmc(robot, reading="printed", varsigma=None, rbf_grid=None):
    return BSMC(robot, *_options(PAPER_BSMC, varsigma, rbf_grid, "1/s"), reading=reading)


def _smc(robot, reading="printed", varsigma=None, rbf_grid=None):
    return SMC(robot, *_options(PAPER_SMC, varsigma, rbf_grid, "rad/s"))


def _ftsmc(robot, reading="printed", varsigma=None, rbf_grid=None):
    return FTSMC(robot, adaptive=_options(PAPER_FTSMC, None, rbf_grid, "")[1])


CONTROLLERS = {
    "pd": lambda robot, **kw: PDGravity(robot),
    "zero": lambda robot, **kw: ZeroTorque(robot.model.nv),
    "smc": _smc,
    "ftsmc": _ftsmc,
    "bsmc": _bsmc,
}

__all__ = ["BSMC", "CONTROLLERS", "Controller", "FTSMC", "KnownModel", "PDGravity", "SMC", "ZeroTorque"]
