"""Pinocchio against itself: RNEA, CRBA, ABA, C(q, 0), energy balance."""

import numpy as np
from numpy.testing import assert_allclose


def test_rnea_is_M_ddq_plus_C_dq_plus_G(dyn, states):
    q, dq = states
    ddq = np.random.default_rng(1).uniform(-10, 10, q.shape)
    tau = dyn.rnea(q, dq, ddq)
    ref = (
        np.einsum("nij,nj->ni", dyn.mass_matrix(q), ddq)
        + np.einsum("nij,nj->ni", dyn.coriolis(q, dq), dq)
        + dyn.gravity(q)
    )
    assert_allclose(tau, ref, rtol=0, atol=1e-12 * np.abs(ref).max(), err_msg="RNEA vs M ddq + C dq + G")


def test_coriolis_vanishes_at_rest(dyn, states):
    q, _ = states
    C0 = dyn.coriolis(q, np.zeros_like(q))
    assert_allclose(C0, 0.0, rtol=0, atol=1e-15, err_msg="C(q, 0) must be zero")


def test_crba_columns_from_rnea(dyn, states):
    q, _ = states
    M, M_rnea = dyn.mass_matrix(q), dyn.mass_matrix_from_rnea(q)
    assert_allclose(M, M_rnea, rtol=0, atol=1e-12 * np.abs(M).max(), err_msg="CRBA vs RNEA(q, 0, e_j) - G")
    assert_allclose(M, np.swapaxes(M, 1, 2), rtol=0, atol=0, err_msg="M symmetric")
    assert np.all(np.linalg.eigvalsh(M) > 0), "M positive definite"


def test_aba_is_inverse_dynamics(dyn, states):
    q, dq = states
    tau = np.random.default_rng(2).uniform(-30, 30, q.shape)
    ddq = dyn.aba(q, dq, tau)
    ref = np.linalg.solve(dyn.mass_matrix(q), (tau - dyn.coriolis_times_dq(q, dq) - dyn.gravity(q))[..., None])[..., 0]
    assert_allclose(ddq, ref, rtol=0, atol=1e-11 * np.abs(ref).max(), err_msg="ABA vs M^-1 (tau - C dq - G)")


def test_energy_rate_equals_power_without_friction(dyn, states):
    """dE/dt = dq^T tau along q'' = ABA(q, dq, tau); dE/dt by a central difference of Pinocchio's
    kinetic + potential energy along the flow (h = 1e-5 s, truncation ~h^2 |E'''| plus
    rounding ~eps |E| / h, both below 1e-7 of the power scale)."""
    q, dq = states
    q, dq = q[:2000], dq[:2000]
    tau = np.random.default_rng(3).uniform(-30, 30, q.shape)
    ddq = dyn.aba(q, dq, tau)
    h = 1e-5

    def E(qq, vv):
        T, V = dyn.energy(qq, vv)
        return T + V

    dEdt = (E(q + h * dq + 0.5 * h**2 * ddq, dq + h * ddq) - E(q - h * dq + 0.5 * h**2 * ddq, dq - h * ddq)) / (2 * h)
    power = np.sum(dq * tau, axis=1)
    assert_allclose(dEdt, power, rtol=0, atol=1e-7 * np.abs(power).max(), err_msg="dE/dt vs dq^T tau")


def test_loop_quantities_over_forked_workers_are_identical(dyn, states):
    """The benchmark's 2-process path returns exactly the single-process arrays."""
    q, dq = states
    one = dyn.loop_quantities(q[:4000], dq[:4000], workers=1)
    two = dyn.loop_quantities(q[:4000], dq[:4000], workers=2)
    for a, b, name in zip(one, two, ("M", "C", "tip"), strict=True):
        np.testing.assert_array_equal(a, b, err_msg=name)
