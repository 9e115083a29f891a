"""The controller protocol shared by every law (one law per file).

A controller is sampled at t_k with the measured state and the reference, and returns the
torque to hold on [t_k, t_k+1) plus a dict of internal signals for the run record.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numba import njit

from ..spec import extend_joints
from ..spec import keys as _leaf_keys

__all__ = ["Controller", "Law", "ZeroTorque", "LAW", "leaf_names", "col", "pack_params", "step"]

_NUMERIC = ("joint", "scalar", "int", "bool")


def leaf_names(params_cls) -> tuple[str, ...]:
    """The dotted names of a parameter dataclass's numeric leaves, in declaration order: the law's
    columns. Leaf j takes the n columns [j n, (j + 1) n) of the law's row (a scalar repeated per
    joint), so a compiled step reads joint i of leaf j at p[j * n + i] for any number of joints n."""
    return tuple(k for k, info, _ in _leaf_keys(params_cls()) if info.kind in _NUMERIC)


def col(params_cls, name: str) -> int:
    """The leaf index of ``name`` among :func:`leaf_names` (a compile-time constant of a step)."""
    return leaf_names(params_cls).index(name)


def pack_params(params, n: int) -> np.ndarray:
    """A parameter object as its law row (len(leaf_names) * n,) [SI] for n joints; an unset (derived)
    leaf is NaN; a two-joint default on another arm by :func:`toolkit.spec.extend_joints`."""
    out = []
    for _, info, v in _leaf_keys(params):
        if info.kind not in _NUMERIC:
            continue
        if v is None:
            out.extend([np.nan] * n)
        elif isinstance(v, tuple):
            out.extend(extend_joints([float(p.value) for p in v], n))
        else:
            out.extend([float(v.value)] * n)
    return np.array(out, dtype=float)


def step(fn):
    """Decorate a law's control step: compiled (numba), not cached on its own (the run loop that
    calls it is cached under the hash of every source it compiles, toolkit/batch/compile.py).

    The step's signature, for n joints: ``step(p, variant, t, q, dq, e, de, qd, dqd, ddqd, rho, drho,
    ddrho, st, u, sig, want, stop) -> kind``. p: the law's row (:func:`leaf_names`); variant: index into
    ``Law.variants``; t [s]; q, dq, e = q - q_d, de, q_d, q_d', q_d'' (n,) [rad, rad/s, rad/s^2];
    rho, rho', rho'' (n,) the funnel of eq. 8; st: the law's state (in place); writes u (n,) and
    its signals sig (len(Law.signals), n) (those costly to form, such as ||W^||, only where ``want``:
    at a traced sample; ``Law.final(st, n, sig)`` forms them at the end of a run); kind
    (toolkit/physics.py): STEP_TORQUE (u is the torque [N m]), STEP_ACCEL (u is an acceleration
    [rad/s^2] for the controller's inverse model), STEP_PLUS_GRAVITY (the controller's model's G(q)
    is added to u) or STEP_STOP (the law stops the run: stop[0] = the joint, stop[1] = the number
    that decided it)."""
    return njit(cache=False, inline="always")(fn)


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
    build: Callable | None = None
    variant_key: str | None = None
    variants: tuple[str, ...] = ()
    signals: tuple[str, ...] = ()
    summary: str = ""
    uses_funnel: bool = False
    step: Callable | None = None
    state: Callable | None = None
    signal_units: tuple[str, ...] = ()
    finals: tuple[str, ...] = ()
    derive: Callable | None = None
    start_inside: bool = False
    init: Callable | None = None
    final: Callable | None = None
    unpack: Callable | None = None

    def resolve(self, robot, params, variant=None, funnel=None):
        """The law resolved for a run (``build(robot, params, variant, funnel)``; a law without its own
        builder: :class:`Resolved`, its parameters with the derived ones from M_ii(q = 0) of ``robot``,
        the controller's model)."""
        if self.build is not None:
            return self.build(robot, params, variant, funnel)
        return Resolved(self, robot, params, variant)

    def initial_state(self, params, n: int) -> np.ndarray:
        """The law's state vector at t = 0 (``state(params, n)``; empty for a law without state)."""
        return np.zeros(0) if self.state is None else np.asarray(self.state(params, n), dtype=float)

    def variant_index(self, variant: str | None) -> int:
        """Index of ``variant`` in ``variants`` (0: the default, or a law with a single form)."""
        if not self.variants:
            if variant is not None:
                from ..errors import InputError

                raise InputError(f"{self.name} has a single form; got {variant!r}")
            return 0
        v = self.variants[0] if variant is None else variant
        if v not in self.variants:
            from ..errors import InputError

            raise InputError(f"{self.name} {self.variant_key} must be one of {', '.join(self.variants)}, got {v!r}")
        return self.variants.index(v)

    def derived(self, params, M0: np.ndarray) -> dict:
        """{leaf name: (n,) values [SI]} of the leaves left unset, by the law's rule from the
        controller's model's M_ii(q = 0) ``M0`` (n,) [kg m^2] (``derive(params, M0)``)."""
        return {} if self.derive is None else self.derive(params, np.asarray(M0, dtype=float))

    def signal_index(self, name: str) -> int:
        return self.signals.index(name)

    @property
    def default_variant(self) -> str | None:
        return self.variants[0] if self.variants else None


@runtime_checkable
class Controller(Protocol):
    """A law resolved for a run (what ``Law.build`` returns): its parameters with the derived ones
    (M_n from the controller's model, PD gains by their rule) for the record. The control step
    itself is the law's compiled ``step``, run by the engines' loop. name: the law's name;
    signal_names: the signals the run records (a subset of ``Law.signals``)."""

    name: str
    signal_names: tuple[str, ...]

    def describe(self) -> dict:
        """{"name", "parameters": {name: {"value", "unit", "source"}}} for the record's meta."""


class Resolved:
    """A law resolved for the record without a class of its own: its parameters (with provenance)
    and those its ``derive`` rule fills in from the controller's model's M_ii(q = 0)."""

    def __init__(self, law: Law, robot, params, variant=None):
        import pinocchio as pin

        from ..spec import to_dict

        self.name, self.signal_names, self.params = law.name, law.signals, params
        m = robot.model
        M0 = np.diag(pin.crba(m, m.createData(), pin.neutral(m)))
        self._derived = {k: np.asarray(v).tolist() for k, v in law.derived(params, M0).items()}
        self._dict = to_dict(params)
        if law.variant_key is not None:
            self._variant = (law.variant_key, law.variants[law.variant_index(variant)])
        else:
            self._variant = None

    def describe(self) -> dict:
        rule = "derived by the law's rule from M_ii(q = 0) of the controller's model"
        params = self._dict | {k: {"value": v, "unit": "", "source": rule} for k, v in self._derived.items()}
        out = {"name": self.name, "parameters": params}
        if self._variant is not None:
            out[self._variant[0]] = self._variant[1]
        return out


@dataclass(frozen=True)
class NoParams:
    """A law without parameters."""


class ZeroTorque:
    """u = 0 (the arm falls under gravity and friction)."""

    name = "zero"
    signal_names: tuple[str, ...] = ()

    def __init__(self, n: int = 2):
        self._u = np.zeros(n)

    def describe(self) -> dict:
        return {"name": self.name, "parameters": {}}


@njit(cache=False)
def no_state(st0, n):
    """The working state of a law without one: its state vector."""
    return st0


@njit(cache=False)
def no_final(st, n, sig):
    """A law whose signals need nothing at the end of a run."""
    return


@step
def _zero_step(p, variant, t, q, dq, e, de, qd, dqd, ddqd, rho, drho, ddrho, st, u, sig, want, stop):
    for i in range(q.shape[0]):
        u[i] = 0.0
    return 0  # STEP_TORQUE


LAW = Law(
    name="zero",
    params=NoParams,
    build=lambda robot, params, variant, funnel: ZeroTorque(robot.model.nv),
    summary="u = 0: the arm falls under gravity and friction (not in the paper)",
    step=_zero_step,
)
