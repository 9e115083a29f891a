"""The paper's controllers: eqs. 16-21 as oracles, BSMC's guarantee on the paper's scenario, and
faults. The error transformation of eqs. 7, 9, 17, 18 is written out here (:func:`transform`), apart
from the laws' compiled steps, as the reference they are checked against."""

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

from toolkit import InputError
from toolkit.controllers import BSMC, FTSMC, LAWS, PAPER_BSMC, PAPER_FTSMC, PAPER_SMC, SMC
from toolkit.controllers.base import leaf_names, pack_params
from toolkit.decentralized import Split, decentralize
from toolkit.funnel import PAPER_FUNNEL
from toolkit.rbf import RBFDesign, RBFNetwork
from toolkit.runner import build, run
from toolkit.sampling import random_states
from toolkit.scenario import paper_scenario
from toolkit.spec import set_key

C = np.array([70.0, 50.0])


def transform(e, de, rho, drho, ddrho, c):
    """(xi, xi', s, Theta, Lambda) of eqs. 7, 9, 17, 18, element-wise."""
    xi = e / rho
    dxi = (de - xi * drho) / rho
    s = c * xi + dxi
    theta = c * (de - xi * drho)
    lam = -(dxi * drho + xi * ddrho) - (de * drho - xi * drho * drho) / rho
    return xi, dxi, s, theta, lam


def call_step(name, variant, t, q, dq, qd, dqd, ddqd, M_n):
    """The law's compiled step at one sample, from its first (state at t = 0): (kind, u (2,))."""
    law = LAWS[name]
    params = law.params()
    p = pack_params(params, 2)
    for k, v in law.derived(params, np.asarray(M_n)).items():
        j = leaf_names(law.params).index(k)
        p[2 * j : 2 * j + 2] = v
    st = law.init(law.initial_state(params, 2), 2) if law.init is not None else law.initial_state(params, 2)
    rho, drho, ddrho = (np.ascontiguousarray(x) for x in PAPER_FUNNEL(t))
    u, sig, stop = np.zeros(2), np.full((len(law.signals), 2), np.nan), np.zeros(2)
    args = (q, dq, q - qd, dq - dqd, qd, dqd, ddqd, rho, drho, ddrho)
    kind = law.step(p, law.variant_index(variant), t, *args, st, u, sig, True, stop)
    return kind, u


def _e(t):
    """A smooth error trajectory and its first two derivatives [rad, rad/s, rad/s^2]."""
    t = np.asarray(t, dtype=float)[:, None]
    a, w = np.array([0.03, -0.02]), np.array([3.0, 7.0])
    return (
        a * np.sin(w * t) + 0.01 * np.cos(2 * t),
        a * w * np.cos(w * t) - 0.02 * np.sin(2 * t),
        -a * w * w * np.sin(w * t) - 0.04 * np.cos(2 * t),
    )


def test_surface_derivative_eq16_matches_finite_differences():
    """s of eq. 9 differentiated numerically (central, h = 1e-5 s) equals eq. 16:
    s' = (e'' + Theta + Lambda) / rho with Theta, Lambda of eqs. 17-18."""
    t = np.linspace(0.0, 3.0, 301)
    h = 1e-5

    def s_of(tt):
        e, de, _ = _e(tt)
        return transform(e, de, *PAPER_FUNNEL(tt), C)[2]

    fd = (s_of(t + h) - s_of(t - h)) / (2 * h)
    e, de, dde = _e(t)
    rho, drho, ddrho = PAPER_FUNNEL(t)
    _, _, _, theta, lam = transform(e, de, rho, drho, ddrho, C)
    formula = (dde + theta + lam) / rho
    assert_allclose(fd, formula, rtol=0, atol=1e-6 * np.abs(formula).max(), err_msg="eq. 16 vs finite differences")


def test_eq5_F_u_from_the_split(dyn, scorbot):
    """q_i'' = F_ui + M_i^-1 u_i (eq. 5) with F_ui = -M_i^-1 [C_i q_i' + G_i + R_i + F_fi + F_di]
    from the decentralized split, u from eq. 1; so eq. 19 follows from eq. 16 (F_Lambda = F_u + Lambda)."""
    q, dq = random_states(scorbot, 1000, seed=8)
    ddq = np.random.default_rng(9).uniform(-5, 5, q.shape)
    Ff = np.full(q.shape, 0.05)
    res = decentralize(dyn, Split(), q, dq, ddq, friction=Ff)
    F_u = -(res.C_local * dq + res.G_local + res.R + res.friction) / res.M_local
    assert_allclose(F_u + res.tau / res.M_local, ddq, rtol=0, atol=1e-10 * np.abs(ddq).max(), err_msg="eq. 5")


def test_known_model_law_gives_eq21_at_every_sample(scorbot):
    """Eq. 20 with the exact model (frictionless plant): right after each sample the simulated
    s' equals -k s - g sgn(s) (eq. 21), s' from the plant's actual acceleration through eq. 16."""
    sc = paper_scenario("known_model").with_changes(["controller.g=0.5", "plant.friction.model=none", "duration=1"])
    rec = run(sc)
    m = scorbot.model
    d = m.createData()
    ddq = np.array([pin.aba(m, d, rec.q[k], rec.dq[k], rec.u[k]) for k in range(rec.steps)])
    rho, drho, ddrho = PAPER_FUNNEL(rec.t[:-1])
    e, de, dde = rec.q[:-1] - rec.q_des[:-1], rec.dq[:-1] - rec.dq_des[:-1], ddq - rec.ddq_des[:-1]
    _, _, s, theta, lam = transform(e, de, rho, drho, ddrho, C)
    ds = (dde + theta + lam) / rho
    target = -C * s - 0.5 * np.sign(s)
    assert_allclose(ds, target, rtol=0, atol=1e-8 * np.abs(target).max(), err_msg="eq. 21 at the samples")


def test_ftsmc_model_law_gives_the_scaled_reaching_law_eq38(scorbot):
    """Eq. 38 with the exact model (frictionless plant, 1 s): right after each sample the simulated
    FTSMC surface of eq. 36, S = e + beta sig(e')^gamma, has S' = e' + beta gamma |e'|^(gamma-1) e''
    (e'' from the plant's actual acceleration, Pinocchio's ABA with the recorded torque) equal to the
    reaching law of eq. 37 scaled by beta gamma |e'|^(gamma-1), -beta gamma |e'|^(gamma-1)
    (K1 S + K2 sig(S)^zeta), to 1e-8 of its scale; the law's gains are FTSMC's."""
    from toolkit.controllers.ftsmc import sig

    rec = run(paper_scenario("ftsmc_model").with_changes(["plant.friction.model=none", "duration=1"]))
    assert rec.complete, rec.meta["stop_reason"]
    p = PAPER_FTSMC
    beta, gamma, K1, K2, zeta = (
        np.array([float(x) for x in getattr(p, k)]) for k in ("beta", "gamma", "K1", "K2", "zeta")
    )
    assert rec.meta["controller"]["parameters"]["K1"]["value"] == K1.tolist()
    m, d = scorbot.model, scorbot.model.createData()
    ddq = np.array([pin.aba(m, d, rec.q[k], rec.dq[k], rec.u[k]) for k in range(rec.steps)])
    e, de, dde = rec.q[:-1] - rec.q_des[:-1], rec.dq[:-1] - rec.dq_des[:-1], ddq - rec.ddq_des[:-1]
    S = e + beta * sig(de, gamma)
    assert_allclose(S, rec.signals["s"], rtol=1e-12, atol=1e-15, err_msg="eq. 36 recorded")
    dS = de + beta * gamma * np.abs(de) ** (gamma - 1) * dde
    target = -beta * gamma * np.abs(de) ** (gamma - 1) * (K1 * S + K2 * sig(S, zeta))
    assert_allclose(dS, target, rtol=0, atol=1e-8 * np.abs(target).max(), err_msg="eq. 38 realises eq. 37 (scaled)")
    assert np.abs(target).max() > 1e-3, "the check is not on zeros"


def test_known_model_s_follows_eq21_between_samples(scorbot):
    """With u held over each sample T, s(t_k) follows the held-input discretisation of eq. 21,
    s_k+1 = s_k + T (-k s_k - g sgn(s_k)), up to a one-step residual of second order: within a
    sample s'' ~ c s' (Theta' = c e''), so the residual is O(c T) |T s'_k| (measured: 1.5 c T at
    T = 1 ms; asserted: <= 2 c T), and it halves when T halves (s follows eq. 21 as T -> 0)."""
    g = np.array([20.0, 20.0])

    def residual(T):
        sc = paper_scenario("known_model").with_changes(
            [f"controller.g={g.tolist()}", "plant.friction.model=none", "duration=0.1", f"period={T}"]
        )
        rec = run(sc)
        s = rec.signals["s"]
        step = T * (-C * s[:-1] - g * np.sign(s[:-1]))
        moving = np.abs(s[:-1]) > 5 * g * T  # the reaching phase
        assert moving.sum() > 20
        rel = np.abs(s[1:] - (s[:-1] + step)) / np.abs(step)
        return np.array([rel[moving[:, i], i].max() for i in range(2)]), s, T

    r1, s1, T1 = residual(1e-3)
    r2, _, _ = residual(5e-4)
    assert np.all(r1 <= 2 * C * T1), f"one-step residual {r1} of the step, bound 2 c T = {2 * C * T1}"
    assert np.all((1.6 <= r1 / r2) & (r1 / r2 <= 2.4)), f"residual should halve with T: {r1} -> {r2}"
    assert np.abs(s1[-20:]).max() <= 2 * g.max() * T1, "s stays in the O(g T) layer after reaching"


def test_rbf_network():
    net = RBFNetwork(RBFDesign())
    assert net.units == 25
    q, dq = np.array([0.2, -0.2]), np.array([0.5, 0.0])  # corners/edges of the lattice
    phi = net.phi(q, dq)
    assert phi.shape == (2, 25) and np.all((phi > 0) & (phi <= 1))
    assert_allclose(phi.max(axis=1), 1.0, rtol=1e-15, err_msg="a unit centred on X gives 1")
    # neighbour one lattice spacing away: exp(-1/2)
    assert_allclose(np.sort(phi[0])[-2], np.exp(-0.5), rtol=1e-12)


@pytest.mark.parametrize("reading", ["printed", "consistent"])
def test_bsmc_keeps_errors_inside_the_funnel(scorbot, reading):
    """What must hold: on the paper's scenario BSMC keeps |xi_i| < 1 for the whole 10 s,
    with every signal bounded."""
    rec = run(paper_scenario("bsmc").set("controller.reading", reading))
    assert rec.complete, rec.meta["stop_reason"]
    rho = PAPER_FUNNEL(rec.t)[0]
    xi = np.abs(rec.q - rec.q_des) / rho
    assert xi.max() < 1.0, f"max |xi| = {xi.max():.3f}"
    for name in ("u", "q", "dq"):
        assert np.isfinite(getattr(rec, name)).all()
    assert np.abs(rec.u).max() < 200, "torques stay bounded [N m]"
    assert np.abs(rec.signals["W_norm"]).max() < 100 and np.abs(rec.signals["sigma_hat"]).max() < 100


@pytest.mark.parametrize("engine", ["pinocchio", "kernels"])
def test_bsmc_refuses_a_start_outside_the_funnel(engine):
    with pytest.raises(InputError, match=r"the start is outside the funnel: \|e_1\(0\)\| / rho_1\(0\) = 1.25 >= 1"):
        run(paper_scenario("bsmc").set("initial.q", [-0.25, 0.05]), engine=engine)


def test_bsmc_stops_cleanly_when_the_funnel_is_left(scorbot):
    """With a thin boundary layer (varsigma = 1/s instead of 10/s) the sampled loop goes unstable
    once rho has narrowed (toolkit/PAPER.md §9; results/audit/): the run stops at the sample where
    |xi| >= 1, the torques recorded so far are finite, the record says when and why.
    (A 40 N m step disturbance, by contrast, does not push the default BSMC out.)"""
    rec = run(paper_scenario("bsmc").with_changes(["controller.varsigma=1.0", "duration=3"]))
    assert not rec.complete and "the error left the funnel" in rec.meta["stop_reason"], rec.meta["stop_reason"]
    stop = rec.meta["stop"]
    assert stop["reason"] == "left the funnel" and stop["value"] >= 1.0 and stop["joint"] in (1, 2), stop
    assert 1.0 <= rec.meta["stop_time"] < 3.0
    assert np.isfinite(rec.u).all() and np.isfinite(rec.signals["xi"]).all()
    assert np.abs(rec.signals["xi"]).max() < 1.0, "recorded samples are those before the violation"


@pytest.mark.parametrize(
    "make",
    [
        lambda r: BSMC(r, set_key(PAPER_BSMC, "varsigma", 0.0)),
        lambda r: BSMC(r, set_key(PAPER_BSMC, "c", -1.0)),
        lambda r: BSMC(r, reading="other"),
        lambda r: SMC(r, set_key(PAPER_SMC, "rbf.q_scale", 0.0)),
        lambda r: FTSMC(r, set_key(PAPER_FTSMC, "rbf.grid", 1)),
        lambda r: FTSMC(r, set_key(PAPER_FTSMC, "gamma", 2.0)),
    ],
)
def test_bad_gains_refused(scorbot, make):
    with pytest.raises(InputError):
        make(scorbot)


def test_printed_and_consistent_forms_differ_as_documented(scorbot):
    """Guards the form switches at the first sample (W^ = 0), through the laws' compiled steps: FTSMC
    printed - consistent = -2 M_n q_d'' (the feedback terms are identical); SMC consistent - printed =
    -M_n c e'."""
    q, dq = np.array([0.01, -0.02]), np.array([0.1, 0.05])
    qd, dqd, ddqd = np.array([0.0, 0.0]), np.array([0.2, 0.2]), np.array([-0.5, 0.3])
    M_n = build(paper_scenario("ftsmc")).controller.M_n
    _, ua = call_step("ftsmc", "consistent", 0.0, q, dq, qd, dqd, ddqd, M_n)
    _, ub = call_step("ftsmc", "printed", 0.0, q, dq, qd, dqd, ddqd, M_n)
    assert_allclose(ub - ua, -2 * M_n * ddqd, rtol=1e-12, err_msg="W^ = 0 at the first sample")
    _, u1 = call_step("smc", "consistent", 0.0, q, dq, qd, dqd, ddqd, M_n)
    _, u2 = call_step("smc", "printed", 0.0, q, dq, qd, dqd, ddqd, M_n)
    assert_allclose(u1 - u2, -M_n * C * (dq - dqd), rtol=1e-12)


def test_bsmc_step_is_eq27_at_the_first_sample(scorbot):
    """BSMC's compiled step at t = 0 (W^ = 0, sigma^ = 0) against eq. 27 written out with the
    transformation of eqs. 7, 9, 17: u = M^ [-k rho s + q_d'' - Theta - b rho s xi xi' / (1 - xi^2)],
    b = 2 printed, 1 consistent."""
    q, dq = np.array([0.03, -0.02]), np.array([0.1, 0.05])
    qd, dqd, ddqd = np.array([0.0, 0.0]), np.array([0.25, 0.25]), np.array([0.0, 0.0])
    M_n = build(paper_scenario("bsmc")).controller.M_n
    rho, drho, ddrho = PAPER_FUNNEL(0.0)
    xi, dxi, s, theta, _ = transform(q - qd, dq - dqd, rho, drho, ddrho, C)
    for variant, b in (("printed", 2.0), ("consistent", 1.0)):
        kind, u = call_step("bsmc", variant, 0.0, q, dq, qd, dqd, ddqd, M_n)
        want = M_n * (-2.0 * rho * s + ddqd - theta - b * rho * s * xi * dxi / (1 - xi * xi))
        assert kind == 0, f"{variant}: a torque, not a stop or a model request"
        assert_allclose(u, want, rtol=1e-13, atol=0, err_msg=f"eq. 27 at t = 0 ({variant})")
