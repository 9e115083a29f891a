"""Checks against independent computations: the chattering measures on hand-made
signals, V of eq. 24 recorded by BSMC recomputed from the recorded s and xi, eq. 32 by hand,
the least-squares W* against an exactly representable target, gravity compensation outside the
controller against G(q) of the closed form (eq. 40), the known-model V check, and the varsigma
criterion on a hand-made study. Every run here lasts at most 0.5 s."""

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

from toolkit import theory
from toolkit.closed_form import eq40_gravity
from toolkit.metric_defs import metrics_of_arrays
from toolkit.metrics import HF_WINDOW, JUMP_THRESHOLD, METRIC_UNITS, record_funnel, run_metrics
from toolkit.rbf import RBFDesign, RBFNetwork
from toolkit.runner import run
from toolkit.scenario import paper_scenario

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "analyses"))


def _chatter(u, lo_k=0, hw=51, threshold=1.0):
    """The chattering measures of toolkit.metric_defs written out with numpy, over the steps k >= lo_k
    of u (K,): TV and the jump share over pairs (k - 1, k) both in the window, the RMS about the
    centred moving average over the window's centres whose whole window lies in the run."""
    du = np.abs(u[lo_k + 1 :] - u[lo_k:-1])
    h = hw // 2
    centres = [j for j in range(max(lo_k, h), len(u) - h)]
    dev = np.array([u[j] - u[j - h : j + h + 1].mean() for j in centres])
    return {
        "chatter_tv_u": float(du.sum()),
        "chatter_hf_rms_u": float(np.sqrt(np.mean(dev**2))),
        "chatter_jump_fraction": float(np.mean(du > threshold)),
    }


def _compiled(u, period=1e-3, lo=0.0, threshold=1.0):
    """The run loop's accumulation on u (K, 1), with e = 0 and rho = 1, window [lo, end]."""
    K = len(u)
    t = np.arange(K + 1) * period
    M = metrics_of_arrays(t, np.zeros((K + 1, 1)), np.ones((K + 1, 1)), u.reshape(K, 1), lo, t[-1], 51, threshold)
    names = list(METRIC_UNITS)
    return {k: float(M[names.index(k), 0]) for k in ("chatter_tv_u", "chatter_hf_rms_u", "chatter_jump_fraction")}


def test_chatter_measures_on_a_hand_made_signal():
    """u = 2 + 0.5 (-1)^k on 1001 steps: TV = 1000 steps x 1 N m; about its 51-sample centred moving
    average the RMS is ~0.5 N m; every step jumps by 1 N m, not above the 1 N m threshold (fraction 0),
    and by 1.5 N m at amplitude 0.75 (fraction 1). The compiled accumulation of the run loop against
    the numpy form of the same definitions."""
    k = np.arange(1001)
    u = 2.0 + 0.5 * (-1.0) ** k
    m, ref = _compiled(u), _chatter(u)
    assert m["chatter_tv_u"] == pytest.approx(1000.0, rel=1e-12)
    for name in ref:
        assert m[name] == pytest.approx(ref[name], rel=1e-12, abs=1e-15), name
    assert m["chatter_hf_rms_u"] == pytest.approx(0.5, abs=0.01)
    assert m["chatter_jump_fraction"] == 0.0 and JUMP_THRESHOLD == 1.0
    assert _compiled(2.0 + 0.75 * (-1.0) ** k)["chatter_jump_fraction"] == 1.0
    assert HF_WINDOW == 51


def test_chatter_of_a_smooth_signal_is_small():
    """A 0.4 Hz sine of 1 N m sampled at 1 kHz: TV = 4 x amplitude x cycles, tiny HF RMS, no jumps."""
    t = np.arange(0, 10.0, 1e-3)
    m = _compiled(np.sin(2 * np.pi * 0.4 * t))
    assert m["chatter_tv_u"] == pytest.approx(4 * 4.0, rel=2e-3)
    assert m["chatter_hf_rms_u"] < 1e-2
    assert m["chatter_jump_fraction"] == 0.0


def test_bsmc_records_V_of_eq24_from_its_s_and_xi():
    """BSMC's recorded V equals 1/2 s^2 / (1 - xi^2) recomputed from the recorded s and xi, and xi
    from e / rho of the record's states (0.3 s run of the paper's scenario)."""
    rec = run(paper_scenario("bsmc").with_changes(["duration=0.3"]))
    s, xi, V = (rec.signals[k] for k in ("s", "xi", "V"))
    assert_allclose(V, 0.5 * s**2 / (1 - xi**2), rtol=1e-12, atol=0, err_msg="V of eq. 24 (barrier part)")
    K = len(rec.u)
    e = (rec.q - rec.q_des)[:K]
    assert_allclose(xi, e / rec.signals["rho"], rtol=1e-12, atol=1e-15)
    assert_allclose(theory.blf_value(s, xi), V, rtol=1e-12)
    assert "V" in paper_scenario("bsmc").law.signals


def test_blf_derivative_matches_finite_differences():
    """d/dt (1/2 s^2/(1 - xi^2)) along smooth s(t), xi(t) (central differences, h = 1e-6 s)."""
    t, h = np.linspace(0.1, 2.0, 50), 1e-6

    def s_(t):
        return 3 * np.sin(2 * t)

    def xi_(t):
        return 0.6 * np.cos(1.3 * t)

    num = (theory.blf_value(s_(t + h), xi_(t + h)) - theory.blf_value(s_(t - h), xi_(t - h))) / (2 * h)
    ana = theory.blf_derivative(s_(t), 6 * np.cos(2 * t), xi_(t), -0.78 * np.sin(1.3 * t))
    assert_allclose(num, ana, rtol=1e-6, atol=1e-8)


def test_eq32_by_hand():
    """Section 4's gains: C_i = min(2, 0.01 | 0.1, 0.001) = 0.001 1/s; eq. 32 needs c = 0.001,
    eta'_f = 0.002, eta'_sigma = 0.002: all three fail; the rate of eq. 31 is
    min(2 c, eta_f eta'_f, eta_s eta'_s) = min(4, 0.01, 1e-4) = 1e-4 1/s. Gains that satisfy eq. 32
    pass."""
    r = theory.eq32([2, 2], [1, 1], [0.01, 0.1], [0.1, 0.1], [0.001, 0.001])
    assert_allclose(r.C, [0.001, 0.001])
    assert not r.holds.any() and not r.all_hold
    assert r.C_paper == pytest.approx(0.002)
    assert r.rate == pytest.approx(1e-4)
    ok = theory.eq32([1, 1], [1, 1], [2, 2], [1, 1], [2, 2])
    assert ok.all_hold and ok.C_paper == pytest.approx(2.0)


def test_network_fit_recovers_representable_weights():
    """A target that is exactly W^T Phi for known W along a curve: the fit's residual is ~0 and
    its output matches (W itself is not unique on a curve; the output is)."""
    net = RBFNetwork(RBFDesign())
    t = np.linspace(0, 2.5, 600)
    q = np.stack([0.1 * np.sin(2.5 * t), 0.1 * np.sin(2.5 * t)], 1)
    dq = np.stack([0.25 * np.cos(2.5 * t), 0.25 * np.cos(2.5 * t)], 1)
    phi = np.array([net.phi(a, b) for a, b in zip(q, dq, strict=True)])
    rng = np.random.default_rng(0)
    W = rng.normal(size=(2, net.units))
    F = np.einsum("kiu,iu->ki", phi, W)
    fit = theory.network_fit(phi, F, rcond=1e-12)
    assert fit.eps_max.max() < 1e-6 * np.abs(F).max()
    cmp = fit.compare(phi, F, W)
    assert max(cmp["rms_output_error_W_hat_rad_s2"]) < 1e-12


def test_reference_target_is_gravity_over_inertia_at_rest(scorbot):
    """At q_d = 0 with q_d' = q_d'' = 0 and no friction, F = -G(0)/M^ (eq. 40's G1(0) = 60.6 N m)."""
    M_n = np.array([2.0, 0.5])
    F = theory.reference_target(scorbot.model, None, M_n, np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2)))
    assert_allclose(F[0], -eq40_gravity(np.zeros(2)) / M_n, rtol=1e-9)


def test_gravity_compensation_outside_the_controller():
    """plant.gravity_compensation=true: with the zero law the arm is held by G(q_k) alone and
    stays (nearly) at rest, while the recorded u is the controller's 0; without it, it falls.
    Frictionless, 0.2 s, from q = 0."""
    base = ["controller.name=zero", "plant.friction.model=none", "duration=0.2", "initial.q=[0, 0]"]
    held = run(paper_scenario("bsmc").with_changes([*base, "plant.gravity_compensation=true"]))
    fall = run(paper_scenario("bsmc").with_changes(base))
    assert np.all(held.u == 0.0)
    # held exactly up to the hold of G(q_k) over 1 ms
    assert np.abs(held.q).max() < 1e-6, np.abs(held.q).max()
    assert np.abs(fall.q).max() > 0.05
    assert held.meta["plant"]["gravity_compensation"] is not None
    assert held.meta["scenario"]["plant"]["gravity_compensation"]["value"] is True


def test_gravity_compensation_torque_is_eq40_gravity(scorbot):
    """The compensation adds pinocchio's G(q) of the plant's model, which equals eq. 40's G (bundled
    Scorbot) at random states."""
    rng = np.random.default_rng(1)
    d = scorbot.model.createData()
    for q in rng.uniform(-1, 1, size=(20, 2)):
        assert_allclose(pin.computeGeneralizedGravity(scorbot.model, d, q), eq40_gravity(q), rtol=1e-9, atol=1e-9)


def test_known_model_V_check_on_a_short_run():
    """Known model, frictionless, 10 kHz, 0.2 s: the measured V' follows eq. 21 within 5 % on the
    transient and eq. 31's bound holds there (independent: the bound is recomputed from s, xi)."""
    sc = paper_scenario("known_model").with_changes(["plant.friction.model=none", "duration=0.2", "period=1e-4"])
    rec = run(sc)
    K = len(rec.u)
    s, xi = rec.signals["s"], rec.signals["xi"]
    chk = theory.known_model_check(rec.t[:K], s, xi, [70, 50], [70, 50], [1, 1])
    summ = chk.summary(s_floor=0.002)
    assert max(summ["median_relative_gap_dV_measured_vs_eq21"]) < 0.05
    assert max(summ["fraction_dV_above_eq31_bound"]) == 0.0
    bar = 1 - xi[1:-1] ** 2
    assert_allclose(chk.bound_eq31, -(np.array([70, 50]) * s[1:-1] ** 2 + np.abs(s[1:-1])) / bar, rtol=1e-12)


def test_varsigma_criterion_on_a_hand_made_study():
    """The criterion picks the smallest TV among passing rows whose smaller neighbour passes."""
    import audit_gains

    def row(vs, ok, xi, tv):
        return {"varsigma_1_s": vs, "complete": ok, "max_abs_xi_after_1s": [xi, xi], "chatter_tv_u_2_10s_N_m": [tv, 0]}

    study = [row(1, False, 1.2, 0), row(2, True, 0.01, 10), row(3, True, 0.02, 50), row(5, True, 0.6, 1)]
    assert audit_gains.choose_varsigma(study) == 3  # 2 has a failing neighbour, 5 misses the margin
    assert audit_gains.choose_varsigma(study[:1]) is None


def test_metrics_report_chatter_over_the_window():
    """A record's metrics (the run loop's, in its meta) are the numpy definitions over [0.2 T, T]
    (0.3 s SMC run: window from step 60), and the same as its arrays replayed (toolkit.metrics)."""
    rec = run(paper_scenario("smc").with_changes(["duration=0.3"]))
    m = run_metrics(rec)
    replay = run_metrics(rec, funnel=record_funnel(rec))
    for j in range(2):
        ref = _chatter(rec.u[:, j], lo_k=60)
        for k, v in ref.items():
            assert m[j][k] == pytest.approx(v, rel=1e-12), k
        for k in m[j]:
            assert (m[j][k] is None and replay[j][k] is None) or m[j][k] == pytest.approx(replay[j][k], rel=1e-14), k


def test_audit_prefetch_in_forked_workers_equals_in_process(tmp_path):
    """The audit's variant runs made over 2 forked processes equal the same runs made in-process
    (0.1 s runs; the record's arrays and the final W^)."""
    from audit_common import Context

    keys = [("bsmc", ("plant.gravity=0",)), ("smc", ("controller.form=printed",))]
    a = Context(tmp_path, tmp_path, 0.1, quiet=True)
    a.prefetch(keys, workers=2)
    b = Context(tmp_path, tmp_path, 0.1, quiet=True)
    b.prefetch(keys, workers=1)
    for k in keys:
        ra, rb = a.variant(*k[:1], *k[1]), b.variant(*k[:1], *k[1])
        assert_allclose(ra.rec.u, rb.rec.u, rtol=0, atol=0)
        assert_allclose(ra.rec.q, rb.rec.q, rtol=0, atol=0)
        assert_allclose(ra.W_hat, rb.W_hat, rtol=0, atol=0)


def test_logblf_check_holds_on_its_oracle_and_catches_a_rising_V():
    """logblf (estimate exact), frictionless, 10 kHz, 0.2 s: the recorded V satisfies its bound;
    the same check on a V that grows (V reversed in time) reports exceedances."""
    sc = paper_scenario("logblf").with_changes(
        ["controller.estimate=exact", "plant.friction.model=none", "duration=0.2", "period=1e-4"]
    )
    rec = run(sc)
    K = len(rec.u)
    sg = rec.signals
    args = (sg["e"], sg["z2"], sg["rho"], [70, 50], [70, 50])
    ok = theory.logblf_check(rec.t[:K], sg["V"], *args)
    assert max(ok["fraction_dV_above_bound"]) == 0.0
    bad = theory.logblf_check(rec.t[:K], sg["V"][::-1], *args)
    assert min(bad["fraction_dV_above_bound"]) > 0.5
