"""The reference plant: Pinocchio's ABA (and RNEA, generalized gravity) called from the compiled run
loop through numba's object mode, so that the reference path runs the same loop, laws, friction,
RK4, funnel and metrics as the batch kernels and differs from them only in the rigid-body solve.

Same interface as toolkit/batch/_plant_cf.py. pm: (1,) the key of the model in :data:`MODELS`
(registered by :func:`register`).
Not cached on its own: compiled into each run loop.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numba import njit, objmode

NPM = 1
MODELS: dict[int, tuple] = {}  # key -> (pin.Model, pin.Data, q, v, tau buffers)


def register(model: pin.Model) -> int:
    """Register a model for the reference plant; returns its key (a float column of pm)."""
    key = id(model)
    if key not in MODELS:
        MODELS[key] = (model, model.createData(), np.zeros(model.nq), np.zeros(model.nv), np.zeros(model.nv))
    return key


def unregister(key: int) -> None:
    MODELS.pop(key, None)


@njit(cache=False)
def prepare(pm, q0, q1):
    """q itself (Pinocchio evaluates its own cos, sin), as the 4-tuple of the interface."""
    return q0, q1, 0.0, 0.0


@njit(cache=False)
def turned(cs0, q0, q1, d0, d1):
    """q + d, as the 4-tuple of the interface."""
    return q0 + d0, q1 + d1, 0.0, 0.0


def _aba(key, q0, q1, v0, v1, t0, t1):
    m, d, qb, vb, tb = MODELS[key]
    qb[0], qb[1], vb[0], vb[1], tb[0], tb[1] = q0, q1, v0, v1, t0, t1
    a = pin.aba(m, d, qb, vb, tb)
    return float(a[0]), float(a[1])


@njit(cache=False)
def accel(pm, cs, v0, v1, t0, t1):
    """q'' = ABA(q, v, tau) [rad/s^2] (Pinocchio)."""
    key = int(pm[0])
    q0, q1 = cs[0], cs[1]
    with objmode(a0="float64", a1="float64"):
        a0, a1 = _aba(key, q0, q1, v0, v1, t0, t1)
    return a0, a1


@njit(cache=False)
def gravity(pm, q, out):
    """G(q) [N m] (Pinocchio's computeGeneralizedGravity) into out."""
    key = int(pm[0])
    with objmode():
        m, d, qb, _, _ = MODELS[key]
        qb[:] = q
        out[:] = pin.computeGeneralizedGravity(m, d, qb)


@njit(cache=False)
def inverse(pm, q, v, a, out):
    """RNEA(q, v, a) = M a + C v + G [N m] (Pinocchio) into out."""
    key = int(pm[0])
    with objmode():
        m, d, _, _, _ = MODELS[key]
        out[:] = pin.rnea(m, d, np.array(q), np.array(v), np.array(a))
