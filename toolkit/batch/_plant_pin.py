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


def row_length(n: int) -> int:
    """The row is the model's key."""
    return NPM


def scratch_length(n: int) -> int:
    """No scratch in the run loop's flat array: Pinocchio keeps its own (the model's pin.Data)."""
    return 0


@njit(cache=False)
def workspace(pm):
    """No scratch for gravity and inverse either."""
    return np.zeros(1)


@njit(cache=False)
def prepare(x, ipm, iws, iq):
    """Nothing: Pinocchio evaluates its own cos, sin."""


def _aba(key, x, iq, ioff, iv, itau, iout):
    m, d, qb, vb, tb = MODELS[key]
    n = vb.shape[0]
    np.add(x[iq : iq + n], x[ioff : ioff + n], out=qb)
    vb[:] = x[iv : iv + n]
    tb[:] = x[itau : itau + n]
    x[iout : iout + n] = pin.aba(m, d, qb, vb, tb)


@njit(cache=False)
def accel(x, ipm, iws, iq, ioff, iv, itau, iout):
    """q'' = ABA(q + off, v, tau) [rad/s^2] (Pinocchio) into x[iout : iout + n], the arguments at
    their offsets in the run loop's flat array x (toolkit/batch/_plant_cf.py's accel)."""
    key = int(x[ipm])
    with objmode():
        _aba(key, x, iq, ioff, iv, itau, iout)


@njit(cache=False)
def gravity(pm, ws, q, out):
    """G(q) [N m] (Pinocchio's computeGeneralizedGravity) into out."""
    key = int(pm[0])
    with objmode():
        m, d, qb, _, _ = MODELS[key]
        qb[:] = q
        out[:] = pin.computeGeneralizedGravity(m, d, qb)


@njit(cache=False)
def inverse(pm, ws, q, v, a, out):
    """RNEA(q, v, a) = M a + C v + G [N m] (Pinocchio) into out."""
    key = int(pm[0])
    with objmode():
        m, d, _, _, _ = MODELS[key]
        out[:] = pin.rnea(m, d, np.array(q), np.array(v), np.array(a))
