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

The row of constants pm (float64, length :func:`row_length` (n) = NHEAD + NJOINT n, at most
:data:`NPM`; a longer array, padded with anything, is read the same):

====================  ==========================================================================
pm[0]                 n, the number of joints
pm[1:4]               gravity g in the world frame [m/s^2] (a caller may write another one)
pm[4 + 23 i + 0:9]    R, joint i's frame (z = its axis) in its parent's at q = 0, row-major
pm[4 + 23 i + 9:12]   p, the origin of joint i's frame in its parent's frame [m]
pm[4 + 23 i + 12]     m, the mass of body i [kg]
pm[4 + 23 i + 13:16]  h = m c, its first moment about joint i's origin, in its frame [kg m]
pm[4 + 23 i + 16:22]  J, its rotational inertia about that origin: xx, xy, xz, yy, yz, zz [kg m^2]
pm[4 + 23 i + 22]     the joint's armature (rotor inertia seen at the joint, Pinocchio's
                      model.armature) [kg m^2], added to M[i, i]
====================  ==========================================================================

Body i is what joint i carries (the links, fixed or locked, that Pinocchio folded into it); the
parent of joint 0 is the world, of joint i > 0 joint i - 1. q [rad], v [rad/s], q'' [rad/s^2],
tau [N m].

The functions the run loop calls (compiled into each generated loop, not cached on their own):
``workspace(pm)`` the scratch array the others use (allocated once per run);
``aba(pm, ws, q, v, tau, out)`` q'' = M(q)^-1 (tau - C(q, v) v - G(q)) (the articulated-body
algorithm, ABA; the run loop's ``accel`` and ``prepare`` call it on its flat array,
toolkit/batch/_loop.py); ``gravity(pm, ws, q, out)`` G(q); ``inverse(pm, ws, q, v, a, out)``
M a + C v + G (the recursive Newton-Euler algorithm, RNEA). None allocates; out may be the same
array as tau (accel) or a (inverse): each reads its inputs before it writes out. The ABA measured
faster than RNEA + CRBA + Cholesky at every n from 2 to 12, by 4 % (n = 6, 7) to 25 % (n = 2)
(analyses/bench_chain.py). For checks, :func:`chain_eval` gives M (by the composite-rigid-body
algorithm, CRBA), C v + G and G at many states.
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
    "NPM",
    "aba",
    "accel",
    "chain_eval",
    "chain_row",
    "gravity",
    "inverse",
    "row_length",
    "workspace",
]

NHEAD = 4  # n and gravity (3)
NJOINT = 23  # constants of one joint: R (9), p (3), m, h (3), J (6), armature
NWORK = 50  # scratch of one joint in the workspace: Q (9), then the RNEA's body force (6) and armature
# moment (1), or the ABA's slots (41)

_REVOLUTE = (
    "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
    "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned",
)  # fmt: skip


def row_length(n: int) -> int:
    """Length of pm for a chain of n joints: NHEAD + NJOINT n."""
    return NHEAD + NJOINT * int(n)


NPM = row_length(MAX_CHAIN_DOF)
"""The longest row (MAX_CHAIN_DOF joints): the width of a matrix of rows of chains of any n (a row
of a shorter chain padded with zeros; every function reads n from pm[0] and only its n joints)."""


# ---------------------------------------------------------------------------------------------
# The row of constants, from a Pinocchio model


def _axes(model: pin.Model) -> list[np.ndarray]:
    """Unit axis of each joint in its own frame (the angular part of its motion subspace S,
    Pinocchio's [linear; angular] order), the universe's first (unused)."""
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    out = [np.zeros(3)]
    for j in range(1, model.njoints):
        w = np.asarray(data.joints[j].S, dtype=float).reshape(6)[3:]
        out.append(w / np.linalg.norm(w))
    return out


def _z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation A [3x3] with A e_z = axis (columns u, axis x u, axis: right-handed)."""
    u = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    return np.column_stack((u, np.cross(axis, u), axis))


def _refuse(model: pin.Model, j: int) -> None:
    """Raise InputError unless joint j is a 1-DoF revolute joint whose parent is joint j - 1."""
    name, kind = model.names[j], model.joints[j].shortname()
    if kind == "JointModelFreeFlyer":
        raise InputError(f"joint '{name}' is a free-flyer (a floating base, 6 DoF); the plant serves fixed-base arms")
    if kind.startswith("JointModelP"):
        raise InputError(f"joint '{name}' is prismatic (a length [m], not an angle [rad]), not revolute")
    if kind not in _REVOLUTE:
        raise InputError(f"joint '{name}' is {kind} ({model.joints[j].nv} DoF), not a 1-DoF revolute joint")
    if model.parents[j] != j - 1:
        parent = model.names[model.parents[j]]
        raise InputError(
            f"a tree with branches, not a serial chain: joint '{name}' hangs from '{parent}', not the joint before it"
        )


def chain_row(model: pin.Model) -> np.ndarray:
    """The row of constants pm (module docstring) of a Pinocchio model whose joints are 1 to
    MAX_CHAIN_DOF 1-DoF revolute joints (RX, RY, RZ, RevoluteUnaligned, and their unbounded
    forms RUBX, RUBY, RUBZ, RevoluteUnboundedUnaligned, whose (cos, sin) pair the plant takes as
    the angle q [rad]) forming one serial chain. Reads model.jointPlacements, model.inertias
    (what Pinocchio folded in from fixed and locked links included), model.armature and
    model.gravity [m/s^2].
    Raises :class:`InputError` (one line) on anything else: a free-flyer, a prismatic or
    multi-DoF joint, a branched tree, too many joints, an angular gravity, a non-finite constant.
    """
    n = model.njoints - 1
    for j in range(1, model.njoints):
        _refuse(model, j)
    if not 1 <= n <= MAX_CHAIN_DOF:
        raise InputError(f"a chain of {n} joints; the chain plant serves 1 to {MAX_CHAIN_DOF}")
    axes = _axes(model)
    g = model.gravity
    if np.any(g.angular != 0.0):
        raise InputError("model.gravity has an angular part; gravity is a linear acceleration [m/s^2]")
    pm = np.zeros(row_length(n))
    pm[0] = n
    pm[1:4] = g.linear
    turn_parent = np.eye(3)
    for i in range(n):
        j = i + 1
        turn = _z_to(axes[j])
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
        pm[b + 22] = model.armature[model.joints[j].idx_v]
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
def _load3(ws, k):
    return ws[k], ws[k + 1], ws[k + 2]


@njit(cache=False)
def _load6(ws, k):
    return ws[k], ws[k + 1], ws[k + 2], ws[k + 3], ws[k + 4], ws[k + 5]


@njit(cache=False)
def _load9(ws, k):
    return ws[k], ws[k + 1], ws[k + 2], ws[k + 3], ws[k + 4], ws[k + 5], ws[k + 6], ws[k + 7], ws[k + 8]


@njit(cache=False)
def _put(ws, k, x, add):
    """ws[k : k + len(x)] = x (add: +=)."""
    for r in range(len(x)):
        ws[k + r] = ws[k + r] + x[r] if add else x[r]


@njit(cache=False)
def _vec(pm, k):
    return pm[k], pm[k + 1], pm[k + 2]


# ---------------------------------------------------------------------------------------------
# The algorithms


@njit(cache=False)
def workspace(pm):
    """Scratch of accel, gravity and inverse for the chain of pm: NWORK floats a joint (its
    rotation Q, then what the RNEA or the ABA keeps of its body between passes)."""
    return np.zeros(NWORK * int(pm[0]))


@njit(cache=False)
def _rnea(pm, ws, q, v, a, with_a, out):
    """Featherstone's recursive Newton-Euler algorithm: out[:] = M a + C v + G [N m] (the
    armature's moment included); with_a False takes a = 0 (a is then not read), giving C v + G.
    Leaves each joint's rotation Q in ws."""
    n = int(pm[0])
    # the body's spatial velocity [w; u] and acceleration [al; ac], in its frame; the base's: 0 and
    # [0; -g] (gravity as an acceleration of the base)
    w, u, al = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    ac = (-pm[1], -pm[2], -pm[3])
    for i in range(n):
        b = NHEAD + NJOINT * i
        Q = _rotation(pm, i, q[i])
        _put(ws, NWORK * i, Q, False)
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
        ws[k + 6] = pm[b + 22] * qdd  # the armature's moment [N m]
    _backward(pm, ws, n, out)
    if with_a:  # read from ws, not a: out may be a
        for i in range(n):
            out[i] += ws[NWORK * i + 15]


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
        Q = _load9(ws, NWORK * i)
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
        _put(ws, NWORK * i, Q, False)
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
    [kg m^2] (the armature on the diagonal) into M (n x n), from the rotations Q the RNEA left in
    ws. The composite inertia of bodies i..n-1 (m, h, J about joint i's origin) is carried from
    the tip inwards; its column F = I_c S is carried back to each joint j < i, whose z moment is
    M[i, j]."""
    m, h = 0.0, (0.0, 0.0, 0.0)
    J = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(n - 1, -1, -1):
        b = NHEAD + NJOINT * i
        m += pm[b + 12]
        h = _add(h, _vec(pm, b + 13))
        J = (J[0] + pm[b + 16], J[1] + pm[b + 17], J[2] + pm[b + 18],
             J[3] + pm[b + 19], J[4] + pm[b + 20], J[5] + pm[b + 21])  # fmt: skip
        M[i, i] = J[5] + pm[b + 22]
        fn = (J[2], J[4], J[5])  # I_c [e_z; 0] = [J e_z; -h x e_z]
        ff = (-h[1], h[0], 0.0)
        for j in range(i, 0, -1):  # carry the column to joint j - 1
            Q = _load9(ws, NWORK * j)
            ff = _mul(Q, ff)
            fn = _add(_mul(Q, fn), _cross(_vec(pm, NHEAD + NJOINT * j + 9), ff))
            M[i, j - 1] = fn[2]
        if i > 0:  # the composite inertia in the parent's frame, about the parent's origin
            Q = _load9(ws, NWORK * i)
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


# The articulated-body algorithm's slots of one joint in the workspace (after Q at 0..8): the
# velocity-product acceleration c (6), the articulated inertia [A B; B^T C] (A, C symmetric 6, B
# row-major 9), the bias force p (6), U = I S (6), D = S^T U + armature and u = tau - S^T p.
_C, _A, _B, _CC, _P, _U, _D, _UU = 9, 15, 21, 30, 36, 42, 48, 49


@njit(cache=False)
def _sym_full(S):
    """The 9-tuple (row-major) of a symmetric 6-tuple (xx, xy, xz, yy, yz, zz)."""
    return S[0], S[1], S[2], S[1], S[3], S[4], S[2], S[4], S[5]


@njit(cache=False)
def _rotated_full(Q, B):
    """Q B Q^T of a 3x3 B (row-major 9-tuples)."""
    a = (
        Q[0] * B[0] + Q[1] * B[3] + Q[2] * B[6], Q[0] * B[1] + Q[1] * B[4] + Q[2] * B[7],
        Q[0] * B[2] + Q[1] * B[5] + Q[2] * B[8], Q[3] * B[0] + Q[4] * B[3] + Q[5] * B[6],
        Q[3] * B[1] + Q[4] * B[4] + Q[5] * B[7], Q[3] * B[2] + Q[4] * B[5] + Q[5] * B[8],
        Q[6] * B[0] + Q[7] * B[3] + Q[8] * B[6], Q[6] * B[1] + Q[7] * B[4] + Q[8] * B[7],
        Q[6] * B[2] + Q[7] * B[5] + Q[8] * B[8],
    )  # fmt: skip
    r0, r1, r2 = _mul(Q, (a[0], a[1], a[2])), _mul(Q, (a[3], a[4], a[5])), _mul(Q, (a[6], a[7], a[8]))
    return r0[0], r0[1], r0[2], r1[0], r1[1], r1[2], r2[0], r2[1], r2[2]


@njit(cache=False)
def _skew_left(p, M):
    """[p]x M of a 3x3 M (row-major 9-tuples)."""
    return (
        p[1] * M[6] - p[2] * M[3], p[1] * M[7] - p[2] * M[4], p[1] * M[8] - p[2] * M[5],
        p[2] * M[0] - p[0] * M[6], p[2] * M[1] - p[0] * M[7], p[2] * M[2] - p[0] * M[8],
        p[0] * M[3] - p[1] * M[0], p[0] * M[4] - p[1] * M[1], p[0] * M[5] - p[1] * M[2],
    )  # fmt: skip


@njit(cache=False)
def _skew_right(M, p):
    """M [p]x of a 3x3 M (row-major 9-tuples)."""
    return (
        M[1] * p[2] - M[2] * p[1], M[2] * p[0] - M[0] * p[2], M[0] * p[1] - M[1] * p[0],
        M[4] * p[2] - M[5] * p[1], M[5] * p[0] - M[3] * p[2], M[3] * p[1] - M[4] * p[0],
        M[7] * p[2] - M[8] * p[1], M[8] * p[0] - M[6] * p[2], M[6] * p[1] - M[7] * p[0],
    )  # fmt: skip


@njit(cache=False)
def aba(pm, ws, q, v, tau, out):
    """Forward dynamics out[:] = q'' = M(q)^-1 (tau - C(q, v) v - G(q)) [rad/s^2] by
    Featherstone's articulated-body algorithm (O(n)): outwards the velocities, the
    velocity-product accelerations c and the bias forces v x* I v; inwards the articulated
    inertias I^A and bias forces p^A, each joint's articulated body passed to its parent without
    the joint's own direction, I^a = I^A - U U^T / D, p^a = p^A + I^a c + U u / D, with U = I^A S,
    D = S^T U + armature, u = tau - S^T p^A; outwards the accelerations,
    q''_i = (u_i - U_i^T a_i) / D_i, from the base's [0; -g]."""
    n = int(pm[0])
    w, vo = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    for i in range(n):
        b, k = NHEAD + NJOINT * i, NWORK * i
        Q = _rotation(pm, i, q[i])
        _put(ws, k, Q, False)
        qd = v[i]
        vo = _tmul(Q, _add(vo, _cross(w, _vec(pm, b + 9))))
        w = _tmul(Q, w)
        w = (w[0], w[1], w[2] + qd)
        _put(ws, k + _C, (w[1] * qd, -w[0] * qd, 0.0, vo[1] * qd, -vo[0] * qd, 0.0), False)  # v x [e_z qd; 0]
        m, h = pm[b + 12], _vec(pm, b + 13)
        J = (pm[b + 16], pm[b + 17], pm[b + 18], pm[b + 19], pm[b + 20], pm[b + 21])
        L = _add(_sym(J, w), _cross(h, vo))
        P = _sub((m * vo[0], m * vo[1], m * vo[2]), _cross(h, w))
        _put(ws, k + _A, J, False)  # the rigid body's inertia [J, [h]x; -[h]x, m 1]
        _put(ws, k + _B, (0.0, -h[2], h[1], h[2], 0.0, -h[0], -h[1], h[0], 0.0), False)
        _put(ws, k + _CC, (m, 0.0, 0.0, m, 0.0, m), False)
        _put(ws, k + _P, _add(_cross(w, L), _cross(vo, P)) + _cross(w, P), False)
    for i in range(n - 1, -1, -1):
        k = NWORK * i
        A, B, C = _load6(ws, k + _A), _load9(ws, k + _B), _load6(ws, k + _CC)
        Ua, Ul = (A[2], A[4], A[5]), (B[6], B[7], B[8])  # U = I^A [e_z; 0]
        D = A[5] + pm[NHEAD + NJOINT * i + 22]  # + the armature
        u = tau[i] - ws[k + _P + 2]
        _put(ws, k + _U, Ua + Ul, False)
        ws[k + _D], ws[k + _UU] = D, u
        if i == 0:
            break
        r = 1.0 / D
        A = (A[0] - Ua[0] * Ua[0] * r, A[1] - Ua[0] * Ua[1] * r, A[2] - Ua[0] * Ua[2] * r,
             A[3] - Ua[1] * Ua[1] * r, A[4] - Ua[1] * Ua[2] * r, A[5] - Ua[2] * Ua[2] * r)  # fmt: skip
        B = (B[0] - Ua[0] * Ul[0] * r, B[1] - Ua[0] * Ul[1] * r, B[2] - Ua[0] * Ul[2] * r,
             B[3] - Ua[1] * Ul[0] * r, B[4] - Ua[1] * Ul[1] * r, B[5] - Ua[1] * Ul[2] * r,
             B[6] - Ua[2] * Ul[0] * r, B[7] - Ua[2] * Ul[1] * r, B[8] - Ua[2] * Ul[2] * r)  # fmt: skip
        C = (C[0] - Ul[0] * Ul[0] * r, C[1] - Ul[0] * Ul[1] * r, C[2] - Ul[0] * Ul[2] * r,
             C[3] - Ul[1] * Ul[1] * r, C[4] - Ul[1] * Ul[2] * r, C[5] - Ul[2] * Ul[2] * r)  # fmt: skip
        ca, cl = _load3(ws, k + _C), _load3(ws, k + _C + 3)
        g = u * r
        pn = _add(_add(_load3(ws, k + _P), _add(_sym(A, ca), _mul(B, cl))), (Ua[0] * g, Ua[1] * g, Ua[2] * g))
        pf = _add(_add(_load3(ws, k + _P + 3), _add(_tmul(B, ca), _sym(C, cl))), (Ul[0] * g, Ul[1] * g, Ul[2] * g))
        # I^a in the parent's frame: rotated by Q, then about the parent's origin (shifted by p):
        # A + T + T^T - [p]x C [p]x, B + [p]x C, C, with T = [p]x B^T
        Q, p = _load9(ws, k), _vec(pm, NHEAD + NJOINT * i + 9)
        A, B, C = _rotated(Q, A), _rotated_full(Q, B), _rotated(Q, C)
        pC = _skew_left(p, _sym_full(C))
        T = _skew_left(p, (B[0], B[3], B[6], B[1], B[4], B[7], B[2], B[5], B[8]))
        K = _skew_right(pC, p)
        kp = NWORK * (i - 1)
        At = (A[0] + 2.0 * T[0] - K[0], A[1] + T[1] + T[3] - K[1], A[2] + T[2] + T[6] - K[2],
              A[3] + 2.0 * T[4] - K[4], A[4] + T[5] + T[7] - K[5], A[5] + 2.0 * T[8] - K[8])  # fmt: skip
        _put(ws, kp + _A, At, True)
        _put(ws, kp + _B, (B[0] + pC[0], B[1] + pC[1], B[2] + pC[2], B[3] + pC[3], B[4] + pC[4],
                           B[5] + pC[5], B[6] + pC[6], B[7] + pC[7], B[8] + pC[8]), True)  # fmt: skip
        _put(ws, kp + _CC, C, True)
        ff = _mul(Q, pf)
        _put(ws, kp + _P, _add(_mul(Q, pn), _cross(p, ff)) + ff, True)
    al, ac = (0.0, 0.0, 0.0), (-pm[1], -pm[2], -pm[3])
    for i in range(n):
        k = NWORK * i
        Q, p = _load9(ws, k), _vec(pm, NHEAD + NJOINT * i + 9)
        ac = _add(_tmul(Q, _add(ac, _cross(al, p))), _load3(ws, k + _C + 3))
        al = _add(_tmul(Q, al), _load3(ws, k + _C))
        U = _load6(ws, k + _U)
        qdd = (
            ws[k + _UU] - (U[0] * al[0] + U[1] * al[1] + U[2] * al[2] + U[3] * ac[0] + U[4] * ac[1] + U[5] * ac[2])
        ) / ws[k + _D]
        out[i] = qdd
        al = (al[0], al[1], al[2] + qdd)


def scratch_length(n: int) -> int:
    """The solve's scratch in the run loop's flat array: the ABA's workspace, then q + off (n)."""
    return (NWORK + 1) * int(n)


@njit(cache=False)
def prepare(x, ipm, iws, iq):
    """Nothing to keep of q: the ABA turns its own joint frames."""


@njit(cache=False)
def accel(x, ipm, iws, iq, ioff, iv, itau, iout):
    """The run loop's forward dynamics (toolkit/batch/_plant_cf.py's interface): :func:`aba` at
    q + off into x[iout : iout + n], the arguments at their offsets in the loop's flat array x
    (constants at x[ipm], scratch at x[iws])."""
    n = int(x[ipm])
    pm = x[ipm : ipm + NHEAD + NJOINT * n]
    ws = x[iws : iws + NWORK * n]
    qq = x[iws + NWORK * n : iws + (NWORK + 1) * n]
    for i in range(n):
        qq[i] = x[iq + i] + x[ioff + i]
    aba(pm, ws, qq, x[iv : iv + n], x[itau : itau + n], x[iout : iout + n])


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
