"""Equations the other test files leave implicit, each against a reference written out here: the
inertia bounds of eq. 4 against eq. 40's closed form, the funnel of eqs. 8 and 41 (its derivatives by
finite differences, its printed numbers), the surface of eqs. 6-9 recomputed from a record's states,
and the RBF laws along runs: the network of eqs. 11-12 (numpy), the adaptation of eqs. 28-29 and the
torques of eqs. 27, 35 and 39 written out from the rebuilt estimates (toolkit.lyapunov.rebuild) and
compared with the recorded ones."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from toolkit import lyapunov
from toolkit.coupling import inertia_bounds
from toolkit.decentralized import Split
from toolkit.funnel import PAPER_FUNNEL
from toolkit.params import PAPER_ARM
from toolkit.rbf import RBFNetwork
from toolkit.runner import run
from toolkit.scenario import paper_scenario
from toolkit.spec import plain


def test_eq4_inertia_bounds_are_the_extremes_of_eq40(dyn, scorbot):
    """lambda_l, lambda_h of eq. 4 (M_ii over the joint range, 201 x 201 grid) against eq. 40's
    M11 = (m1 + m2) L1^2 + m2 L2^2 + 2 m2 L1 L2 cos q2 and M22 = m2 L2^2 on the same grid of q2, to 1e-12."""
    b = inertia_bounds(dyn, Split(), scorbot.lower, scorbot.upper)["M_ii_over_joint_range"]
    m1, m2, L1, L2 = (float(getattr(PAPER_ARM, k)) for k in ("m1", "m2", "L1", "L2"))
    q2 = np.linspace(scorbot.lower[1], scorbot.upper[1], 201)
    M11 = (m1 + m2) * L1**2 + m2 * L2**2 + 2 * m2 * L1 * L2 * np.cos(q2)
    assert b["lambda_l"][0] == pytest.approx(M11.min(), rel=1e-12), "lambda_l of joint 1"
    assert b["lambda_h"][0] == pytest.approx(M11.max(), rel=1e-12), "lambda_h of joint 1"
    assert b["lambda_l"][1] == pytest.approx(m2 * L2**2, rel=1e-12) == b["lambda_h"][1], "M22 is constant"


def test_eq8_funnel_derivatives_and_eq41_numbers():
    """Eq. 8's rho', rho'' against central differences of rho (h = 1e-5 s, to 1e-7 of their scale),
    and the paper's eq. 41: rho(t) = 0.195 exp(-4 t) + 0.005 rad on both joints."""
    t, h = np.linspace(0.0, 3.0, 301), 1e-5
    rho, drho, ddrho = PAPER_FUNNEL(t)
    assert_allclose(rho, (0.195 * np.exp(-4 * t) + 0.005)[:, None] * [1, 1], rtol=1e-14, err_msg="eq. 41")
    fd1 = (PAPER_FUNNEL(t + h)[0] - PAPER_FUNNEL(t - h)[0]) / (2 * h)
    fd2 = (PAPER_FUNNEL(t + h)[1] - PAPER_FUNNEL(t - h)[1]) / (2 * h)
    assert_allclose(drho, fd1, rtol=0, atol=1e-7 * np.abs(drho).max(), err_msg="rho' of eq. 8")
    assert_allclose(ddrho, fd2, rtol=0, atol=1e-7 * np.abs(ddrho).max(), err_msg="rho'' of eq. 8")


def _record(law, form, duration=0.5):
    sc = paper_scenario(law).with_changes([f"duration={duration}"])
    if form is not None:
        sc = sc.set(f"controller.{sc.law.variant_key}", form)
    rec = run(sc)
    assert rec.complete, rec.meta["stop_reason"]
    return sc, rec


def test_eqs_6_7_9_surface_from_the_record():
    """BSMC's recorded xi and s against eqs. 6-9 from the record's states: xi = e / rho (eq. 7), and
    s = c xi + xi' with xi' = (e' - xi rho') / rho (eqs. 6, 9), to 1e-12."""
    sc, rec = _record("bsmc", None)
    K = rec.steps
    rho, drho, _ = PAPER_FUNNEL(rec.t[:K])
    e, de = (rec.q - rec.q_des)[:K], (rec.dq - rec.dq_des)[:K]
    c = np.array(plain(sc.controller.c))
    xi = e / rho
    assert_allclose(rec.signals["xi"], xi, rtol=1e-12, atol=1e-15, err_msg="eq. 7")
    assert_allclose(rec.signals["s"], c * xi + (de - xi * drho) / rho, rtol=1e-12, atol=1e-12, err_msg="eqs. 6, 9")


CASES = [("bsmc", "printed"), ("bsmc", "consistent"), ("smc", "consistent"), ("smc", "printed")]
CASES += [("ftsmc", "consistent"), ("ftsmc", "printed")]


def _written_out(law, form, p, rec, rb):
    """(regressor of eq. 28, regressor of eq. 29 or None, torque of eq. 27/35/39) at the samples
    (K, 2), from the record's states, the rebuilt W^ (through F = W^T Phi of the numpy network) and sigma^."""
    K = rec.steps
    e, de = (rec.q - rec.q_des)[:K], (rec.dq - rec.dq_des)[:K]
    ddqd = rec.ddq_des[:K]
    net = RBFNetwork(p.rbf)
    phi = np.array([net.phi(a, b) for a, b in zip(rec.q[:K], rec.dq[:K], strict=True)])
    F = np.einsum("kiu,kiu->ki", phi, rb.W_hat)  # eq. 12 with eq. 11's units
    M_n = np.array(rec.meta["controller"]["parameters"]["M_n"]["value"])
    g = {k: np.array(plain(getattr(p, k)), float) for k in ("c", "k", "varsigma", "beta", "gamma", "K1", "K2", "zeta")
         if hasattr(p, k)}  # fmt: skip
    sh = rb.sigma_hat
    if law == "bsmc":
        rho, drho, _ = PAPER_FUNNEL(rec.t[:K])
        xi = e / rho
        dxi = (de - xi * drho) / rho
        s = g["c"] * xi + dxi
        bar = 1 - xi**2
        b = 2.0 if form == "printed" else 1.0
        theta = g["c"] * (de - xi * drho)
        u = M_n * (-F - g["k"] * rho * s + ddqd - theta - sh * s / (bar * (np.abs(s) + g["varsigma"]))
                   - b * rho * s * xi * dxi / bar)  # fmt: skip
        rW = s / rho if form == "printed" else s / (rho * bar)
        return phi, F, rW, s * s / (rho * bar * (np.abs(s) + g["varsigma"])), u
    if law == "smc":
        s = de + g["c"] * e
        ce = 1.0 if form == "consistent" else 0.0
        u = M_n * (-F - g["k"] * s - ce * g["c"] * de + ddqd - sh * s / (np.abs(s) + g["varsigma"]))
        return phi, F, s, s * s / (np.abs(s) + g["varsigma"]), u
    S = e + g["beta"] * np.abs(de) ** g["gamma"] * np.sign(de)
    terms = (np.abs(de) ** (2 - g["gamma"]) * np.sign(de) / (g["beta"] * g["gamma"]) + g["K1"] * S
             + g["K2"] * np.abs(S) ** g["zeta"] * np.sign(S))  # fmt: skip
    u = M_n * (ddqd - F - terms) if form == "consistent" else F - M_n * (ddqd + terms)
    return phi, F, S, None, u


@pytest.mark.parametrize("law,form", CASES)
def test_rbf_laws_follow_eqs_11_12_28_29_and_their_torque(law, form):
    """Along a 0.5 s run of each RBF law and form, from the estimates rebuilt from the record: the
    law's F = W^T Phi equals eqs. 11-12 evaluated with numpy (1e-12 of its scale); each W^ and sigma^
    step is the explicit Euler step of eqs. 28-29 written out (W^_k - W^_k-1 = T Gamma (r_k-1 Phi_k-1 -
    eta' W^_k-1), 1e-12 of the step's scale), with the regressors of BSMC's reading, SMC's (rho = 1,
    1 - xi^2 = 1) and FTSMC's (S); and the torque of eq. 27 / 35 / 39 written out from them equals the
    recorded one to 1e-12 N m (measured: 7e-14 N m)."""
    sc, rec = _record(law, form)
    p = sc.controller
    rb = lyapunov.rebuild(rec)
    phi, F, rW, rS, u = _written_out(law, form, p, rec, rb)
    assert_allclose(rb.signals["F_hat"], F, rtol=0, atol=1e-12 * max(1.0, np.abs(F).max()), err_msg="eqs. 11-12")
    T = float(sc.period)
    ef, efl = np.array(plain(p.eta_f)), np.array(plain(p.eta_f_leak))
    dW = rb.W_hat[1:] - rb.W_hat[:-1]
    want = T * ef[None, :, None] * (rW[:-1, :, None] * phi[:-1] - efl[None, :, None] * rb.W_hat[:-1])
    scale = np.abs(want).max()
    assert scale > 1e-6, "the estimates move"
    assert_allclose(dW, want, rtol=0, atol=1e-12 * scale, err_msg=f"eq. 28 ({law} {form})")
    if rS is not None:
        es, esl = np.array(plain(p.eta_s)), np.array(plain(p.eta_s_leak))
        dS = rb.sigma_hat[1:] - rb.sigma_hat[:-1]
        wantS = T * es * (rS[:-1] - esl * rb.sigma_hat[:-1])
        assert_allclose(dS, wantS, rtol=0, atol=1e-12 * np.abs(wantS).max(), err_msg=f"eq. 29 ({law} {form})")
    worst = float(np.abs(u - rec.u).max())
    assert worst <= 1e-12, f"{law} {form}: the written-out torque differs from the record by {worst:.3g} N m"
