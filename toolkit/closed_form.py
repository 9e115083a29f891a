"""Closed-form dynamics of a planar 2R arm, and the paper's eq. 40.

Two layers:

* :class:`Planar2R`: a general planar 2R arm (link masses, centre-of-mass offsets, inertias,
  a parallel or anti-parallel second axis), with M, the Christoffel C, G and dM/dt derived by
  hand from the Lagrangian. :func:`planar2r_from_model` reads its parameters off a Pinocchio
  model at q = 0 (joint placements and link inertias only, no dynamics algorithm), so the same
  checks run on any planar 2R URDF.
* ``eq40_*``: the paper's eq. 40 as printed (point masses, printed C), from Table 1's numbers
  directly (:data:`toolkit.params.PAPER_ARM`), independent of any URDF.

All functions take q, dq of shape (2,) or (N, 2) [rad], [rad/s] and return (2, 2) / (N, 2, 2)
matrices or (2,) / (N, 2) vectors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .errors import InputError
from .model import RobotModel, require_planar_2r
from .params import PAPER_ARM, ArmParams

__all__ = [
    "Planar2R",
    "planar2r_from_model",
    "planar2r_point_masses",
    "eq40_mass_matrix",
    "eq40_coriolis_printed",
    "eq40_gravity",
    "eq40_coriolis_christoffel",
    "printed_minus_christoffel",
]


def as_states(x, name: str = "q") -> tuple[np.ndarray, bool]:
    """Return (array of shape (N, 2), was_single). Raises InputError on bad shape or non-finite."""
    a = np.asarray(x, dtype=float)
    single = a.ndim == 1
    a = np.atleast_2d(a)
    if a.ndim != 2 or a.shape[1] != 2:
        raise InputError(f"{name} must have shape (2,) or (N, 2), got {np.shape(x)}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} contains non-finite values")
    return a, single


def _out(a: np.ndarray, single: bool) -> np.ndarray:
    return a[0] if single else a


def _perp(v: np.ndarray) -> np.ndarray:
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _rot(theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate 2-vector v by angles theta (N,) -> (N, 2)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c * v[0] - s * v[1], s * v[0] + c * v[1]], axis=-1)


@dataclass(frozen=True)
class Planar2R:
    """A planar 2R arm, in coordinates of its plane at q = 0.

    m1, m2: link masses [kg]; I1, I2: rotational inertia about the joint axis through the
    link's centre of mass [kg m^2]; c1: centre of mass of link 1 from joint 1 [m], (2,);
    p: joint 2 from joint 1 [m], (2,); c2: centre of mass of link 2 from joint 2 [m], (2,);
    s2: +1 if joint 2 turns the same way as joint 1, -1 if its axis is opposite;
    g: gravity projected on the plane [m/s^2], (2,); tip: a point of link 2 from joint 2 [m].
    Link 2's absolute angle is q1 + s2 q2.
    """

    m1: float
    m2: float
    I1: float
    I2: float
    c1: np.ndarray
    p: np.ndarray
    c2: np.ndarray
    s2: float
    g: np.ndarray
    tip: np.ndarray

    # Lagrangian: k(q2) = p . R(s2 q2) c2 = A cos q2 - s2 B sin q2
    @property
    def _AB(self) -> tuple[float, float]:
        A = float(self.p @ self.c2)
        B = float(self.p[0] * self.c2[1] - self.p[1] * self.c2[0])
        return A, B

    def _k_h(self, q2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        A, B = self._AB
        k = A * np.cos(q2) - self.s2 * B * np.sin(q2)
        h = self.m2 * (A * np.sin(q2) + self.s2 * B * np.cos(q2))  # h = -dk/dq2 * m2
        return k, h

    def mass_matrix(self, q) -> np.ndarray:
        """M(q) [kg m^2]."""
        q, single = as_states(q)
        k, _ = self._k_h(q[:, 1])
        b = self.I2 + self.m2 * float(self.c2 @ self.c2)
        a = self.I1 + self.m1 * float(self.c1 @ self.c1) + self.m2 * float(self.p @ self.p) + b
        M = np.empty((q.shape[0], 2, 2))
        M[:, 0, 0] = a + 2 * self.m2 * k
        M[:, 0, 1] = M[:, 1, 0] = self.s2 * (b + self.m2 * k)
        M[:, 1, 1] = b
        return _out(M, single)

    def coriolis(self, q, dq) -> np.ndarray:
        """Christoffel-symbol C(q, dq) [kg m^2/s]: C_kj = sum_i c_ijk dq_i."""
        q, single = as_states(q)
        dq, _ = as_states(dq, "dq")
        _, h = self._k_h(q[:, 1])
        C = np.zeros((q.shape[0], 2, 2))
        C[:, 0, 0] = -h * dq[:, 1]
        C[:, 0, 1] = -h * (dq[:, 0] + self.s2 * dq[:, 1])
        C[:, 1, 0] = h * dq[:, 0]
        return _out(C, single)

    def mass_matrix_dot(self, q, dq) -> np.ndarray:
        """dM/dt along (q, dq) [kg m^2/s]."""
        q, single = as_states(q)
        dq, _ = as_states(dq, "dq")
        _, h = self._k_h(q[:, 1])
        Md = np.zeros((q.shape[0], 2, 2))
        Md[:, 0, 0] = -2 * h * dq[:, 1]
        Md[:, 0, 1] = Md[:, 1, 0] = -self.s2 * h * dq[:, 1]
        return _out(Md, single)

    def gravity(self, q) -> np.ndarray:
        """G(q) = dV/dq [N m]."""
        q, single = as_states(q)
        th2 = q[:, 0] + self.s2 * q[:, 1]
        t1 = _perp(_rot(q[:, 0], self.m1 * self.c1 + self.m2 * self.p)) @ self.g
        t2 = _perp(_rot(th2, self.m2 * self.c2)) @ self.g
        G = np.stack([-(t1 + t2), -self.s2 * t2], axis=-1)
        return _out(G, single)

    def tip_position(self, q) -> np.ndarray:
        """Tip point in plane coordinates, from joint 1 [m], (N, 2)."""
        q, single = as_states(q)
        x = _rot(q[:, 0], self.p) + _rot(q[:, 0] + self.s2 * q[:, 1], self.tip)
        return _out(x, single)


def planar2r_point_masses(arm: ArmParams = PAPER_ARM) -> Planar2R:
    """The point-mass arm of eq. 40 as a :class:`Planar2R` (plane x-z, gravity along -z)."""
    v = arm.values()
    return Planar2R(
        m1=v["m1"],
        m2=v["m2"],
        I1=0.0,
        I2=0.0,
        c1=np.array([v["L1"], 0.0]),
        p=np.array([v["L1"], 0.0]),
        c2=np.array([v["L2"], 0.0]),
        s2=1.0,
        g=np.array([0.0, -v["g"]]),
        tip=np.array([v["L2"], 0.0]),
    )


def planar2r_from_model(robot: RobotModel, tip_frame: str | None = None) -> Planar2R:
    """Read the :class:`Planar2R` parameters off a Pinocchio model at q = 0.

    Uses only joint placements, joint axes and the link inertias (Pinocchio merges fixed
    links into their parent joint's inertia). The plane's normal is joint 1's axis; its first
    in-plane axis is the direction from joint 1 to joint 2 when they are apart, else any.
    tip_frame: frame whose origin is the tip, carried by joint 2 (default: the model's
    :attr:`~toolkit.model.RobotModel.tip_frame`).

    Exact for any planar 2R arm: with parallel axes only the in-plane centre-of-mass
    offsets, the inertia about the axis and the in-plane gravity enter M, C and G
    (out-of-plane offsets and the gravity along the axis do no work).
    """
    require_planar_2r(robot)
    m = robot.model
    d = m.createData()
    q0 = pin.neutral(m)
    pin.forwardKinematics(m, d, q0)
    pin.updateFramePlacements(m, d)
    pin.computeJointJacobians(m, d, q0)
    n = d.J[3:, 0] / np.linalg.norm(d.J[3:, 0])
    s2 = float(np.sign(n @ d.J[3:, 1]))
    o1, o2 = d.oMi[1].translation, d.oMi[2].translation
    rel = o2 - o1
    e1 = rel - (rel @ n) * n
    if np.linalg.norm(e1) < 1e-12:
        e1 = np.cross(n, [1.0, 0, 0]) if abs(n[0]) < 0.9 else np.cross(n, [0, 1.0, 0])
    e1 = e1 / np.linalg.norm(e1)
    e2 = np.cross(n, e1)

    def proj(v):
        return np.array([v @ e1, v @ e2])

    def link(j, origin):
        inertia = m.inertias[j]
        com = d.oMi[j].act(inertia.lever)
        n_local = d.oMi[j].rotation.T @ n
        return float(inertia.mass), float(n_local @ inertia.inertia @ n_local), proj(com - origin)

    m1, I1, c1 = link(1, o1)
    m2, I2, c2 = link(2, o2)
    tip_frame = tip_frame or robot.tip_frame
    if not m.existFrame(tip_frame):
        raise InputError(f"no frame named '{tip_frame}' in the model")
    tip_id = m.getFrameId(tip_frame)
    if m.frames[tip_id].parentJoint != 2:
        raise InputError(f"tip frame '{tip_frame}' is not carried by joint 2 ('{m.names[2]}')")
    tip = proj(d.oMf[tip_id].translation - o2)
    return Planar2R(
        m1=m1, m2=m2, I1=I1, I2=I2, c1=c1, p=proj(rel), c2=c2, s2=s2, g=proj(np.array(m.gravity.linear)), tip=tip
    )


# ---------------------------------------------------------------------------------------
# eq. 40 of the paper, as printed, straight from Table 1
# ---------------------------------------------------------------------------------------


def eq40_mass_matrix(q, arm: ArmParams = PAPER_ARM) -> np.ndarray:
    """M(q) of eq. 40 [kg m^2]:
    M11 = (m1+m2) L1^2 + m2 L2^2 + 2 m2 L1 L2 cos q2, M12 = m2 L2^2 + m2 L1 L2 cos q2, M22 = m2 L2^2.
    """
    q, single = as_states(q)
    v = arm.values()
    m1, m2, L1, L2 = v["m1"], v["m2"], v["L1"], v["L2"]
    c2 = np.cos(q[:, 1])
    M = np.empty((q.shape[0], 2, 2))
    M[:, 0, 0] = (m1 + m2) * L1**2 + m2 * L2**2 + 2 * m2 * L1 * L2 * c2
    M[:, 0, 1] = M[:, 1, 0] = m2 * L2**2 + m2 * L1 * L2 * c2
    M[:, 1, 1] = m2 * L2**2
    return _out(M, single)


def eq40_coriolis_printed(q, dq, arm: ArmParams = PAPER_ARM) -> np.ndarray:
    """C(q, dq) of eq. 40 as printed [kg m^2/s]:
    [[-2 h dq2, -h dq2], [h dq1, 0]], h = m2 L1 L2 sin q2. Not the Christoffel C."""
    q, single = as_states(q)
    dq, _ = as_states(dq, "dq")
    v = arm.values()
    h = v["m2"] * v["L1"] * v["L2"] * np.sin(q[:, 1])
    C = np.zeros((q.shape[0], 2, 2))
    C[:, 0, 0] = -2 * h * dq[:, 1]
    C[:, 0, 1] = -h * dq[:, 1]
    C[:, 1, 0] = h * dq[:, 0]
    return _out(C, single)


def eq40_coriolis_christoffel(q, dq, arm: ArmParams = PAPER_ARM) -> np.ndarray:
    """Christoffel C of eq. 40's M [kg m^2/s]: [[-h dq2, -h (dq1+dq2)], [h dq1, 0]]."""
    return planar2r_point_masses(arm).coriolis(q, dq)


def printed_minus_christoffel(q, dq, arm: ArmParams = PAPER_ARM) -> np.ndarray:
    """The exact difference C_printed - C_christoffel = h [[-dq2, dq1], [0, 0]] [kg m^2/s],
    h = m2 L1 L2 sin q2. It annihilates dq (so C dq agrees) but is not skew-symmetric."""
    q, single = as_states(q)
    dq, _ = as_states(dq, "dq")
    v = arm.values()
    h = v["m2"] * v["L1"] * v["L2"] * np.sin(q[:, 1])
    D = np.zeros((q.shape[0], 2, 2))
    D[:, 0, 0] = -h * dq[:, 1]
    D[:, 0, 1] = h * dq[:, 0]
    return _out(D, single)


def eq40_gravity(q, arm: ArmParams = PAPER_ARM) -> np.ndarray:
    """G(q) of eq. 40 [N m]: G1 = m2 L2 g cos(q1+q2) + (m1+m2) L1 g cos q1, G2 = m2 L2 g cos(q1+q2)."""
    q, single = as_states(q)
    v = arm.values()
    m1, m2, L1, L2, g = v["m1"], v["m2"], v["L1"], v["L2"], v["g"]
    c12 = np.cos(q[:, 0] + q[:, 1])
    G = np.stack([m2 * L2 * g * c12 + (m1 + m2) * L1 * g * np.cos(q[:, 0]), m2 * L2 * g * c12], axis=-1)
    return _out(G, single)
