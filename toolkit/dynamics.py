"""Rigid-body dynamics of a loaded model through Pinocchio, vectorised over many states.

Every method takes q, dq, ddq, tau of shape (nq,) or (N, nq) and returns the matching
(nq, nq) / (N, nq, nq) matrix or (nq,) / (N, nq) vector. Units: q [rad], dq [rad/s],
ddq [rad/s^2], tau [N m], M [kg m^2], C and dM/dt [kg m^2/s], G [N m].

Methods marked *batched* go through ``pin.rneaInParallel`` / ``pin.abaInParallel`` on a
``pin.ModelPool`` (C++ loop, ``threads`` threads); the others are Python loops over
Pinocchio calls.
"""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin

from .errors import InputError
from .model import RobotModel

__all__ = ["Dynamics"]


class Dynamics:
    """Pinocchio dynamics of one :class:`~toolkit.model.RobotModel`.

    threads: threads for the batched algorithms (default: the machine's cores, at most 2).
    """

    def __init__(self, robot: RobotModel, threads: int | None = None):
        self.robot = robot
        self.model = robot.model
        self.data = self.model.createData()
        self.nq = self.model.nq
        self.threads = threads or min(2, os.cpu_count() or 1)
        self._pool = None

    # -- helpers -------------------------------------------------------------------------
    def _states(self, x, name: str) -> tuple[np.ndarray, bool]:
        a = np.asarray(x, dtype=float)
        single = a.ndim == 1
        a = np.atleast_2d(a)
        if a.ndim != 2 or a.shape[1] != self.nq:
            raise InputError(f"{name} must have shape ({self.nq},) or (N, {self.nq}), got {np.shape(x)}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name} contains non-finite values")
        return a, single

    def _many(self, **arrays) -> tuple[list[np.ndarray], bool]:
        out, singles, n = [], [], None
        for name, x in arrays.items():
            a, s = self._states(x, name)
            out.append(a)
            singles.append(s)
            if n is not None and a.shape[0] != n:
                raise InputError(f"{name} has {a.shape[0]} states, expected {n}")
            n = a.shape[0]
        return out, all(singles)

    @property
    def pool(self) -> pin.ModelPool:
        if self._pool is None:
            self._pool = pin.ModelPool(self.model, self.threads)
        return self._pool

    @staticmethod
    def _ret(a: np.ndarray, single: bool) -> np.ndarray:
        return a[0] if single else a

    # -- batched (rneaInParallel / abaInParallel) ------------------------------------------
    def rnea(self, q, dq, ddq) -> np.ndarray:
        """Inverse dynamics tau = M ddq + C dq + G [N m] (*batched*)."""
        (q, dq, ddq), single = self._many(q=q, dq=dq, ddq=ddq)
        tau = pin.rneaInParallel(self.threads, self.pool, q.T.copy(), dq.T.copy(), ddq.T.copy())
        return self._ret(np.asarray(tau).reshape(self.nq, -1).T.copy(), single)

    def aba(self, q, dq, tau) -> np.ndarray:
        """Forward dynamics ddq = M^-1 (tau - C dq - G) [rad/s^2] (*batched*)."""
        (q, dq, tau), single = self._many(q=q, dq=dq, tau=tau)
        ddq = pin.abaInParallel(self.threads, self.pool, q.T.copy(), dq.T.copy(), tau.T.copy())
        return self._ret(np.asarray(ddq).reshape(self.nq, -1).T.copy(), single)

    def gravity(self, q) -> np.ndarray:
        """G(q) = RNEA(q, 0, 0) [N m] (*batched*)."""
        q, single = self._states(q, "q")
        z = np.zeros_like(q)
        return self._ret(self.rnea(q, z, z), single)

    def coriolis_times_dq(self, q, dq) -> np.ndarray:
        """C(q, dq) dq = RNEA(q, dq, 0) - RNEA(q, 0, 0) [N m] (*batched*)."""
        (q, dq), single = self._many(q=q, dq=dq)
        z = np.zeros_like(q)
        return self._ret(self.rnea(q, dq, z) - self.rnea(q, z, z), single)

    def mass_matrix_from_rnea(self, q, G=None) -> np.ndarray:
        """M(q) column by column, M e_j = RNEA(q, 0, e_j) - G(q) [kg m^2] (*batched*); G (N, nq)
        [N m] may be passed if already computed."""
        q, single = self._states(q, "q")
        z = np.zeros_like(q)
        G = self.rnea(q, z, z) if G is None else np.atleast_2d(G)
        M = np.empty((q.shape[0], self.nq, self.nq))
        for j in range(self.nq):
            e = np.zeros_like(q)
            e[:, j] = 1.0
            M[:, :, j] = self.rnea(q, z, e) - G
        return self._ret(M, single)

    # -- Python loops over Pinocchio calls ----------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        """M(q) by CRBA [kg m^2] (Pinocchio fills the upper triangle; symmetrised here)."""
        q, single = self._states(q, "q")
        M = np.empty((q.shape[0], self.nq, self.nq))
        crba, model, data = pin.crba, self.model, self.data
        for k in range(q.shape[0]):
            M[k] = crba(model, data, q[k])
        lower = np.tril_indices(self.nq, -1)
        M[:, lower[0], lower[1]] = M[:, lower[1], lower[0]]
        return self._ret(M, single)

    def coriolis(self, q, dq) -> np.ndarray:
        """Pinocchio's C(q, dq) [kg m^2/s] (satisfies dM/dt = C + C^T)."""
        (q, dq), single = self._many(q=q, dq=dq)
        C = np.empty((q.shape[0], self.nq, self.nq))
        coriolis, model, data = pin.computeCoriolisMatrix, self.model, self.data
        for k in range(q.shape[0]):
            C[k] = coriolis(model, data, q[k], dq[k])
        return self._ret(C, single)

    def mass_matrix_dot(self, q, dq) -> np.ndarray:
        """dM/dt = sum_i dM/dq_i dq_i [kg m^2/s], from Pinocchio's analytic RNEA derivatives:
        d RNEA(q, 0, e_j)/dq - dG/dq = d(M e_j)/dq, applied to dq, is column j."""
        (q, dq), single = self._many(q=q, dq=dq)
        n = self.nq
        z = np.zeros(n)
        Md = np.empty((q.shape[0], n, n))
        for k in range(q.shape[0]):
            dG = pin.computeGeneralizedGravityDerivatives(self.model, self.data, q[k]).copy()
            for j in range(n):
                e = np.zeros(n)
                e[j] = 1.0
                dtau_dq = pin.computeRNEADerivatives(self.model, self.data, q[k], z, e)[0]
                Md[k, :, j] = (dtau_dq - dG) @ dq[k]
        return self._ret(Md, single)

    def loop_quantities(self, q, dq, frame: str | None = None, workers: int = 1):
        """(M (N, nq, nq), C (N, nq, nq), frame position (N, 3)) by the Python-loop paths above,
        split over ``workers`` forked processes (each gets a pickled copy of the model).
        frame: default the model's tip frame (:attr:`RobotModel.tip_frame`)."""
        (q, dq), _ = self._many(q=q, dq=dq)
        frame = frame or self.robot.tip_frame
        if workers <= 1 or len(q) < 2000:
            return self.mass_matrix(q), self.coriolis(q, dq), self.frame_position(q, frame)
        import multiprocessing as mp
        import pickle

        blob = pickle.dumps(self.robot.model)
        chunks = np.array_split(np.arange(len(q)), workers)
        with mp.get_context("fork").Pool(workers) as pool:
            parts = pool.starmap(_loop_chunk, [(blob, q[c], dq[c], frame) for c in chunks])
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(3))

    def energy(self, q, dq) -> tuple[np.ndarray, np.ndarray]:
        """(kinetic, potential) energy [J] from Pinocchio; potential zero at the world origin."""
        (q, dq), single = self._many(q=q, dq=dq)
        T = np.empty(q.shape[0])
        V = np.empty(q.shape[0])
        for k in range(q.shape[0]):
            T[k] = pin.computeKineticEnergy(self.model, self.data, q[k], dq[k])
            V[k] = pin.computePotentialEnergy(self.model, self.data, q[k])
        return (T[0], V[0]) if single else (T, V)

    def frame_position(self, q, frame: str | None = None) -> np.ndarray:
        """World position of a frame's origin [m], (3,) or (N, 3); frame: default the tip."""
        q, single = self._states(q, "q")
        frame = frame or self.robot.tip_frame
        if not self.model.existFrame(frame):
            raise InputError(f"no frame named '{frame}' in the model")
        fid = self.model.getFrameId(frame)
        x = np.empty((q.shape[0], 3))
        model, data = self.model, self.data
        fk, oMf = pin.framesForwardKinematics, data.oMf
        for k in range(q.shape[0]):
            fk(model, data, q[k])
            x[k] = oMf[fid].translation
        return self._ret(x, single)


def _loop_chunk(model_blob: bytes, q: np.ndarray, dq: np.ndarray, frame: str):
    """Worker of :meth:`Dynamics.loop_quantities` (a forked process)."""
    import pickle

    from .model import RobotModel

    model = pickle.loads(model_blob)
    robot = RobotModel(
        model, None, None, None, "", (), model.lowerPositionLimit, model.upperPositionLimit, tip_frame=frame
    )
    d = Dynamics(robot, threads=1)
    return d.mass_matrix(q), d.coriolis(q, dq), d.frame_position(q, frame)
