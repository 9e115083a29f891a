"""Controllers sharing one protocol (:class:`~toolkit.controllers.base.Controller`), one law per file.

Every module of this package that defines ``LAW`` (a :class:`~toolkit.controllers.base.Law`)
is a registered law: :data:`LAWS` maps its name to the declaration. Adding a law is adding one
file; nothing else lists them.
"""

from __future__ import annotations

import importlib
import pkgutil

from .base import Controller, Law, ZeroTorque
from .bsmc import BSMC, PAPER_BSMC
from .ftsmc import FTSMC, PAPER_FTSMC
from .known_model import KnownModel
from .pd import PDGravity
from .smc import PAPER_SMC, SMC


def _discover() -> dict[str, Law]:
    laws = {}
    for mod in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if mod.name.startswith("_"):
            continue
        law = getattr(importlib.import_module(f"{__name__}.{mod.name}"), "LAW", None)
        if isinstance(law, Law):
            if law.name in laws:
                raise RuntimeError(f"two laws named {law.name!r}")
            laws[law.name] = law
    return laws


LAWS: dict[str, Law] = _discover()

__all__ = [
    "BSMC",
    "FTSMC",
    "LAWS",
    "Controller",
    "KnownModel",
    "Law",
    "PAPER_BSMC",
    "PAPER_FTSMC",
    "PAPER_SMC",
    "PDGravity",
    "SMC",
    "ZeroTorque",
]
