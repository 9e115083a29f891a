"""Stiff reference integration of a run record's inputs (scipy ``solve_ivp``, Radau).

Replays the held torques ``u`` and disturbances ``tau_dist`` of a record through the full
ODE of :meth:`toolkit.plant.Plant.rhs` (q, dq and the bristle state z all integrated by
Radau), restarted at every sample so that the zero-order hold is exact.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .plant import Plant
from .record import RunRecord

__all__ = ["replay_reference"]


def replay_reference(
    plant: Plant, record: RunRecord, steps: int | None = None, rtol: float = 1e-10, atol: float = 1e-12
) -> np.ndarray:
    """States x_k = (q, dq, z) (steps+1, 3n) at the record's sample times, from its initial
    state, by Radau with the given tolerances."""
    K = record.steps if steps is None else min(steps, record.steps)
    x = np.concatenate([record.q[0], record.dq[0], record.z[0]])
    out = np.empty((K + 1, x.size))
    out[0] = x
    for k in range(K):
        u, d = record.u[k], record.tau_dist[k]
        sol = solve_ivp(
            lambda _t, y, u=u, d=d: plant.rhs(y, u, d),
            (record.t[k], record.t[k + 1]),
            x,
            method="Radau",
            rtol=rtol,
            atol=atol,
        )
        if not sol.success:
            raise RuntimeError(f"Radau failed at t = {record.t[k]}: {sol.message}")
        x = sol.y[:, -1]
        out[k + 1] = x
    return out
