"""LuGre friction (toolkit.friction) against its defining equations."""

import numpy as np
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from toolkit.friction import PAPER_LUGRE, LuGre


def test_table1_values_and_provenance():
    f = LuGre()
    assert_allclose(f.Fs, [0.063, 0.0648], rtol=0, err_msg="Fs, Table 1")
    assert_allclose(f.s0, [5400, 8700], rtol=0, err_msg="sigma0, Table 1")
    assert all(p.source.startswith("paper: Table 1") for p in PAPER_LUGRE.sigma2)


def test_steady_sliding_force_is_stribeck_plus_viscous():
    """Hold v constant and let z settle for 40 time constants g(v) / (sigma0 |v|) (exact 1 ms
    updates): F = g(v) sign(v) + sigma2 v."""
    f = LuGre()
    for v0 in (-0.3, -1e-3, 2e-4, 5e-3, 0.25, 2.0):
        v = np.full(2, v0)
        z = np.zeros(2)
        tau = np.max(f.g(v) / (f.s0 * abs(v0)))
        for _ in range(int(np.ceil(40 * tau / 1e-3))):
            z = f.step_z(v, z, 1e-3)
        assert_allclose(
            f.force(v, z), f.steady_state_force(v), rtol=1e-9, atol=1e-12, err_msg=f"steady sliding at v = {v0} rad/s"
        )


def test_step_z_is_exact_for_frozen_velocity():
    """Against solve_ivp (Radau, rtol 1e-12) of z' = v - sigma0 |v| z / g(v) at fixed v."""
    f = LuGre()
    for v0, h in ((0.25, 1e-3), (1e-4, 1e-3), (-0.01, 2e-4), (0.0, 1e-3)):
        v, z0 = np.full(2, v0), np.array([3e-6, -4e-6])
        ref = solve_ivp(lambda _t, z, v=v: f.z_dot(v, z), (0, h), z0, method="Radau", rtol=1e-12, atol=1e-16).y[:, -1]
        assert_allclose(f.step_z(v, z0, h), ref, rtol=1e-8, atol=1e-15, err_msg=f"z update at v = {v0}")


def test_presliding_stiffness_is_sigma0():
    """A slow small displacement x from z = 0 (x << Fs / sigma0): (F - sigma1 z' - sigma2 v) / x
    -> sigma0, the bristle stiffness; the slope falls below sigma0 as x approaches Fs / sigma0."""
    f = LuGre()
    v = np.full(2, 1e-6)  # rad/s, << vs
    z, x, h = np.zeros(2), np.zeros(2), 1e-4
    while x[0] < 1e-3 * f.Fs[0] / f.s0[0]:
        z, x = f.step_z(v, z, h), x + v * h
    spring = f.force(v, z) - f.s1 * f.z_dot(v, z) - f.s2 * v
    assert_allclose(spring / x, f.s0, rtol=1e-3, err_msg="presliding stiffness [N m/rad]")
    # displacement comparable to Fs/sigma0 (at rate > vs): the bristles yield, slope < sigma0
    v = np.full(2, 5e-3)
    z, x = np.zeros(2), np.zeros(2)
    while x[0] < 2 * f.Fs[0] / f.s0[0]:
        z, x = f.step_z(v, z, 1e-6), x + v * 1e-6
    assert np.all(f.s0 * z / x < 0.9 * f.s0), "bristles should yield at x ~ 2 Fs / sigma0"
