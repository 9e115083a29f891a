"""Reference trajectories (vectorised over time).

The paper's reference (Section 4): q_d(t) = 0.1 sin(2.5132 t) rad on both joints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .params import Param

__all__ = ["SineReference", "PAPER_REFERENCE"]


@dataclass(frozen=True)
class SineReference:
    """q_d(t) = offset + amplitude sin(omega t) per joint.

    amplitude: (n,) [rad]; omega: (n,) [rad/s]; offset: (n,) [rad]; source: provenance.
    """

    amplitude: tuple[float, ...]
    omega: tuple[float, ...]
    offset: tuple[float, ...] = (0.0, 0.0)
    source: str = "choice"

    def __post_init__(self):
        for name in ("amplitude", "omega", "offset"):
            a = np.asarray(getattr(self, name), dtype=float)
            if not np.all(np.isfinite(a)):
                raise InputError(f"reference {name} must be finite, got {a.tolist()}")

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, dq_d, ddq_d) at times t (K,) -> each (K, n) [rad, rad/s, rad/s^2]."""
        t = np.asarray(t, dtype=float)[:, None]
        A, w, c = (np.asarray(x, dtype=float)[None, :] for x in (self.amplitude, self.omega, self.offset))
        s, co = np.sin(w * t), np.cos(w * t)
        return c + A * s, A * w * co, -A * w**2 * s

    def as_dict(self) -> dict:
        return {
            "kind": "sine",
            "amplitude": list(self.amplitude),
            "omega": list(self.omega),
            "offset": list(self.offset),
            "units": {"amplitude": "rad", "omega": "rad/s", "offset": "rad"},
            "source": self.source,
        }


PAPER_REFERENCE = SineReference(
    amplitude=(0.1, 0.1),
    omega=(2.5132, 2.5132),
    offset=(0.0, 0.0),
    source="paper: Section 4, q_d(t) = 0.1 sin(2.5132 t) rad on both joints",
)

PAPER_INITIAL_Q = (
    Param(-0.05, "rad", "paper: Section 4, q1(0)"),
    Param(0.05, "rad", "paper: Section 4, q2(0)"),
)
