"""The plant's physics and the run's signals, once, as compiled (numba) functions that both engines
run: LuGre's exact bristle step (toolkit.friction), the refinement rule (toolkit.plant), the
funnel of eq. 8, the sinusoidal reference and disturbance, and the stop reasons.

The bristle step, on the RK4 stages' path, is compiled into the run loop of each (law, plant) pair
(``cache=False``: the loop's cache is keyed by the hash of every source it compiles,
toolkit/batch/compile.py, so an edit here is always seen). The others call nothing outside this
file, so numba's own cache (keyed by this file's stamp) is safe for them (``cache=True``): they
compile once, not once per law.

Units: SI throughout (rad, rad/s, N m, s).
"""

from __future__ import annotations

import math

from numba import njit

# -- stop reasons: one enumeration for both engines (words in toolkit.batch.stops) ----------------
STOP_NONE = 0
STOP_FUNNEL = 1  # the law stopped: its barrier is meaningless outside the funnel
STOP_TORQUE = 2  # a non-finite torque from the law
STOP_STATE = 3  # a non-finite plant state
STOP_INITIAL = 4  # the start is outside the funnel (refused, not run)
STOP_INTERRUPTED = 5  # Ctrl-C or SIGTERM

# -- what a law's step returns -----------------------------------------------------------------------
STEP_TORQUE = 0  # u holds the torque [N m]
STEP_STOP = 1  # the law stops the run here (STOP_FUNNEL); stop_joint / stop_value say why
STEP_ACCEL = 2  # u holds an acceleration [rad/s^2] for the controller's inverse model (computed torque)
STEP_PLUS_GRAVITY = 3  # u holds a torque [N m] to which the controller's model's G(q) is added


INTERRUPT = [0]
"""Set to 1 by the flag-only signal handlers of toolkit.batch.compile.catching_signals."""


def poll_interrupt() -> int:
    """1 if Ctrl-C or SIGTERM arrived (Python runs its pending signal handlers while this runs;
    called from the run loop in object mode every ``poll`` steps)."""
    return INTERRUPT[0]


@njit(cache=False)
def bristle(Fs, Fc, vs, s0, s1, v, z0, h):
    """(mean bristle torque over the step [N m], z at its end [rad]) at a frozen rate v [rad/s]:
    z' = v - a z, a = s0 |v| / g(v), solved exactly (toolkit.plant, step 1)."""
    x2 = (v / vs) ** 2
    # exp(-x2) is exactly 0.0 beyond 746 (below the smallest subnormal): skip the slow underflow path
    a = s0 * abs(v) / (Fc + (Fs - Fc) * (math.exp(-x2) if x2 < 746.0 else 0.0))
    ah = a * h
    if ah < 1e-9:
        z1 = z0 + v * h
        zm = z0 + 0.5 * v * h
    else:
        zss = v / a
        e = math.exp(-ah)
        z1 = zss + (z0 - zss) * e
        zm = zss + (z0 - zss) * (1.0 - e) / ah
    return s0 * zm + s1 * (z1 - z0) / h, z1


@njit(cache=True)
def funnel(r0, rss, al, ex):
    """(rho, rho', rho'') of eq. 8, rho(t) = (rho_0 - rho_ss) exp(-alpha t) + rho_ss [rad, rad/s,
    rad/s^2], from ex = exp(-alpha t) (computed once for joints that share alpha)."""
    return (r0 - rss) * ex + rss, -al * (r0 - rss) * ex, al * al * (r0 - rss) * ex


@njit(cache=True)
def sine(offset, A, w, t):
    """(q_d, q_d', q_d'') of q_d = offset + A sin(w t) [rad, rad/s, rad/s^2]."""
    sn, cs = math.sin(w * t), math.cos(w * t)
    return offset + A * sn, A * w * cs, -A * (w * w) * sn


@njit(cache=True)
def sgn(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(cache=True)
def sig(x, a):
    """|x|^a sign(x)."""
    return abs(x) ** a * sgn(x)
