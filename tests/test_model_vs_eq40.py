"""Pinocchio (bundled URDF) against the paper's eq. 40 with Table 1's numbers."""

import numpy as np
from numpy.testing import assert_allclose

from toolkit import closed_form as cf
from toolkit.consistency import skew_residual


def _rel(x, ref):
    return np.max(np.abs(x - ref)) / np.max(np.abs(ref))


def test_mass_matrix_equals_eq40(dyn, states):
    q, _ = states
    M, M40 = dyn.mass_matrix(q), cf.eq40_mass_matrix(q)
    per_state = np.linalg.norm(M - M40, axis=(1, 2)) / np.linalg.norm(M40, axis=(1, 2))
    assert per_state.max() <= 1e-12, f"M differs from eq. 40 by {per_state.max():.3e} relative"


def test_gravity_equals_eq40(dyn, states):
    q, _ = states
    G, G40 = dyn.gravity(q), cf.eq40_gravity(q)
    assert _rel(G, G40) <= 1e-12, f"G differs from eq. 40 by {_rel(G, G40):.3e} (relative to max |G|)"


def test_gravity_at_zero_is_table1_value(dyn):
    # paper: G1(0) = (m1 + m2) L1 g + m2 L2 g = 60.6 N m (toolkit/PAPER.md §10.2)
    expected = (12.1 + 3.59) * 0.3 * 9.81 + 3.59 * 0.41 * 9.81
    assert_allclose(dyn.gravity(np.zeros(2))[0], expected, rtol=1e-13, err_msg="G1(0) from Table 1")


def test_coriolis_times_dq_equals_printed_and_christoffel(dyn, states):
    q, dq = states
    Cdq = dyn.coriolis_times_dq(q, dq)
    printed = np.einsum("nij,nj->ni", cf.eq40_coriolis_printed(q, dq), dq)
    christoffel = np.einsum("nij,nj->ni", cf.eq40_coriolis_christoffel(q, dq), dq)
    assert_allclose(Cdq, printed, rtol=0, atol=1e-12 * np.abs(printed).max(), err_msg="C dq vs printed eq. 40")
    assert_allclose(Cdq, christoffel, rtol=0, atol=1e-12 * np.abs(printed).max(), err_msg="C dq vs Christoffel")


def test_pinocchio_C_is_christoffel_C(dyn, states):
    q, dq = states
    C, Cc = dyn.coriolis(q, dq), cf.eq40_coriolis_christoffel(q, dq)
    assert _rel(C, Cc) <= 1e-12, f"Pinocchio C vs Christoffel C of eq. 40: {_rel(C, Cc):.3e}"


def test_printed_C_differs_exactly_by_h_matrix(dyn, states):
    """C_printed - C_pinocchio = h(q2) [[-dq2, dq1], [0, 0]], h = m2 L1 L2 sin q2 (exactly)."""
    q, dq = states
    C, Cp = dyn.coriolis(q, dq), cf.eq40_coriolis_printed(q, dq)
    h = 3.59 * 0.3 * 0.41 * np.sin(q[:, 1])
    expected = np.zeros_like(C)
    expected[:, 0, 0] = -h * dq[:, 1]
    expected[:, 0, 1] = h * dq[:, 0]
    diff = Cp - C
    assert np.max(np.abs(diff)) > 1.0, "the printed C should differ visibly from Pinocchio's C"
    assert_allclose(diff, expected, rtol=0, atol=1e-13, err_msg="printed - Pinocchio C is not h[[-dq2, dq1],[0,0]]")
    assert_allclose(cf.printed_minus_christoffel(q, dq), expected, rtol=0, atol=1e-15, err_msg="helper formula")


def test_skew_symmetry_pinocchio_yes_printed_no(dyn, states):
    q, dq = states
    Md = dyn.mass_matrix_dot(q, dq)  # Pinocchio's analytic RNEA derivatives
    r_pin = skew_residual(Md, dyn.coriolis(q, dq))
    r_pr = skew_residual(Md, cf.eq40_coriolis_printed(q, dq))
    assert r_pin <= 1e-9, f"dM/dt - 2C not skew for Pinocchio's C: residual {r_pin:.3e}"
    # N + N^T for the printed C is -4 D_sym with D = C_printed - C: entries 4 h dq2 and 2 h dq1
    h = 3.59 * 0.3 * 0.41 * np.sin(q[:, 1])
    expected = np.max(np.maximum(np.abs(4 * h * dq[:, 1]), np.abs(2 * h * dq[:, 0])))
    assert_allclose(r_pr, expected, rtol=1e-12, err_msg="skew residual of the printed C")
    assert r_pr > 1.0, f"printed C should not be skew-consistent, residual only {r_pr:.3e}"


def test_mass_matrix_dot_matches_closed_form(dyn, states):
    q, dq = states
    Md, Md_cf = dyn.mass_matrix_dot(q, dq), cf.planar2r_point_masses().mass_matrix_dot(q, dq)
    assert_allclose(Md, Md_cf, rtol=0, atol=1e-12 * np.abs(Md_cf).max(), err_msg="dM/dt vs closed form")
