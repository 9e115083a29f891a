"""The controller protocol shared by every law (one law per file).

A controller is sampled at t_k with the measured state and the reference, and returns the
torque to hold on [t_k, t_k+1) plus a dict of internal signals for the run record.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Controller", "Law", "ZeroTorque", "LAW"]


@dataclass(frozen=True)
class Law:
    """A controller law's declaration: everything the registry, the scenario, the CLI and the plots
    know about it, declared once in the law's own file (as ``LAW``).

    name: the scenario's ``controller.name``; params: the frozen parameter dataclass, whose
    defaults are the paper's scenario (with provenance); build(robot, params, variant, funnel)
    -> Controller; variant_key: "reading" or "form" (None if the law has one form); variants:
    its values, the first the default; signals: the keys of the signals dict it records;
    summary: one line for help texts; uses_funnel: whether rho(t) enters the law."""

    name: str
    params: type
    build: Callable
    variant_key: str | None = None
    variants: tuple[str, ...] = ()
    signals: tuple[str, ...] = ()
    summary: str = ""
    uses_funnel: bool = False

    @property
    def default_variant(self) -> str | None:
        return self.variants[0] if self.variants else None


@runtime_checkable
class Controller(Protocol):
    """name: short identifier (recorded); signal_names: keys of the signals dict it returns."""

    name: str
    signal_names: tuple[str, ...]

    def reset(self) -> None:
        """Forget any internal state (adaptive estimates) before a run."""

    def control(
        self, t: float, q: np.ndarray, dq: np.ndarray, q_des: np.ndarray, dq_des: np.ndarray, ddq_des: np.ndarray
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Torque u (n,) [N m] at time t [s] from q [rad], dq [rad/s] and the reference;
        and {signal: (n,) or (m,) array}."""

    def describe(self) -> dict:
        """{"name", "parameters": {name: {"value", "unit", "source"}}} for the record's meta."""


@dataclass(frozen=True)
class NoParams:
    """A law without parameters."""


class ZeroTorque:
    """u = 0 (the arm falls under gravity and friction)."""

    name = "zero"
    signal_names: tuple[str, ...] = ()

    def __init__(self, n: int = 2):
        self._u = np.zeros(n)

    def reset(self) -> None:
        pass

    def control(self, t, q, dq, q_des, dq_des, ddq_des):
        return self._u, {}

    def describe(self) -> dict:
        return {"name": self.name, "parameters": {}}


LAW = Law(
    name="zero",
    params=NoParams,
    build=lambda robot, params, variant, funnel: ZeroTorque(robot.model.nv),
    summary="u = 0: the arm falls under gravity and friction (not in the paper)",
)
