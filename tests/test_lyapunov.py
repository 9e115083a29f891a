"""The last steps of the paper's proof (eqs. 19, 23-24, 26, 30-31, 33-34) against independent
references (finite differences, closed-form identities, hand-written sums), and the full V of
eq. 24 along BSMC runs: the law's state rebuilt from a record reproduces the recorded torque."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

from toolkit import lyapunov, theory
from toolkit.controllers import LAWS
from toolkit.decentralized import Split, decentralize
from toolkit.funnel import PAPER_FUNNEL
from toolkit.runner import run
from toolkit.scenario import paper_scenario

C = np.array([70.0, 50.0])
RNG = np.random.default_rng(2013)


def _smooth(t):
    """Smooth s(t) [1/s], xi(t) [1] (|xi| <= 0.7), W~(t) (2, 3), sigma~(t) (2,) and their exact derivatives."""
    t = np.asarray(t, float)[..., None]
    s, ds = 3 * np.sin(2 * t) + [0.0, 1.0], 6 * np.cos(2 * t) + 0 * t
    xi, dxi = 0.6 * np.cos(1.3 * t) + [0.0, 0.1], -0.78 * np.sin(1.3 * t) + 0 * t
    a = np.array([[1.0, -2.0, 0.5], [0.3, 0.0, -1.5]])
    W, dW = a * np.sin(0.7 * t[..., None]), 0.7 * a * np.cos(0.7 * t[..., None])
    sg, dsg = np.array([0.2, -0.4]) * np.cos(3 * t), -3 * np.array([0.2, -0.4]) * np.sin(3 * t)
    return s, ds, xi, dxi, W, dW, sg, dsg


ETA_F, ETA_S = np.array([1.0, 2.0]), np.array([0.1, 0.3])


def test_eq24_parts_and_eq23_sum_written_out():
    """Eq. 24's three parts against the formula written out with loops (Gamma = diag(eta_f)), and
    eq. 23's V = sum_i V_i."""
    s, xi = RNG.normal(size=(5, 2)), RNG.uniform(-0.9, 0.9, (5, 2))
    W, sg = RNG.normal(size=(5, 2, 4)), RNG.normal(size=(5, 2))
    V_s, V_W, V_sig = theory.eq24(s, xi, W, ETA_F, sg, ETA_S)
    for k in range(5):
        for i in range(2):
            Gi = np.linalg.inv(np.diag(np.full(4, ETA_F[i])))
            want = (
                0.5 * s[k, i] ** 2 / (1 - xi[k, i] ** 2) + 0.5 * W[k, i] @ Gi @ W[k, i] + sg[k, i] ** 2 / (2 * ETA_S[i])
            )
            got = V_s[k, i] + V_W[k, i] + V_sig[k, i]
            assert got == pytest.approx(want, rel=1e-13), f"eq. 24 at sample {k}, joint {i}"
    V = theory.eq23(V_s + V_W + V_sig)
    assert_allclose(V, (V_s + V_W + V_sig)[:, 0] + (V_s + V_W + V_sig)[:, 1], rtol=1e-15, err_msg="eq. 23")


def test_eq26_is_the_derivative_of_eq24_and_the_printed_factor_is_not():
    """Eq. 26 (b = 1) equals the central difference (h = 1e-5 s) of eq. 24 along smooth s, xi, W~,
    sigma~ (W^' = -W~', sigma^' = -sigma~'), to 1e-7 of its scale; the printed factor 2 on the cross
    term does not (its gap is the cross term, here up to ~1 1/s^3)."""
    t, h = np.linspace(0.1, 3.0, 60), 1e-5

    def V(tt):
        s, _, xi, _, W, _, sg, _ = _smooth(tt)
        return sum(theory.eq24(s, xi, W, ETA_F, sg, ETA_S))

    fd = (V(t + h) - V(t - h)) / (2 * h)
    s, ds, xi, dxi, W, dW, sg, dsg = _smooth(t)
    exact = theory.eq26(s, ds, xi, dxi, W, -dW, ETA_F, sg, -dsg, ETA_S)
    scale = np.abs(fd).max()
    assert_allclose(exact, fd, rtol=0, atol=1e-7 * scale, err_msg="eq. 26 (b = 1) vs finite differences of eq. 24")
    printed = theory.eq26(s, ds, xi, dxi, W, -dW, ETA_F, sg, -dsg, ETA_S, cross=2.0)
    assert np.abs(printed - fd).max() > 1e-2 * scale, "the printed factor 2 should not be the derivative"


def test_eq30_slacks_are_the_closed_forms():
    """Eq. 30 with W~ = W* - W^: the slacks are varsigma^2/(|s| + varsigma), eta'_f ||W^||^2 / 2 and
    eta'_sigma sigma^^2 / 2 (so each inequality holds for every argument), on 2000 random draws."""
    n = 2000
    s, vs = RNG.normal(scale=5, size=(n, 2)), RNG.uniform(0.01, 10, (n, 2))
    Ws, Wh = RNG.normal(size=(2, 6)), RNG.normal(scale=3, size=(n, 2, 6))
    ss, sh = RNG.uniform(0, 1, 2), RNG.normal(scale=2, size=(n, 2))
    efl, esl = np.array([0.01, 0.1]), np.array([0.001, 0.002])
    a, b, c = theory.eq30(s, vs, Ws - Wh, Wh, Ws, ss - sh, sh, ss, efl, esl)
    assert_allclose(a, vs**2 / (np.abs(s) + vs), rtol=1e-9, atol=1e-12, err_msg="eq. 30 (a)")
    assert_allclose(b, efl * np.sum(Wh * Wh, axis=-1) / 2, rtol=1e-9, atol=1e-12, err_msg="eq. 30 (b)")
    assert_allclose(c, esl * sh * sh / 2, rtol=1e-9, atol=1e-14, err_msg="eq. 30 (c)")
    assert (a > 0).all() and (b >= -1e-12).all() and (c >= -1e-15).all()


def test_eq31_lines_and_mu_by_hand():
    """Eq. 31's second line and mu against the sums written out for two joints, and first <= second
    (eq. 30) on random draws; with W~ = sigma~ = 0 the second line is -sum c s^2/(1 - xi^2) + mu."""
    n = 500
    s, xi = RNG.normal(size=(n, 2)), RNG.uniform(-0.95, 0.95, (n, 2))
    Ws, Wh = RNG.normal(size=(2, 4)), RNG.normal(size=(n, 2, 4))
    ss, sh = np.array([0.02, 0.09]), RNG.uniform(0, 3, (n, 2))
    k, efl, esl, rho = np.array([2.0, 2.0]), np.array([0.01, 0.1]), np.array([0.001, 0.001]), np.array([0.005, 0.01])
    Wt, st = Ws - Wh, ss - sh
    mu = theory.eq31_mu(Ws, ss, efl, esl, k, rho)
    want_mu = sum(efl[i] * Ws[i] @ Ws[i] / 2 + esl[i] * ss[i] ** 2 / 2 + ss[i] * k[i] / rho[i] for i in range(2))
    assert mu == pytest.approx(want_mu, rel=1e-13), "mu of eq. 31"
    first, second = theory.eq31(s, xi, Wt, Wh, st, sh, k, efl, esl, Ws, ss, k, rho)
    want = -np.sum(k * s**2 / (1 - xi**2), axis=1) - np.sum(efl * np.sum(Wt * Wt, -1) / 2 + esl * st**2 / 2, 1) + mu
    assert_allclose(second, want, rtol=1e-12, err_msg="eq. 31, second line")
    assert (first <= second + 1e-12 * np.abs(second)).all(), "eq. 30 gives first <= second"
    _, zero = theory.eq31(s, xi, 0 * Wt, Wh, 0 * st, sh, k, efl, esl, Ws, ss, k, rho)
    assert_allclose(zero, -np.sum(k * s**2 / (1 - xi**2), axis=1) + mu, rtol=1e-12)


def test_eq34_integrates_eq33():
    """Eq. 34's envelope solves V' = -C V + mu with V(0) (central differences, h = 1e-3 s, to 1e-9 of
    its scale) and stays below V(0) + mu/C; eq. 33 holds on a V that decays faster than the bound and
    fails on the same V reversed in time."""
    C, mu, V0 = 0.002, 63.6, 561.9
    t, h = np.linspace(0.0, 10.0, 101), 1e-3
    env, loose = theory.eq34(t, V0, C, mu)
    assert env[0] == pytest.approx(V0, rel=1e-12), "eq. 34 at t = 0 (mu / C = 3e4 cancels)"
    d = (theory.eq34(t + h, V0, C, mu)[0] - theory.eq34(t - h, V0, C, mu)[0]) / (2 * h)
    assert_allclose(d, -C * env + mu, rtol=0, atol=1e-9 * np.abs(d).max(), err_msg="eq. 34 solves eq. 33's ODE")
    assert (env <= loose).all()
    V = V0 * np.exp(-3.0 * t)
    dV = -3.0 * V
    ok, _ = theory.eq33(dV, V, C, mu)
    bad, excess = theory.eq33(-dV[::-1] + 2 * mu, V[::-1], C, mu)
    assert ok.all() and not bad.any() and (excess > 0).all()


def _trajectory(t):
    """q(t) = q_d(t) + e(t) (Section 4's reference, a smooth error inside the funnel) and its first
    two derivatives [rad, rad/s, rad/s^2], (K, 2)."""
    t = np.asarray(t, float)[:, None]
    w, a, b = 2.5132, np.array([0.03, -0.02]), np.array([3.0, 7.0])
    qd, dqd, ddqd = 0.1 * np.sin(w * t) + 0 * a, 0.1 * w * np.cos(w * t) + 0 * a, -0.1 * w * w * np.sin(w * t) + 0 * a
    e, de, dde = a * np.cos(b * t), -a * b * np.sin(b * t), -a * b * b * np.cos(b * t)
    return (qd + e, dqd + de, ddqd + dde), (qd, dqd, ddqd)


def test_eq19_against_finite_differences_of_eq9(scorbot, dyn):
    """Eq. 19's s' (u from the plant's inverse dynamics, eq. 1 frictionless; F_u of eq. 5 from the
    frozen split; Theta, Lambda of eqs. 17-18) against the central difference (h = 1e-5 s) of s of
    eq. 9 along the same smooth trajectory, to 1e-6 of its scale."""
    t, h = np.linspace(0.0, 2.0, 201), 1e-5
    m, d = scorbot.model, scorbot.model.createData()

    def s_of(tt):
        (q, dq, _), (qd, dqd, _) = _trajectory(tt)
        rho, drho, _ = PAPER_FUNNEL(tt)
        xi = (q - qd) / rho
        return C * xi + ((dq - dqd) - xi * drho) / rho

    fd = (s_of(t + h) - s_of(t - h)) / (2 * h)
    (q, dq, ddq), (qd, dqd, ddqd) = _trajectory(t)
    u = np.array([pin.rnea(m, d, a, b, c) for a, b, c in zip(q, dq, ddq, strict=True)])
    res = decentralize(dyn, Split(), q, dq, ddq)
    assert_allclose(res.tau, u, rtol=0, atol=1e-9, err_msg="the split's eq. 1 torque is RNEA's")
    F_u = -(res.C_local * dq + res.G_local + res.R) / res.M_local
    rho, drho, ddrho = PAPER_FUNNEL(t)
    e, de = q - qd, dq - dqd
    xi, dxi = e / rho, (de - (e / rho) * drho) / rho
    theta = C * (de - xi * drho)
    lam = -(dxi * drho + xi * ddrho) - (de * drho - xi * drho * drho) / rho
    ds = theory.eq19(u, res.M_local, ddqd, theta, F_u, lam, rho)
    assert_allclose(ds, fd, rtol=0, atol=1e-6 * np.abs(fd).max(), err_msg="eq. 19 vs finite differences of eq. 9")


@pytest.fixture(scope="module", params=["printed", "consistent"])
def bsmc_run(request):
    rec = run(paper_scenario("bsmc").with_changes([f"controller.reading={request.param}", "duration=1.5"]))
    assert rec.complete, rec.meta["stop_reason"]
    return request.param, rec


def test_rebuilt_state_reproduces_the_recorded_torque(bsmc_run):
    """The law's compiled step called on the recorded samples, from W^(0) = 0, sigma^(0) = 0, gives the
    recorded torque to 1e-12 N m at every sample, the recorded V, s, xi signals, and the final W^,
    sigma^ of the record's meta (to 1e-12)."""
    reading, rec = bsmc_run
    rb = lyapunov.rebuild(rec)
    assert rb.u.shape == rec.u.shape and rb.W_hat.shape == (rec.steps, 2, 25)
    assert rb.u_error <= 1e-12, f"{reading}: rebuilt u differs from the record by {rb.u_error:.3g} N m"
    assert_allclose(rb.u, rec.u, rtol=0, atol=1e-12)
    for name in ("V", "s", "xi"):
        assert_allclose(rb.signals[name], rec.signals[name], rtol=0, atol=1e-12, err_msg=name)
    fin = rec.meta["controller"]["final_estimates"]
    assert_allclose(rb.W_hat[-1], fin["W_hat"], rtol=0, atol=1e-12, err_msg="final W^")
    assert_allclose(rb.sigma_hat[-1], fin["sigma_hat"], rtol=0, atol=1e-12, err_msg="final sigma^")
    assert np.abs(rb.W_hat[-1]).max() > 0.1, "the estimates moved (the check is not on zeros)"


def test_a_wrong_state_is_caught_by_the_torque_check(bsmc_run):
    """The torque check can fail: the same rebuild with the other reading's step differs from the
    record by far more than 1e-12 N m."""
    reading, rec = bsmc_run
    other = "consistent" if reading == "printed" else "printed"
    sc = paper_scenario("bsmc").with_changes([f"controller.reading={other}", "duration=1.5"])
    fake = dataclasses.replace(rec, meta=dict(rec.meta, scenario=sc.to_dict()))
    assert lyapunov.rebuild(fake).u_error > 1e-6


def test_full_V_along_bsmc_by_hand(bsmc_run, scorbot):
    """V of eq. 24 (evaluate) against the three parts written out from the rebuilt W^, sigma^ and the
    recorded s, xi; its barrier part equals the recorded signal V; C = 0.002 1/s (eq. 32-33 with
    Section 4's gains) and mu by eq. 31 at rho_ss; eq. 33's count from V's central differences."""
    reading, rec = bsmc_run
    sc = paper_scenario("bsmc").with_changes([f"controller.reading={reading}", "duration=1.5"])
    _, _, fit = lyapunov.star_weights(sc, scorbot)
    rb = lyapunov.rebuild(rec)
    ev = lyapunov.evaluate(rec, fit, rb)
    s, xi = rec.signals["s"], rec.signals["xi"]
    Wt, st = fit.W[None] - rb.W_hat, fit.eps_max[None] - rb.sigma_hat
    eta_s = np.array([0.1, 0.1])
    V = np.sum(0.5 * s**2 / (1 - xi**2) + 0.5 * np.sum(Wt * Wt, axis=-1) / 1.0 + st**2 / (2 * eta_s), axis=1)
    assert_allclose(ev.V, V, rtol=1e-12, err_msg="V of eqs. 23-24")
    assert_allclose(ev.V_s, rec.signals["V"], rtol=1e-12, err_msg="the recorded barrier part")
    assert ev.C == pytest.approx(0.002, rel=1e-12)
    efl = np.array([0.01, 0.1])
    mu = np.sum(efl * np.sum(fit.W**2, axis=1) / 2 + 0.001 * fit.eps_max**2 / 2 + fit.eps_max * 2.0 / 0.005)
    assert ev.mu == pytest.approx(mu, rel=1e-12)
    dV = (V[2:] - V[:-2]) / 2e-3
    assert int(ev.holds33.sum()) == int(np.sum(dV <= -0.002 * V[1:-1] + mu))
    summ = ev.summary(late=1.0)
    assert summ["eq33"]["n"] == rec.steps - 2 and 0 <= summ["eq33"]["k"] <= summ["eq33"]["n"]
    assert summ["eq30_a"]["k"] == summ["samples"], "eq. 30 (a) is an identity"
    assert summ["eps_within_sigma_star_where_eq33_fails"]["n"] == summ["eq33"]["n"] - summ["eq33"]["k"]
    head = ev.until(1.0).summary(late=0.5)
    assert head["samples"] == 999 and head["eq33"]["k"] == int(ev.holds33[:999].sum()), "samples 1..999 of t <= 1 s"


def test_rebuild_refuses_a_law_without_estimates():
    rec = run(paper_scenario("pd").set("duration", 0.01))
    assert LAWS["pd"].unpack is None
    with pytest.raises(ValueError, match="no estimates"):
        lyapunov.rebuild(rec)


def test_audit_item_writes_eq33_table(tmp_path):
    """The audit item (0.3 s runs): one row per reading and sigma* reading in eq33_bsmc.csv, counts
    consistent with the JSON, sigma* of the run the largest |eps| along it (so that every sample meets
    eq. 22's premise), every verdict computed by the registry's claims from the numbers it stores."""
    import csv
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "analyses"))
    import audit_theory
    from audit_common import Context

    from toolkit.claims_registry import decide_key

    it = audit_theory.item_bsmc_V(Context(tmp_path, tmp_path, 0.3, quiet=True))
    with open(tmp_path / "eq33_bsmc.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["reading"], r["sigma_star_from"], float(r["period_s"])) for r in rows] == [
        ("printed", "fit", 1e-3),
        ("printed", "run", 1e-3),
        ("consistent", "fit", 1e-3),
        ("consistent", "run", 1e-3),
        ("printed", "fit", 1e-3),
        ("printed", "fit", 1e-4),
    ]
    assert [int(r["samples"]) for r in rows] == [298] * 5 + [2998], "interior samples of 0.3 s at 1 and 10 kHz"
    for r in rows[:4]:
        v = it["measured"][f"{r['reading']}, sigma* of the {r['sigma_star_from']}"]
        assert int(r["eq33_holds"]) == v["eq33"]["k"] and int(r["samples"]) == v["samples"]
        assert float(r["eq33_ci_lo"]) <= float(r["eq33_share"]) <= float(r["eq33_ci_hi"])
        assert float(r["u_rebuilt_error_N_m"]) <= 1e-12
        if r["sigma_star_from"] == "run":
            assert float(r["eps_within_sigma_star_share"]) == 1.0
    assert [c["key"] for c in it["claims"]] == ["eq33-bsmc", "eq31-bsmc", "eq30-bsmc", "eq34-bsmc"]
    for c, f in zip(it["claims"], it["findings"], strict=True):
        assert decide_key(c["key"], c["numbers"]).verdict == f["verdict"]


def test_eq22_residual_along_a_run_converges_to_the_plants(scorbot):
    """eps = F_Lambda - W*^T Phi along a BSMC run (evaluate: F_Lambda from eq. 19 with s' by central
    differences) against F_Lambda from the plant's own acceleration (eq. 5 with Lambda of eq. 18,
    q'' from Pinocchio's ABA with the recorded torque; frictionless plant, 1 s): the gap is first
    order in the period (the held torque jumps at the samples): at 0.1 ms it is within 3 % of eps's
    scale, and it shrinks 5-20 times from 1 ms to 0.1 ms (measured 10x)."""
    m, d = scorbot.model, scorbot.model.createData()

    def gap(T):
        sc = paper_scenario("bsmc").with_changes(["plant.friction.model=none", "duration=1", f"period={T}"])
        rec = run(sc)
        assert rec.complete, rec.meta["stop_reason"]
        _, _, fit = lyapunov.star_weights(sc, scorbot)
        ev = lyapunov.evaluate(rec, fit)
        K, I = rec.steps, slice(1, rec.steps - 1)
        ddq = np.array([pin.aba(m, d, rec.q[k], rec.dq[k], rec.u[k]) for k in range(1, K - 1)])
        M_n = np.array(rec.meta["controller"]["parameters"]["M_n"]["value"])
        rho, drho, ddrho = PAPER_FUNNEL(rec.t[I])
        e, de = (rec.q - rec.q_des)[I], (rec.dq - rec.dq_des)[I]
        xi = e / rho
        dxi = (de - xi * drho) / rho
        lam = -(dxi * drho + xi * ddrho) - (de * drho - xi * drho * drho) / rho
        net = lyapunov.RBFNetwork(sc.controller.rbf)
        phi = np.array([net.phi(a, b) for a, b in zip(rec.q[I], rec.dq[I], strict=True)])
        ref = ddq - rec.u[I] / M_n + lam - np.einsum("kiu,iu->ki", phi, fit.W)
        return np.abs(ev.eps - ref).max(axis=0), np.abs(ref).max(axis=0)

    g3, _ = gap(1e-3)
    g4, scale = gap(1e-4)
    assert np.all(g4 <= 0.03 * scale), f"gap {g4} rad/s^2 at 0.1 ms, scale {scale}"
    assert np.all((5 <= g3 / g4) & (g3 / g4 <= 20)), f"first order in T: {g3} -> {g4}"
