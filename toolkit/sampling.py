"""Seeded random states inside a model's joint limits."""

from __future__ import annotations

import numpy as np

from .model import RobotModel

__all__ = ["random_states"]


def random_states(robot: RobotModel, n: int, seed: int = 0, max_speed: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """(q, dq), each (n, nq): q uniform inside the joint limits [rad] (in [-pi, pi] where a
    model gives no usable limits), dq uniform in [-max_speed, max_speed] [rad/s]."""
    rng = np.random.default_rng(seed)
    if robot.has_finite_limits():
        lo, hi = robot.lower, robot.upper
    else:
        lo, hi = np.full(robot.nq, -np.pi), np.full(robot.nq, np.pi)
    q = rng.uniform(lo, hi, size=(n, robot.nq))
    dq = rng.uniform(-max_speed, max_speed, size=(n, robot.nq))
    return q, dq
