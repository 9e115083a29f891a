"""The compiled plant of any serial chain of 1 to 12 revolute joints: forward dynamics, inverse
dynamics and generalized gravity of a fixed-base arm, with Featherstone's recursive algorithms
written out for numba, so that a run loop solves the rigid bodies without Pinocchio.

Spatial algebra (Featherstone, *Rigid Body Dynamics Algorithms*, 2008): a motion vector is
[angular; linear] = [w; v] with v the velocity of the frame's origin, a force vector [moment about
the origin; force] = [n; f], both in the coordinates of the body's own frame. The rigid-body
inertia about a frame's origin is given by the mass m [kg], the first moment h = m c [kg m] (c the
centre of mass [m]) and the rotational inertia about the origin J = I_c + m (|c|^2 1 - c c^T)
[kg m^2]: I [w; v] = [J w + h x v; m v - h x w].

Every joint frame is turned, once in :func:`chain_row`, so that its axis is its z axis: the
joint's transform is then a rotation Rz(q) and its motion subspace S = [e_z; 0]. Gravity enters
as an acceleration -g of the base (the world frame).

The row of constants pm (float64, length :func:`row_length` (n) = NHEAD + NJOINT n):

====================  ==========================================================================
pm[0]                 n, the number of joints
pm[1:4]               gravity g in the world frame [m/s^2] (a caller may write another one)
pm[4 + 22 i + 0:9]    R, joint i's frame (z = its axis) in its parent's at q = 0, row-major
pm[4 + 22 i + 9:12]   p, the origin of joint i's frame in its parent's frame [m]
pm[4 + 22 i + 12]     m, the mass of body i [kg]
pm[4 + 22 i + 13:16]  h = m c, its first moment about joint i's origin, in its frame [kg m]
pm[4 + 22 i + 16:22]  J, its rotational inertia about that origin: xx, xy, xz, yy, yz, zz [kg m^2]
====================  ==========================================================================

Body i is what joint i carries (the links, fixed or locked, that Pinocchio folded into it); the
parent of joint 0 is the world, of joint i > 0 joint i - 1. q [rad], v [rad/s], q'' [rad/s^2],
tau [N m].

The functions the run loop calls (compiled into each generated loop, not cached on their own):
``workspace(pm)`` the scratch array the others use (allocated once per run);
``accel(pm, ws, q, v, tau, out)`` q'' = M(q)^-1 (tau - C(q, v) v - G(q)) (RNEA for the bias,
CRBA for M, Cholesky); ``gravity(pm, ws, q, out)`` G(q); ``inverse(pm, ws, q, v, a, out)``
M a + C v + G (RNEA). None allocates.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numba import njit

from ..chain import MAX_CHAIN_DOF
from ..errors import InputError

__all__ = [
    "NHEAD",
    "NJOINT",
    "accel",
    "chain_eval",
    "chain_row",
    "gravity",
    "inverse",
    "row_length",
    "workspace",
]

NHEAD = 4  # n and gravity (3)
NJOINT = 22  # constants of one joint: R (9), p (3), m, h (3), J (6)
NWORK = 22  # scratch of one joint in the workspace: Q (9), body force (6), bias (1), spare (6)

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def row_length(n: int) -> int:
    """Length of pm for a chain of n joints: NHEAD + NJOINT n."""
    return NHEAD + NJOINT * int(n)


# ---------------------------------------------------------------------------------------------
# The row of constants, from a Pinocchio model


def _axis(model: pin.Model, j: int) -> np.ndarray | None:
    """Unit axis of joint j in its own frame, or None if it is no 1-DoF revolute joint."""
    kind = model.joints[j].shortname()
    for prefix in ("JointModelR", "JointModelRUB"):
        tail = kind[len(prefix) :]
        if kind.startswith(prefix) and tail in _AXES:
            return np.array(_AXES[tail])
    if kind in ("JointModelRevoluteUnaligned", "JointModelRevoluteUnboundedUnaligned"):
        axis = np.array(model.joints[j].extract().axis, dtype=float)
        return axis / np.linalg.norm(axis)
    return None


def _z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation A [3x3] with A e_z = axis (columns u, axis x u, axis: right-handed)."""
    u = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    return np.column_stack((u, np.cross(axis, u), axis))


def _refuse(model: pin.Model, j: int) -> None:
    """Raise InputError unless joint j is a 1-DoF revolute joint whose parent is joint j - 1."""
    name, kind = model.names[j], model.joints[j].shortname()
    if kind == "JointModelFreeFlyer":
        raise InputError(f"joint '{name}' is a free-flyer (a floating base, 6 DoF); the chain plant serves fixed-base arms")
    if kind.startswith("JointModelP"):
        raise InputError(f"joint '{name}' is prismatic (a length [m], not an angle [rad]); the chain plant needs revolute joints")
    if _axis(model, j) is None:
        raise InputError(f"joint '{name}' is {kind} ({model.joints[j].nv} DoF), not a 1-DoF revolute joint")
    if model.parents[j] != j - 1:
        parent = model.names[model.parents[j]]
        raise InputError(
            f"a tree with branches, not a serial chain: joint '{name}' hangs from '{parent}', not from the joint before it"
        )


def chain_row(model: pin.Model) -> np.ndarray:
    """The row of constants pm (module docstring) of a Pinocchio model whose joints are 1 to
    MAX_CHAIN_DOF 1-DoF revolute joints (RX, RY, RZ, RevoluteUnaligned, and their unbounded
    forms RUBX, RUBY, RUBZ, RevoluteUnboundedUnaligned, whose (cos, sin) pair the plant takes as
    the angle q [rad]) forming one serial chain. Reads model.jointPlacements, model.inertias
    (what Pinocchio folded in from fixed and locked links included) and model.gravity [m/s^2].
    Raises :class:`InputError` (one line) on anything else: a free-flyer, a prismatic or
    multi-DoF joint, a branched tree, too many joints, an angular gravity, a non-finite constant.
    """
    n = model.njoints - 1
    for j in range(1, model.njoints):
        _refuse(model, j)
    if not 1 <= n <= MAX_CHAIN_DOF:
        raise InputError(f"a chain of {n} joints; the chain plant serves 1 to {MAX_CHAIN_DOF}")
    g = model.gravity
    if np.any(g.angular != 0.0):
        raise InputError("model.gravity has an angular part; gravity is a linear acceleration [m/s^2]")
    pm = np.zeros(row_length(n))
    pm[0] = n
    pm[1:4] = g.linear
    turn_parent = np.eye(3)
    for i in range(n):
        j = i + 1
        turn = _z_to(_axis(model, j))
        X, Y = model.jointPlacements[j], model.inertias[j]
        R = turn_parent.T @ X.rotation @ turn
        p = turn_parent.T @ X.translation
        m = float(Y.mass)
        c = turn.T @ Y.lever
        J = turn.T @ Y.inertia @ turn + m * (c @ c * np.eye(3) - np.outer(c, c))
        b = NHEAD + NJOINT * i
        pm[b : b + 9] = R.ravel()
        pm[b + 9 : b + 12] = p
        pm[b + 12] = m
        pm[b + 13 : b + 16] = m * c
        pm[b + 16 : b + 22] = J[0, 0], J[0, 1], J[0, 2], J[1, 1], J[1, 2], J[2, 2]
        turn_parent = turn
    if not np.all(np.isfinite(pm)):
        raise InputError("the model has a non-finite placement, inertia or gravity")
    return pm


# ---------------------------------------------------------------------------------------------
# 3-vector algebra on tuples (kept in registers by numba)


@njit(cache=False)
def _cross(a, b):
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


@njit(cache=False)
def _mul(Q, x):
    """Q x, Q a row-major 3x3 9-tuple."""
    return (
        Q[0] * x[0] + Q[1] * x[1] + Q[2] * x[2],
        Q[3] * x[0] + Q[4] * x[1] + Q[5] * x[2],
        Q[6] * x[0] + Q[7] * x[1] + Q[8] * x[2],
    )


@njit(cache=False)
def _tmul(Q, x):
    """Q^T x."""
    return (
        Q[0] * x[0] + Q[3] * x[1] + Q[6] * x[2],
        Q[1] * x[0] + Q[4] * x[1] + Q[7] * x[2],
        Q[2] * x[0] + Q[5] * x[1] + Q[8] * x[2],
    )


@njit(cache=False)
def _sym(J, x):
    """J x, J symmetric as (xx, xy, xz, yy, yz, zz)."""
    return (
        J[0] * x[0] + J[1] * x[1] + J[2] * x[2],
        J[1] * x[0] + J[3] * x[1] + J[4] * x[2],
        J[2] * x[0] + J[4] * x[1] + J[5] * x[2],
    )


@njit(cache=False)
def _add(a, b):
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


@njit(cache=False)
def _sub(a, b):
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


@njit(cache=False)
def _rotation(pm, i, qi):
    """Q = R Rz(qi): joint i's frame in its parent's [9-tuple, row-major]."""
    b = NHEAD + NJOINT * i
    c, s = math.cos(qi), math.sin(qi)
    r0, r1, r3, r4, r6, r7 = pm[b], pm[b + 1], pm[b + 3], pm[b + 4], pm[b + 6], pm[b + 7]
    return (
        c * r0 + s * r1, c * r1 - s * r0, pm[b + 2],
        c * r3 + s * r4, c * r4 - s * r3, pm[b + 5],
        c * r6 + s * r7, c * r7 - s * r6, pm[b + 8],
    )  # fmt: skip


@njit(cache=False)
def _load_q(ws, i):
    k = NWORK * i
    return (ws[k], ws[k + 1], ws[k + 2], ws[k + 3], ws[k + 4], ws[k + 5], ws[k + 6], ws[k + 7], ws[k + 8])


@njit(cache=False)
def _store_q(ws, i, Q):
    k = NWORK * i
    for r in range(9):
        ws[k + r] = Q[r]


@njit(cache=False)
def _vec(pm, k):
    return pm[k], pm[k + 1], pm[k + 2]


# ---------------------------------------------------------------------------------------------
# The algorithms


@njit(cache=False)
def workspace(pm):
    """Scratch of accel, gravity and inverse for the chain of pm: NWORK n + n^2 + n floats
    (per joint: its rotation Q, the force on its body; the mass matrix; the bias)."""
    n = int(pm[0])
    return np.zeros(NWORK * n + n * n + n)


@njit(cache=False)
def _rnea(pm, ws, q, v, a, with_a, out):
    """Featherstone's recursive Newton-Euler algorithm: out[:] = M a + C v + G [N m]; with_a False
    takes a = 0 (a is then not read), giving C v + G. Leaves each joint's rotation Q in ws."""
    n = int(pm[0])
    # the body's spatial velocity [w; u] and acceleration [al; ac], in its frame; the base's: 0 and
    # [0; -g] (gravity as an acceleration of the base)
    w, u, al = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    ac = (-pm[1], -pm[2], -pm[3])
    for i in range(n):
        b = NHEAD + NJOINT * i
        Q = _rotation(pm, i, q[i])
        _store_q(ws, i, Q)
        p = _vec(pm, b + 9)
        qd = v[i]
        qdd = a[i] if with_a else 0.0
        u = _tmul(Q, _add(u, _cross(w, p)))
        ac = _tmul(Q, _add(ac, _cross(al, p)))
        al = _tmul(Q, al)
        w = _tmul(Q, w)
        w = (w[0], w[1], w[2] + qd)
        al = (al[0] + w[1] * qd, al[1] - w[0] * qd, al[2] + qdd)  # + w x e_z qd + e_z qdd
        ac = (ac[0] + u[1] * qd, ac[1] - u[0] * qd, ac[2])  # + u x e_z qd
        m, h, J = pm[b + 12], _vec(pm, b + 13), (pm[b + 16], pm[b + 17], pm[b + 18], pm[b + 19], pm[b + 20], pm[b + 21])
        L = _add(_sym(J, w), _cross(h, u))  # angular momentum about the origin [kg m^2/s]
        P = _sub((m * u[0], m * u[1], m * u[2]), _cross(h, w))  # linear momentum [kg m/s]
        tn = _add(_add(_sym(J, al), _cross(h, ac)), _add(_cross(w, L), _cross(u, P)))
        tf = _add(_sub((m * ac[0], m * ac[1], m * ac[2]), _cross(h, al)), _cross(w, P))
        k = NWORK * i + 9
        ws[k], ws[k + 1], ws[k + 2], ws[k + 3], ws[k + 4], ws[k + 5] = tn[0], tn[1], tn[2], tf[0], tf[1], tf[2]
    _backward(pm, ws, n, out)


@njit(cache=False)
def _backward(pm, ws, n, out):
    """The backward pass of the RNEA: the force each joint transmits, tip to base, from the body
    forces in ws; out[i] its z moment [N m]."""
    cn = (0.0, 0.0, 0.0)  # force from the child, in this body's frame: moment [N m] and force [N]
    cf = (0.0, 0.0, 0.0)
    for i in range(n - 1, -1, -1):
        k = NWORK * i + 9
        tn = (ws[k] + cn[0], ws[k + 1] + cn[1], ws[k + 2] + cn[2])
        tf = (ws[k + 3] + cf[0], ws[k + 4] + cf[1], ws[k + 5] + cf[2])
        out[i] = tn[2]
        Q = _load_q(ws, i)
        cf = _mul(Q, tf)
        cn = _add(_mul(Q, tn), _cross(_vec(pm, NHEAD + NJOINT * i + 9), cf))


@njit(cache=False)
def gravity(pm, ws, q, out):
    """G(q) [N m] into out: the RNEA at rest (v = 0, q'' = 0), where only the acceleration -g of
    the base travels outwards and each body bears (h x a, m a)."""
    n = int(pm[0])
    ac = (-pm[1], -pm[2], -pm[3])
    for i in range(n):
        b = NHEAD + NJOINT * i
        Q = _rotation(pm, i, q[i])
        _store_q(ws, i, Q)
        ac = _tmul(Q, ac)
        m, h = pm[b + 12], _vec(pm, b + 13)
        tn = _cross(h, ac)
        k = NWORK * i + 9
        ws[k], ws[k + 1], ws[k + 2] = tn[0], tn[1], tn[2]
        ws[k + 3], ws[k + 4], ws[k + 5] = m * ac[0], m * ac[1], m * ac[2]
    _backward(pm, ws, n, out)


@njit(cache=False)
def inverse(pm, ws, q, v, a, out):
    """Inverse dynamics out[:] = M(q) a + C(q, v) v + G(q) [N m] (RNEA)."""
    _rnea(pm, ws, q, v, a, True, out)


@njit(cache=False)
def _crba(pm, ws, n, M):
    """Featherstone's composite-rigid-body algorithm: the lower triangle and diagonal of M(q)
    [kg m^2] into M (n x n), from the rotations Q the RNEA left in ws. The composite inertia of
    bodies i..n-1 (m, h, J about joint i's origin) is carried from the tip inwards; its column
    F = I_c S is carried back to each joint j < i, whose z moment is M[i, j]."""
    m, h = 0.0, (0.0, 0.0, 0.0)
    J = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(n - 1, -1, -1):
        b = NHEAD + NJOINT * i
        m += pm[b + 12]
        h = _add(h, _vec(pm, b + 13))
        J = (J[0] + pm[b + 16], J[1] + pm[b + 17], J[2] + pm[b + 18],
             J[3] + pm[b + 19], J[4] + pm[b + 20], J[5] + pm[b + 21])  # fmt: skip
        M[i, i] = J[5]
        fn = (J[2], J[4], J[5])  # I_c [e_z; 0] = [J e_z; -h x e_z]
        ff = (-h[1], h[0], 0.0)
        for j in range(i, 0, -1):  # carry the column to joint j - 1
            Q = _load_q(ws, j)
            ff = _mul(Q, ff)
            fn = _add(_mul(Q, fn), _cross(_vec(pm, NHEAD + NJOINT * j + 9), ff))
            M[i, j - 1] = fn[2]
        if i > 0:  # the composite inertia in the parent's frame, about the parent's origin
            Q = _load_q(ws, i)
            p = _vec(pm, b + 9)
            hr = _mul(Q, h)
            h = (hr[0] + m * p[0], hr[1] + m * p[1], hr[2] + m * p[2])
            J = _shifted(_rotated(Q, J), hr, h, p)


@njit(cache=False)
def _rotated(Q, J):
    """Q J Q^T of a symmetric J (xx, xy, xz, yy, yz, zz)."""
    c0 = _sym(J, (Q[0], Q[1], Q[2]))  # J Q^T, column by column
    c1 = _sym(J, (Q[3], Q[4], Q[5]))
    c2 = _sym(J, (Q[6], Q[7], Q[8]))
    return (
        Q[0] * c0[0] + Q[1] * c0[1] + Q[2] * c0[2],
        Q[0] * c1[0] + Q[1] * c1[1] + Q[2] * c1[2],
        Q[0] * c2[0] + Q[1] * c2[1] + Q[2] * c2[2],
        Q[3] * c1[0] + Q[4] * c1[1] + Q[5] * c1[2],
        Q[3] * c2[0] + Q[4] * c2[1] + Q[5] * c2[2],
        Q[6] * c2[0] + Q[7] * c2[1] + Q[8] * c2[2],
    )


@njit(cache=False)
def _shifted(J, hr, h, p):
    """Rotational inertia about a point shifted by -p: J - [hr]x[p]x - [p]x[h]x, with hr the first
    moment about the old point and h = hr + m p the one about the new (parallel-axis theorem)."""
    # [a]x[b]x = b a^T - (a . b) 1
    ab, pb = hr[0] * p[0] + hr[1] * p[1] + hr[2] * p[2], p[0] * h[0] + p[1] * h[1] + p[2] * h[2]
    d = ab + pb
    return (
        J[0] - p[0] * hr[0] - h[0] * p[0] + d,
        J[1] - p[0] * hr[1] - h[0] * p[1],
        J[2] - p[0] * hr[2] - h[0] * p[2],
        J[3] - p[1] * hr[1] - h[1] * p[1] + d,
        J[4] - p[1] * hr[2] - h[1] * p[2],
        J[5] - p[2] * hr[2] - h[2] * p[2] + d,
    )


@njit(cache=False)
def accel(pm, ws, q, v, tau, out):
    """Forward dynamics out[:] = q'' = M(q)^-1 (tau - C(q, v) v - G(q)) [rad/s^2]: the bias
    C v + G by the RNEA, M by the CRBA, the solve by Cholesky (M = L L^T, in place in ws)."""
    n = int(pm[0])
    _rnea(pm, ws, q, v, v, False, out)
    M = ws[NWORK * n : NWORK * n + n * n].reshape((n, n))
    _crba(pm, ws, n, M)
    for j in range(n):  # Cholesky: L in the lower triangle of M
        d = M[j, j]
        for k in range(j):
            d -= M[j, k] * M[j, k]
        d = math.sqrt(d)
        M[j, j] = d
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s / d
    for i in range(n):  # L y = tau - bias
        s = tau[i] - out[i]
        for k in range(i):
            s -= M[i, k] * out[k]
        out[i] = s / M[i, i]
    for i in range(n - 1, -1, -1):  # L^T q'' = y
        s = out[i]
        for k in range(i + 1, n):
            s -= M[k, i] * out[k]
        out[i] = s / M[i, i]


@njit(cache=True)
def chain_eval(pm, q, v):
    """For checks against Pinocchio: (M (N, n, n) [kg m^2], C v + G (N, n) [N m], G (N, n) [N m])
    at the N states q [rad], v [rad/s] (N, n)."""
    n, N = int(pm[0]), q.shape[0]
    ws = workspace(pm)
    M = np.empty((N, n, n))
    nle = np.empty((N, n))
    G = np.empty((N, n))
    for s in range(N):
        _rnea(pm, ws, q[s], v[s], v[s], False, nle[s])
        Ms = M[s]
        _crba(pm, ws, n, Ms)
        for i in range(n):
            for j in range(i):
                Ms[j, i] = Ms[i, j]
        gravity(pm, ws, q[s], G[s])
    return M, nle, G
