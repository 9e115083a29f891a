"""The full V of eq. 24 along a recorded BSMC run, and eqs. 22, 23, 30, 31, 33, 34 evaluated on it.

A run record (every sample traced) holds q, q', the reference and rho at every sample t_k, but
not the network's weights W^(t_k) nor sigma^(t_k) (only their final values). The law's compiled
step (``Law.step``, callable from Python) is a function of the sample and of the law's working
state: calling it on the recorded samples in turn, from the law's initial state, rebuilds W^ and
sigma^ at every sample (:func:`rebuild`), and the rebuilt torque equals the recorded one (the tests
ask 1e-12 N m), a check independent of the engine that made the run.

With the least-squares W* of the network along the reference (:func:`star_weights`, eqs. 13-15) and
sigma* = max |eps| of that fit (the bound |eps| <= sigma* of eq. 22, the toolkit's reading), V of
eq. 24 is formed at every sample (W~ = W* - W^, sigma~ = sigma* - sigma^; :func:`toolkit.theory.eq24`,
summed by eq. 23), its derivative V' by central differences of the samples, and eq. 33's
V' <= -C V + mu is counted at the interior samples (:func:`evaluate`), with C of eqs. 32-33 and mu
of eq. 31 as the toolkit reads them: the gain c of eqs. 31-32 is the reaching gain k of eq. 27's
-k rho s term, and the k_i of mu's sigma* k_i / rho_i is the same k (toolkit/PAPER.md §13); mu is
taken at rho = rho_ss (its largest value: the constant eq. 33 needs). V' is the central difference
of the samples, not eq. 26 (:func:`toolkit.theory.eq26` is its derivative; eq. 26 needs s', which a
record holds only through the same differences). The alternative reading of sigma*, the largest
|eps| = |F_Lambda - W*^T Phi| along the run itself, is a fit with that ``eps_max``
(``dataclasses.replace(fit, eps_max=...)``, as the audit does).

The run is sampled (1 kHz) with the torque held between samples and the estimates advanced by
explicit Euler, while eqs. 30-34 are continuous-time statements: the counts are what the sampled
run does, not a test of the proof. Samples of one run are not independent draws, so the Wilson
interval of a count states its resolution, not a sampling guarantee.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from . import theory
from .controllers.base import leaf_names, pack_params
from .rbf import RBFNetwork
from .record import RunRecord
from .spec import plain
from .stats import fraction

__all__ = ["Rebuilt", "rebuild", "law_row", "star_weights", "Eq33Run", "evaluate", "EQ33_LATE"]

EQ33_LATE = 2.0
"""s: the window t >= 2 s (after the funnel's transient: rho is within 3e-4 of rho_ss by then) over
which the shares are also given (choice, the window of the toolkit's other late measures)."""


def _scenario(rec: RunRecord):
    from .scenario import Scenario

    return Scenario.from_dict(rec.meta["scenario"])


def law_row(sc, M_n) -> np.ndarray:
    """The law's row (``Law.step``'s p) for scenario ``sc``: its parameters packed by
    :func:`~toolkit.controllers.base.pack_params`, the derived leaves (M_n) from the controller's
    nominal inertia ``M_n`` (n,) [kg m^2] as the run recorded it."""
    law, params = sc.law, sc.controller
    n = len(M_n)
    p = pack_params(params, n)
    for k, v in law.derived(params, np.asarray(M_n, float)).items():
        j = leaf_names(law.params).index(k)
        p[n * j : n * (j + 1)] = v
    return p


@dataclass(frozen=True)
class Rebuilt:
    """The law's working state along a record, at the control samples k = 0..K-1 (after the step at
    t_k: the estimates the torque u_k used). t (K,) [s]; u (K, n) the rebuilt torques [N m];
    W_hat (K, n, units) [1]; sigma_hat (K, n) [as eq. 29's sigma^, rad/s^2]; signals {name: (K, n)}
    the law's signals at every sample, in its units (``Law.signal_units``); u_error: max |u - the
    recorded u| [N m]."""

    t: np.ndarray
    u: np.ndarray
    W_hat: np.ndarray
    sigma_hat: np.ndarray
    signals: dict
    u_error: float


def rebuild(rec: RunRecord) -> Rebuilt:
    """Call the recorded law's compiled step on every recorded sample in turn, from its initial
    state (W^(0) = 0, sigma^(0) = 0), and unpack its state after each step. Needs a record traced at
    every sample (``toolkit.runner.run``'s) of a law with an ``unpack`` (the RBF laws)."""
    from .metrics import record_funnel

    sc = _scenario(rec)
    law, params = sc.law, sc.controller
    if law.unpack is None:
        raise ValueError(f"law {law.name} has no estimates to rebuild")
    n, K = rec.q.shape[1], rec.steps
    if not np.allclose(np.diff(rec.t[: K + 1]), float(sc.period), rtol=1e-9, atol=0):
        raise ValueError("the record is not traced at every sample")
    M_n = np.asarray(rec.meta["controller"]["parameters"]["M_n"]["value"], float)
    p = law_row(sc, M_n)
    vi = law.variant_index(None if sc.variant is None else sc.variant.value)
    st = law.init(law.initial_state(params, n), n)
    funnel = record_funnel(rec)
    rho_all, drho_all, ddrho_all = funnel(rec.t[:K])
    u, sig, stop = np.zeros(n), np.full((len(law.signals), n), np.nan), np.zeros(2)
    U, S = np.empty((K, n)), np.empty((K, len(law.signals), n))
    W, sg = None, np.empty((K, n))
    for k in range(K):
        q, dq = rec.q[k].copy(), rec.dq[k].copy()
        qd, dqd, ddqd = rec.q_des[k].copy(), rec.dq_des[k].copy(), rec.ddq_des[k].copy()
        rho, drho, ddrho = (np.ascontiguousarray(x[k]) for x in (rho_all, drho_all, ddrho_all))
        kind = law.step(p, vi, float(rec.t[k]), q, dq, q - qd, dq - dqd, qd, dqd, ddqd, rho, drho, ddrho,
                        st, u, sig, True, stop)  # fmt: skip
        if kind != 0:
            raise ValueError(f"the law's step at t = {rec.t[k]:g} s returned kind {kind}, not a torque")
        U[k], S[k] = u, sig
        est = law.unpack(st, n)
        if W is None:
            W = np.empty((K, *est["W_hat"].shape))
        W[k], sg[k] = est["W_hat"], est["sigma_hat"]
    signals = {name: S[:, j, :].copy() for j, name in enumerate(law.signals)}
    return Rebuilt(rec.t[:K].copy(), U, W, sg, signals, float(np.abs(U - rec.u).max()))


def star_weights(sc, robot, stride: int = 10):
    """(Phi (K', n, units), F (K', n) [rad/s^2], :class:`~toolkit.theory.NetworkFit`): the
    least-squares W* for F_Lambda along the scenario's reference (e = 0, eqs. 13-15;
    :func:`toolkit.theory.reference_target`), on every ``stride``-th sample of the run's sample grid."""
    from .controllers._adaptive import nominal_inertia
    from .friction import LuGre
    from .runner import build

    steps = int(round(float(sc.duration) / float(sc.period)))
    t = np.arange(0, steps + 1, stride) * float(sc.period)
    b = build(sc, robot)
    q_d, dq_d, ddq_d = b.reference(t)
    M_n, _ = nominal_inertia(robot)
    fr = LuGre() if sc.plant.friction.model.value == "lugre" else None
    F = theory.reference_target(robot.model, fr, M_n, q_d, dq_d, ddq_d)
    net = RBFNetwork(sc.controller.rbf)
    phi = np.array([net.phi(a, v) for a, v in zip(q_d, dq_d, strict=True)])
    return phi, F, theory.network_fit(phi, F)


@dataclass(frozen=True)
class Eq33Run:
    """Eqs. 23-34 along a BSMC run, at the control samples k = 0..K-1 (V' and the inequalities at
    the interior samples 1..K-2). t (K,) [s]; V_s, V_W, V_sigma (K, n): the parts of eq. 24
    [1/s^2]; V (K,) = eq. 23's sum [1/s^2]; dV (K-2,) central differences of V [1/s^3];
    C [1/s], mu [1/s^3] of eqs. 31-33; holds33, excess33 (K-2,): eq. 33 (:func:`theory.eq33`);
    first31, second31 (K-2,): eq. 31's right sides [1/s^3]; slack30 (3, K-2, n): eq. 30's slacks;
    env34 (K,): eq. 34's envelope [1/s^2]; eps (K-2, n): F_Lambda - W*^T Phi along the run
    (F_Lambda from eq. 19 with s' by central differences and M_i^-1 = M^^-1, the Delta M^-1 u part
    inside F_Lambda as in the toolkit's reading of eq. 26) [rad/s^2]; sigma_star (n,) [rad/s^2];
    W_star_norm (n,); u_error [N m]; reading: the law's reading."""

    t: np.ndarray
    V_s: np.ndarray
    V_W: np.ndarray
    V_sigma: np.ndarray
    V: np.ndarray
    dV: np.ndarray
    C: float
    mu: float
    holds33: np.ndarray
    excess33: np.ndarray
    first31: np.ndarray
    second31: np.ndarray
    slack30: np.ndarray
    env34: np.ndarray
    eps: np.ndarray
    sigma_star: np.ndarray
    W_star_norm: np.ndarray
    u_error: float
    reading: str

    def until(self, t_end: float) -> Eq33Run:
        """The same evaluation restricted to the samples with t <= ``t_end`` [s] (the interior ones of
        that stretch for V' and the inequalities)."""
        m = int(np.searchsorted(self.t, t_end + 1e-12, side="right"))
        if m < 3:
            raise ValueError(f"fewer than 3 samples up to t = {t_end:g} s")
        inner = {k: getattr(self, k)[: m - 2] for k in ("dV", "holds33", "excess33", "first31", "second31", "eps")}
        outer = {k: getattr(self, k)[:m] for k in ("t", "V_s", "V_W", "V_sigma", "V", "env34")}
        return dataclasses.replace(self, slack30=self.slack30[:, : m - 2], **inner, **outer)

    def summary(self, late: float = EQ33_LATE) -> dict:
        """The counts and numbers of the run (JSON-ready): eq. 33's count of samples where it holds
        with its Wilson 95 % interval, over the run and over t >= ``late`` [s]; eq. 31's (the second
        line, the one eq. 33 follows from), eq. 30's and eq. 34's counts; where eq. 33 fails (first and
        last time [s], largest excess [1/s^3]); V's parts; the share of samples with |eps| <= sigma*
        (eq. 22's premise), over the run and at the samples where eq. 33 fails. Round-off allowances:
        an eq. 30 slack counts as >= 0 down to -1e-12 of its largest magnitude, eq. 34's envelope is
        met within 1e-12 of it (relative); eq. 33 has none."""
        ti = self.t[1:-1]
        lw = ti >= late
        fails = ~self.holds33
        h31 = self.dV <= self.second31
        ok30 = [(s >= -1e-12 * (1.0 + np.abs(s).max())).all(axis=-1) for s in self.slack30]
        in34 = self.V <= self.env34 * (1.0 + 1e-12)
        prem = (np.abs(self.eps) <= self.sigma_star).all(axis=-1)
        n = int(ti.size)

        def frac(mask):
            return fraction(int(mask.sum()), int(mask.size)).as_dict()

        return {
            "reading": self.reading,
            "samples": n,
            "C_1_s": self.C,
            "mu_1_s3": self.mu,
            "sigma_star_rad_s2": self.sigma_star.tolist(),
            "W_star_norm": self.W_star_norm.tolist(),
            "u_rebuilt_max_error_N_m": self.u_error,
            "eq33": frac(self.holds33),
            "eq33_late": frac(self.holds33[lw]),
            "late_from_s": late,
            "eq33_first_failure_s": float(ti[fails].min()) if fails.any() else None,
            "eq33_last_failure_s": float(ti[fails].max()) if fails.any() else None,
            "eq33_max_excess_1_s3": float(self.excess33.max()),
            "eq31": frac(h31),
            "eq31_late_counts": {"k": int(h31[lw].sum()), "n": int(lw.sum())},
            "eq31_first_le_second": bool((self.first31 <= self.second31 + 1e-9 * np.abs(self.second31)).all()),
            "eq30_a": frac(ok30[0]),
            "eq30_b": frac(ok30[1]),
            "eq30_c": frac(ok30[2]),
            "eq30_min_slack": [float(s.min()) for s in self.slack30],
            "eq34": fraction(int(in34.sum()), int(in34.size)).as_dict(),
            "eq34_max_V_over_envelope": float(np.max(self.V / self.env34)),
            "V0_1_s2": float(self.V[0]),
            "V_max_1_s2": float(self.V.max()),
            "V_end_1_s2": float(self.V[-1]),
            "V_parts_0_1_s2": [float(x.sum()) for x in (self.V_s[0], self.V_W[0], self.V_sigma[0])],
            "V_parts_end_1_s2": [float(x.sum()) for x in (self.V_s[-1], self.V_W[-1], self.V_sigma[-1])],
            "eps_within_sigma_star": frac(prem),
            "eps_within_sigma_star_where_eq33_fails": frac(prem[fails]),
            "eps_max_along_run_rad_s2": np.abs(self.eps).max(axis=0).tolist(),
        }


def evaluate(rec: RunRecord, fit: theory.NetworkFit, rebuilt: Rebuilt | None = None) -> Eq33Run:
    """V of eq. 24 (W~ = W* - W^, sigma~ = sigma* - sigma^ with W* = ``fit.W``, sigma* = ``fit.eps_max``)
    along the BSMC record ``rec`` and eqs. 30, 31, 33, 34 on it (module docstring: the readings)."""
    from .funnel import eq8
    from .metrics import record_funnel

    sc = _scenario(rec)
    if sc.law.name != "bsmc":
        raise ValueError(f"eq. 24's V is BSMC's; the record is of law {sc.law.name}")
    rb = rebuild(rec) if rebuilt is None else rebuilt
    p = sc.controller
    names = ("c", "k", "varsigma", "eta_f", "eta_f_leak", "eta_s", "eta_s_leak")
    g = {k: np.array(plain(getattr(p, k)), dtype=float) for k in names}
    W_star, sigma_star = np.asarray(fit.W, float), np.asarray(fit.eps_max, float)
    s, xi, rho = rb.signals["s"], rb.signals["xi"], rb.signals["rho"]
    Wt, st = W_star[None] - rb.W_hat, sigma_star[None] - rb.sigma_hat
    V_s, V_W, V_sig = theory.eq24(s, xi, Wt, g["eta_f"], st, g["eta_s"])
    V = theory.eq23(V_s + V_W + V_sig)
    T = float(sc.period)
    dV = (V[2:] - V[:-2]) / (2 * T)
    rep = theory.eq32(g["k"], g["eta_f"], g["eta_f_leak"], g["eta_s"], g["eta_s_leak"])
    rss = record_funnel(rec).arrays()[1]
    mu = float(theory.eq31_mu(W_star, sigma_star, g["eta_f_leak"], g["eta_s_leak"], g["k"], rss))
    holds, excess = theory.eq33(dV, V[1:-1], rep.C_paper, mu)
    I = slice(1, -1)  # noqa: E741
    first, second = theory.eq31(s[I], xi[I], Wt[I], rb.W_hat[I], st[I], rb.sigma_hat[I], g["k"], g["eta_f_leak"],
                                g["eta_s_leak"], W_star, sigma_star, g["k"], rho[I])  # fmt: skip
    slack = np.array(theory.eq30(s[I], g["varsigma"], Wt[I], rb.W_hat[I], W_star, st[I], rb.sigma_hat[I], sigma_star,
                                 g["eta_f_leak"], g["eta_s_leak"]))  # fmt: skip
    env, _ = theory.eq34(rb.t - rb.t[0], V[0], rep.C_paper, mu)
    # eq. 22's premise along the run: F_Lambda = rho s' - u / M^ + q_d'' - Theta (eq. 19 rearranged)
    K = len(rb.t)
    M_n = np.asarray(rec.meta["controller"]["parameters"]["M_n"]["value"], float)
    de = (rec.dq - rec.dq_des)[:K]
    _, drho, _ = eq8(*record_funnel(rec).arrays(), rb.t[:, None])
    theta = g["c"] * (de - xi * drho)
    ds = (s[2:] - s[:-2]) / (2 * T)
    F_lam = rho[I] * ds - rec.u[1 : K - 1] / M_n + rec.ddq_des[1 : K - 1] - theta[I]
    net = RBFNetwork(p.rbf)
    phi = np.array([net.phi(a, v) for a, v in zip(rec.q[1 : K - 1], rec.dq[1 : K - 1], strict=True)])
    eps = F_lam - np.einsum("kiu,iu->ki", phi, W_star)
    return Eq33Run(rb.t, V_s, V_W, V_sig, V, dV, rep.C_paper, mu, holds, excess, first, second, slack, env, eps,
                   sigma_star, np.linalg.norm(W_star, axis=1), rb.u_error, sc.variant.value)  # fmt: skip
