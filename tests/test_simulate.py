"""Sampled-data simulation: accuracy against a stiff reference, physics, faults."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from toolkit import InputError
from toolkit.dynamics import Dynamics
from toolkit.friction import PAPER_LUGRE, LuGre
from toolkit.params import Param
from toolkit.plant import Plant
from toolkit.record import load_record
from toolkit.reference import SineReference
from toolkit.reference_integrator import replay_reference
from toolkit.simulate import simulate

STILL = SineReference((0.0, 0.0), (0.0, 0.0))


class Law:
    """A test controller u = f(t, q, dq)."""

    name = "test-law"
    signal_names = ()

    def __init__(self, f):
        self.f = f

    def reset(self):
        pass

    def control(self, t, q, dq, *ref):
        return np.asarray(self.f(t, q, dq), dtype=float), {}

    def describe(self):
        return {"name": self.name, "parameters": {}}


class ZeroTorque(Law):
    def __init__(self):
        super().__init__(lambda t, q, dq: [0.0, 0.0])


class PDGravity:
    """A PD plus gravity law written in Python (what the driver runs): u = G(q) - Kp e - Kd e',
    Kp = M_ii(0) 20^2, Kd = 2 M_ii(0) 20 (the pd law's rule)."""

    name = "pd-python"
    signal_names = ("e",)

    def __init__(self, robot):
        self.m = robot.model
        self.d = self.m.createData()
        M0 = np.diag(pin.crba(self.m, self.d, pin.neutral(self.m)))
        self.kp, self.kd = M0 * 400.0, 2 * M0 * 20.0

    def reset(self):
        pass

    def control(self, t, q, dq, qd, dqd, ddqd):
        e = q - qd
        return pin.computeGeneralizedGravity(self.m, self.d, q) - self.kp * e - self.kd * (dq - dqd), {"e": e}

    def describe(self):
        src = "choice: critically damped, omega_n = 20 rad/s on M_ii(0)"
        return {"name": self.name, "parameters": {"kp": {"value": self.kp.tolist(), "unit": "N m/rad", "source": src}}}


def test_replay_through_radau_reproduces_q(scorbot):
    """The paper's scenario with PD, default settings, 1 s: the record's u through Radau
    (rtol 1e-10, atol 1e-12, restarted every sample) gives the same q to <= 1e-6 rad.
    (analyses/bench_simulate.py measures the whole 10 s run.)"""
    plant = Plant(scorbot, LuGre())
    rec = simulate(plant, PDGravity(scorbot), duration=1.0)
    X = replay_reference(plant, rec)
    err = np.abs(X[:, :2] - rec.q).max()
    assert err <= 1e-6, f"max |q - q_Radau| = {err:.3e} rad over 1 s"


def test_energy_conserved_without_friction_gravity_input(scorbot):
    """RK4 at h = 1 ms: global energy error ~ (omega h)^4 omega T with omega ~ max|dq| = 3 rad/s,
    T = 10 s: (3e-3)^4 * 30 = 2.4e-9 relative. Measured ~3e-13."""
    plant = Plant(scorbot, None, gravity=False)
    rec = simulate(plant, ZeroTorque(), duration=10.0, reference=STILL, q0=[0.3, -0.5], dq0=[2.0, -3.0])
    T, _ = Dynamics(scorbot).energy(rec.q, rec.dq)
    drift = np.abs(T - T[0]).max() / T[0]
    assert drift <= (3e-3) ** 4 * 30, f"relative energy drift {drift:.3e} over 10 s"


def test_friction_only_never_adds_energy(scorbot):
    """Friction only: mechanical + bristle energy (1/2 sigma0 z^2 per joint) never increases
    (beyond round-off, 1e-15 of the initial energy per step); the mechanical energy alone may rise
    a little while the bristles release their stored energy, but never above the total."""
    f = LuGre()
    plant = Plant(scorbot, f, gravity=False)
    rec = simulate(plant, ZeroTorque(), duration=10.0, reference=STILL, q0=[0.3, -0.5], dq0=[2.0, -3.0])
    T, _ = Dynamics(scorbot).energy(rec.q, rec.dq)
    total = T + 0.5 * (f.s0 * rec.z**2).sum(axis=1)
    assert np.diff(total).max() <= 1e-15 * total[0], f"energy increased by {np.diff(total).max():.3e} J"
    assert total[-1] < 1e-12 * total[0], "friction should bring the arm to rest"


def _quasi_static_rate(f, u, j=1):
    """v > 0 with g(v) + sigma2 v = u (the steady-sliding curve; monotone for Table 1)."""
    return brentq(lambda v: f.steady_state_force(np.full(2, v))[j] - u, 1e-12, 1.0)


def test_breakaway_under_slow_torque_ramp(scorbot):
    """Torque ramp 0.01 N m/s on joint 2 (gravity off): stuck (creeping at rates << vs) below the
    stiction level Fs, then sliding on LuGre's steady-state curve g(v) + sigma2 v = u."""
    f = LuGre()
    plant = Plant(scorbot, f, gravity=False)
    rec = simulate(plant, Law(lambda t, q, dq: [0.0, 0.01 * t]), duration=10.0, reference=STILL, q0=[0, 0])
    u2, v2 = rec.u[:, 1], rec.dq[:-1, 1]
    Fs = f.Fs[1]
    assert np.abs(v2[u2 < 0.9 * Fs]).max() < f.vs[1], "rate below stiction must stay below vs"
    for frac in (1.2, 1.5):
        k = np.argmin(np.abs(u2 - frac * Fs))
        assert_allclose(
            v2[k],
            _quasi_static_rate(f, u2[k]),
            rtol=0.05,
            err_msg=f"sliding rate at u = {frac} Fs vs the steady-state curve",
        )


class Drag(Law):
    """Joint 2 pulled through a spring k = 100 N m/rad whose end moves at 5e-4 rad/s (< vs);
    joint 1 held by PD."""

    def __init__(self):
        super().__init__(lambda t, q, dq: [-200 * q[0] - 20 * dq[0], 100.0 * (5e-4 * t - q[1])])


def test_stick_slip_as_lugre_predicts(scorbot):
    """With Table 1 the steady-state friction g(v) + sigma2 v is increasing (the Stribeck drop,
    at most (Fs - Fc) sqrt(2/e) / vs = 6.5 N m s/rad, is outweighed by sigma2 = 10.8), so the
    spring drag slides steadily: no stick-slip. Without viscous friction (sigma2 = 0) the slope
    is negative at low rates and LuGre predicts stick-slip: stuck phases and force cycles
    between about Fc and Fs."""
    steady = simulate(Plant(scorbot, LuGre(), gravity=False), Drag(), duration=10.0, reference=STILL, q0=[0, 0])
    v = steady.dq[3000:, 1]
    assert_allclose(v, 5e-4, rtol=0.01, err_msg="Table 1: steady sliding at the drag rate")

    no_visc = dataclasses.replace(PAPER_LUGRE, sigma2=(Param(0.0, "N m s/rad", "test"),) * 2)
    f = LuGre(no_visc)
    rec = simulate(Plant(scorbot, f, gravity=False), Drag(), duration=10.0, reference=STILL, q0=[0, 0])
    v = rec.dq[3000:, 1]
    force = 100.0 * (5e-4 * rec.t[3000:] - rec.q[3000:, 1])
    assert np.mean(np.abs(v) < 0.05 * 5e-4) > 0.05, "sigma2 = 0: expected stuck phases"
    assert v.max() > 2 * 5e-4, "sigma2 = 0: expected slips faster than the drag"
    assert force.max() <= f.Fs[1] * 1.05 and force.max() >= f.Fs[1] * 0.95, f"peak force {force.max()} vs Fs"
    assert force.min() < f.Fs[1] - 0.5 * (f.Fs[1] - f.Fc[1]), f"force should drop after a slip, min {force.min()}"


def test_nonfinite_torque_stops_and_keeps_record(scorbot, tmp_path):
    def law(t, q, dq):
        return [np.nan if t >= 0.25 else 0.0, 0.0]

    rec = simulate(Plant(scorbot, LuGre()), Law(law), duration=1.0)
    assert not rec.complete and "t = 0.25" in rec.meta["stop_reason"], rec.meta["stop_reason"]
    assert rec.steps == 250 and len(rec.t) == 251, "the record keeps the 250 valid steps"
    assert np.isfinite(rec.q).all() and np.isfinite(rec.u).all()
    back = load_record(rec.save(tmp_path / "partial.npz"))
    assert not back.complete and back.steps == 250


def test_nonfinite_state_stops(scorbot):
    rec = simulate(Plant(scorbot, None), Law(lambda t, q, dq: [1e308 if t > 0.1 else 0.0, 0.0]), duration=0.5)
    assert not rec.complete and "non-finite plant state" in rec.meta["stop_reason"]
    assert np.isfinite(rec.q).all(), "only finite states are recorded"


@pytest.mark.parametrize(
    "kw",
    [
        {"duration": 0.0},
        {"duration": -1.0},
        {"sample_period": 0.0},
        {"sample_period": float("nan")},
        {"q0": [0.0, np.inf]},
        {"dq0": [1.0]},
    ],
)
def test_bad_arguments(scorbot, kw):
    with pytest.raises(InputError):
        simulate(Plant(scorbot, LuGre()), ZeroTorque(), **kw)


def test_record_meta_has_provenance_and_hash(scorbot):
    rec = simulate(Plant(scorbot, LuGre()), PDGravity(scorbot), duration=0.01)
    m = rec.meta
    assert m["plant"]["urdf_sha256"] == scorbot.urdf_sha256
    assert m["plant"]["friction"]["sigma0"][0]["source"].startswith("paper: Table 1")
    assert m["controller"]["parameters"]["kp"]["source"].startswith("choice")
    assert m["reference"]["source"].startswith("paper: Section 4")
    assert m["integrator"]["refine"] >= 1 and m["schema_version"] == 1 and m["complete"]
