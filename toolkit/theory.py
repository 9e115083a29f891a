"""The paper's stability argument evaluated with numbers (eqs. 13-15, 21, 24, 30-34).

Pure computation (arrays in, result objects out):

* :func:`blf_value`: the barrier part of V of eq. 24, V_s = 1/2 s^2 / (1 - xi^2) [1/s^2], and
  :func:`blf_derivative`: its derivative along s', xi' (the cross term of eq. 26 included);
* :func:`eq32`: the gain condition of eq. 32 (c_i = C_i, eta'_f = 2 C_i, eta'_sigma = 2 C_i with
  C_i = min[c_i, eta'_f, eta'_sigma]) for given gains, and the rate that eq. 31 actually supports;
* :func:`known_model_check`: V_s along a run of the known-model law (eq. 20, which gives eq. 21)
  against the derivative predicted by eq. 21 and against the bound of eq. 31;
* :func:`logblf_check`: the log-type BLF of Remark 1 (eq. 25) along its known-model law against
  its derivation's bound;
* :func:`network_fit`: the least-squares W* of the RBF network for F_Lambda along the reference
  (eqs. 13-15), its residual eps (|eps| <= sigma* of eq. 22), and how close an adapted W^ gets;
* the remaining steps of the proof as functions of arrays: :func:`eq19` (s' with eq. 5's q''
  substituted), :func:`eq24` (the full V_i with W~, sigma~) and :func:`eq23` (their sum),
  :func:`eq26` (V_i' of eq. 24), :func:`eq30` (the three inequalities, as slacks),
  :func:`eq31_mu` and :func:`eq31` (the bound on V'), :func:`eq33` (V' <= -C V + mu) and
  :func:`eq34` (its integral). :mod:`toolkit.lyapunov` evaluates them along BSMC's runs.

Sign convention (eq. 26: the term -W~^T Gamma^-1 W^' needs W~' = -W^'): W~ = W* - W^ and
sigma~ = sigma* - sigma^.

Units: V_s = 1/2 s^2 / (1 - xi^2) is in 1/s^2 (s [1/s]); the W~ and sigma~ parts of eq. 24 take the
units of Gamma_f = diag(eta_f) and eta_sigma that make eqs. 28-29 consistent with it (the paper
and the toolkit give eta_f, eta_sigma as plain numbers), so V [1/s^2] and V' [1/s^3] throughout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

__all__ = [
    "blf_value",
    "blf_derivative",
    "Eq32Report",
    "eq32",
    "KnownModelCheck",
    "known_model_check",
    "NetworkFit",
    "network_fit",
    "reference_target",
    "logblf_check",
    "FIT_RCOND",
    "eq19",
    "eq23",
    "eq24",
    "eq26",
    "eq30",
    "eq31_mu",
    "eq31",
    "eq33",
    "eq34",
]


def blf_value(s, xi):
    """V_s = 1/2 s^2 / (1 - xi^2) [1/s^2] (the barrier part of eq. 24), element-wise; s [1/s], xi [1]."""
    s, xi = np.asarray(s, float), np.asarray(xi, float)
    return 0.5 * s * s / (1.0 - xi * xi)


def blf_derivative(s, ds, xi, dxi):
    """d/dt of :func:`blf_value`: s s' / (1 - xi^2) + s^2 xi xi' / (1 - xi^2)^2 [1/s^3]
    (eq. 26 prints the cross term with a factor 2; this is the exact derivative)."""
    s, ds, xi, dxi = (np.asarray(x, float) for x in (s, ds, xi, dxi))
    bar = 1.0 - xi * xi
    return s * ds / bar + s * s * xi * dxi / (bar * bar)


@dataclass(frozen=True)
class Eq32Report:
    """Eq. 32 for one set of gains, per joint (arrays (n,)).

    c: the gain of -c s^2 / (1 - xi^2) in eq. 31 [1/s]; eta_f, eta_f_leak, eta_s, eta_s_leak [1];
    C: C_i = min[c_i, eta'_f, eta'_sigma] of eq. 32 [1/s]; holds: (n, 3) bool, the three equalities
    c_i = C_i, eta'_f = 2 C_i, eta'_sigma = 2 C_i; C_paper: min_i 2 C_i of eq. 33 [1/s];
    rate: the exponential rate eq. 31 supports for V of eq. 24 without eq. 32, min over the three
    parts of V (2 c_i for the s part, eta_f eta'_f for W~^T Gamma^-1 W~ / 2, eta_s eta'_s for
    sigma~^2 / (2 eta_s)) and the joints [1/s]."""

    c: np.ndarray
    eta_f: np.ndarray
    eta_f_leak: np.ndarray
    eta_s: np.ndarray
    eta_s_leak: np.ndarray
    C: np.ndarray
    holds: np.ndarray
    C_paper: float
    rate: float

    @property
    def all_hold(self) -> bool:
        return bool(self.holds.all())

    def as_dict(self) -> dict:
        return {
            "c_1_s": self.c.tolist(),
            "eta_f": self.eta_f.tolist(),
            "eta_f_leak": self.eta_f_leak.tolist(),
            "eta_sigma": self.eta_s.tolist(),
            "eta_sigma_leak": self.eta_s_leak.tolist(),
            "C_i_1_s": self.C.tolist(),
            "holds_c_eq_C": self.holds[:, 0].tolist(),
            "holds_eta_f_leak_eq_2C": self.holds[:, 1].tolist(),
            "holds_eta_sigma_leak_eq_2C": self.holds[:, 2].tolist(),
            "C_eq33_1_s": self.C_paper,
            "rate_supported_by_eq31_1_s": self.rate,
        }


def eq32(c, eta_f, eta_f_leak, eta_s, eta_s_leak, rtol: float = 1e-9) -> Eq32Report:
    """Eq. 32 for the gains (per joint sequences). ``c`` is the gain that multiplies
    -s^2 / (1 - xi^2) in eq. 31: with eq. 27's -c_i rho_i s_i term it is that term's gain (the
    toolkit's k; the surface slope under the reading k = c)."""
    c, ef, efl, es, esl = (np.asarray(x, float) for x in (c, eta_f, eta_f_leak, eta_s, eta_s_leak))
    C = np.minimum(np.minimum(c, efl), esl)
    holds = np.stack(
        [np.isclose(c, C, rtol=rtol), np.isclose(efl, 2 * C, rtol=rtol), np.isclose(esl, 2 * C, rtol=rtol)], axis=1
    )
    rate = float(np.min(np.minimum(np.minimum(2 * c, ef * efl), es * esl)))
    return Eq32Report(c, ef, efl, es, esl, C, holds, float(np.min(2 * C)), rate)


@dataclass(frozen=True)
class KnownModelCheck:
    """V_s of eq. 24 along a known-model run (arrays (K-1, n) on the interior samples 1..K-1).

    t [s]; V [1/s^2]; dV_measured: central difference of the recorded V_s [1/s^3];
    dV_eq21: V_s' with s' = -k s - g sgn(s) (eq. 21) and xi' = s - c xi (eq. 9) [1/s^3];
    bound_eq31: -(k s^2 + g |s|) / (1 - xi^2), eq. 31 with W~ = sigma~ = 0 [1/s^3];
    cross: s^2 xi xi' / (1 - xi^2)^2, the term eq. 27's last term cancels and eq. 20 does not;
    V_eq34: V_s(0) exp(-2 k t), eq. 34 with mu = 0 [1/s^2]; s: the surface at those samples [1/s]."""

    t: np.ndarray
    V: np.ndarray
    dV_measured: np.ndarray
    dV_eq21: np.ndarray
    bound_eq31: np.ndarray
    cross: np.ndarray
    V_eq34: np.ndarray

    s: np.ndarray = None

    def summary(self, s_floor: float, rel_tol: float = 0.05) -> dict:
        """Numbers of the check on the samples where |s| >= ``s_floor`` [1/s] (above the band
        where the sampled sgn term of eq. 20 chatters): the median relative gap between the
        measured V' and eq. 21's; the fraction of those samples where the measured V' exceeds
        eq. 31's bound by more than ``rel_tol`` of |bound|, the largest excess [1/s^3], and the
        fraction of the exceedances where the cross term is positive; the largest V over eq. 34's
        V(0) exp(-2 k t) [1]."""
        use = np.abs(self.s) >= s_floor
        gap = np.abs(self.dV_measured - self.dV_eq21) / np.maximum(np.abs(self.dV_eq21), 1e-300)
        excess = self.dV_measured - self.bound_eq31
        over = use & (excess > rel_tol * np.abs(self.bound_eq31))
        n = self.V.shape[1]
        return {
            "s_floor_1_s": s_floor,
            "samples_used": use.sum(axis=0).tolist(),
            "last_time_used_s": [float(self.t[use[:, i]].max()) if use[:, i].any() else None for i in range(n)],
            "median_relative_gap_dV_measured_vs_eq21": [float(np.median(gap[use[:, i], i])) for i in range(n)],
            "fraction_dV_above_eq31_bound": [float(over[use[:, i], i].mean()) for i in range(n)],
            "max_excess_over_eq31_bound_1_s3": [float(excess[use[:, i], i].max()) for i in range(n)],
            "fraction_cross_term_positive": [float((self.cross[use[:, i], i] > 0).mean()) for i in range(n)],
            "fraction_of_exceedances_with_cross_term_positive": [
                float((self.cross[over[:, i], i] > 0).mean()) if over[:, i].any() else None for i in range(n)
            ],
            "max_V_over_eq34_bound": [
                float(np.max(self.V[use[:, i], i] / np.maximum(self.V_eq34[use[:, i], i], 1e-300))) for i in range(n)
            ],
        }


def known_model_check(t, s, xi, c, k, g) -> KnownModelCheck:
    """V_s of eq. 24 along a run of the known-model law: t (K,) [s], s (K, n) [1/s], xi (K, n) [1]
    recorded at the samples; c, k [1/s], g [1/s^2] the law's gains (eq. 9, eq. 21)."""
    t, s, xi = np.asarray(t, float), np.asarray(s, float), np.asarray(xi, float)
    c, k, g = (np.asarray(x, float) for x in (c, k, g))
    V = blf_value(s, xi)
    dV = (V[2:] - V[:-2]) / (t[2:] - t[:-2])[:, None]
    si, xii = s[1:-1], xi[1:-1]
    dxi = si - c * xii
    ds = -k * si - g * np.sign(si)
    bar = 1.0 - xii * xii
    return KnownModelCheck(
        t=t[1:-1],
        V=V[1:-1],
        dV_measured=dV,
        dV_eq21=blf_derivative(si, ds, xii, dxi),
        bound_eq31=-(k * si * si + g * np.abs(si)) / bar,
        cross=si * si * xii * dxi / (bar * bar),
        V_eq34=V[0] * np.exp(-2.0 * k * (t[1:-1] - t[0])[:, None]),
        s=si,
    )


def logblf_check(t, V, e, z2, rho, k1, k2, rel_tol: float = 0.05, v_floor: float = 1e-6) -> dict:
    """The log-type BLF of eq. 25 / Remark 1 (law ``logblf``, known model) along a run: the
    central difference of the recorded V = 1/2 log(rho^2 / D) + 1/2 z2^2 [1] against the bound
    V' <= -k1 e^2 / D - k2 z2^2 [1/s] of its derivation (D = rho^2 - e^2), on the interior samples
    where V >= ``v_floor`` times its largest value. Arrays (K, n): t (K,) [s], e [rad], z2 [rad/s],
    rho [rad]; k1, k2 [1/s]. Returns the fraction of those samples where V' exceeds the bound by
    more than ``rel_tol`` of |bound| and the largest excess [1/s]."""
    t, V, e, z2, rho = (np.asarray(x, float) for x in (t, V, e, z2, rho))
    k1, k2 = np.asarray(k1, float), np.asarray(k2, float)
    dV = (V[2:] - V[:-2]) / (t[2:] - t[:-2])[:, None]
    ei, zi, ri = e[1:-1], z2[1:-1], rho[1:-1]
    D = ri * ri - ei * ei
    bound = -k1 * ei * ei / D - k2 * zi * zi
    use = V[1:-1] >= v_floor * V.max(axis=0)
    excess = dV - bound
    over = use & (excess > rel_tol * np.abs(bound))
    n = V.shape[1]
    return {
        "samples_used": use.sum(axis=0).tolist(),
        "fraction_dV_above_bound": [float(over[use[:, i], i].mean()) for i in range(n)],
        "max_excess_over_bound_1_s": [float(excess[use[:, i], i].max()) for i in range(n)],
        "max_relative_excess": [float((excess[use[:, i], i] / np.abs(bound[use[:, i], i])).max()) for i in range(n)],
    }


def reference_target(model: pin.Model, friction, M_n, q_d, dq_d, ddq_d) -> np.ndarray:
    """F_Lambda along the reference (K, n) [rad/s^2]: with e = 0 (so s = Theta = Lambda = 0,
    eqs. 17-18) eq. 27 reduces to u = M^ (q_d'' - W^T Phi); the torque that holds the arm on the
    reference is u* = RNEA(q_d, q_d', q_d'') + F_f(q_d') (eq. 1, LuGre at its steady state), so the
    network's target is F = q_d'' - u* / M^. friction: :class:`~toolkit.friction.LuGre` or None;
    M_n: the nominal inertia M^_i [kg m^2]."""
    data = model.createData()
    u = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q_d, dq_d, ddq_d, strict=True)])
    if friction is not None:
        u = u + friction.steady_state_force(dq_d)
    return ddq_d - u / np.asarray(M_n, float)


@dataclass(frozen=True)
class NetworkFit:
    """The best least-squares weights W* (n, units) of the network for the target F (K, n)
    [rad/s^2] on the regressors Phi (K, n, units) (eqs. 13-15; min-norm where the reference does
    not excite a unit), and its residual eps = Phi W* - F: eps_max = max |eps| (the bound
    sigma* >= |eps| of eq. 22), eps_rms [rad/s^2]; F_rms: RMS of the target [rad/s^2];
    W_norm: ||W*_i|| [1]; rank: numerical rank of each joint's Phi."""

    W: np.ndarray
    eps_max: np.ndarray
    eps_rms: np.ndarray
    F_rms: np.ndarray
    W_norm: np.ndarray
    rank: np.ndarray

    def compare(self, phi: np.ndarray, F: np.ndarray, W_hat: np.ndarray) -> dict:
        """How close adapted weights W_hat (n, units) get on the same samples: RMS of
        Phi W_hat - F [rad/s^2], ||W_hat_i|| and ||W_hat_i - W*_i|| [1]."""
        err = np.einsum("kiu,iu->ki", phi, W_hat) - F
        return {
            "rms_output_error_W_hat_rad_s2": np.sqrt(np.mean(err * err, axis=0)).tolist(),
            "W_hat_norm": np.linalg.norm(W_hat, axis=1).tolist(),
            "distance_W_hat_to_W_star": np.linalg.norm(W_hat - self.W, axis=1).tolist(),
        }

    def as_dict(self) -> dict:
        return {
            "W_star_norm": self.W_norm.tolist(),
            "eps_max_rad_s2": self.eps_max.tolist(),
            "eps_rms_rad_s2": self.eps_rms.tolist(),
            "F_rms_rad_s2": self.F_rms.tolist(),
            "rank": self.rank.tolist(),
        }


FIT_RCOND = 1e-4
"""choice: singular values of Phi below 1e-4 of the largest are dropped (truncated SVD): the
reference (a closed curve in the 2-D input space) leaves directions of the 25 overlapping units
unexcited, where plain least squares puts weights of norm ~1e6 to gain < 1e-3 rad/s^2 of residual."""


def network_fit(phi: np.ndarray, F: np.ndarray, rcond: float = FIT_RCOND) -> NetworkFit:
    """Least squares min ||Phi_i W_i - F_i|| per joint (numpy's lstsq: min-norm, singular values
    below ``rcond`` times the largest dropped); phi (K, n, units), F (K, n) [rad/s^2]."""
    phi, F = np.asarray(phi, float), np.asarray(F, float)
    n = F.shape[1]
    W, ranks = [], []
    for i in range(n):
        w, _, r, _ = np.linalg.lstsq(phi[:, i, :], F[:, i], rcond=rcond)
        W.append(w)
        ranks.append(r)
    W = np.array(W)
    eps = np.einsum("kiu,iu->ki", phi, W) - F
    return NetworkFit(
        W=W,
        eps_max=np.abs(eps).max(axis=0),
        eps_rms=np.sqrt(np.mean(eps * eps, axis=0)),
        F_rms=np.sqrt(np.mean(F * F, axis=0)),
        W_norm=np.linalg.norm(W, axis=1),
        rank=np.array(ranks),
    )


# -- the remaining steps of the proof (eqs. 19, 23-24, 26, 30-34), element-wise on arrays -------------
def eq19(u, M_i, ddq_d, theta, F_u, lam, rho):
    """s_i' = (1/rho_i) [M_i^-1 u_i - q_di'' + Theta_i + F_Lambda_i], F_Lambda_i = F_ui + Lambda_i
    (eq. 19: eq. 16 with eq. 5's q_i'' = F_ui + M_i^-1 u_i substituted) [1/s^2]. u [N m]; M_i the
    local inertia of eq. 5 [kg m^2]; q_d'', Theta (eq. 17), F_u (eq. 5), Lambda (eq. 18) [rad/s^2];
    rho [rad]."""
    u, M_i, ddq_d, theta, F_u, lam, rho = (np.asarray(x, float) for x in (u, M_i, ddq_d, theta, F_u, lam, rho))
    return (u / M_i - ddq_d + theta + (F_u + lam)) / rho


def eq24(s, xi, W_tilde, eta_f, sigma_tilde, eta_s):
    """The three parts of V_i of eq. 24, each (..., n) [1/s^2]:
    V_s = 1/2 s_i^2 / (1 - xi_i^2), V_W = 1/2 W~_i^T Gamma_fi^-1 W~_i with Gamma_fi = diag(eta_fi),
    V_sigma = sigma~_i^2 / (2 eta_sigma_i). s [1/s], xi [1] (..., n); W_tilde (..., n, units);
    eta_f, eta_s (n,) (or broadcastable); sigma_tilde (..., n). V_i = V_s + V_W + V_sigma."""
    s, xi, W, sg = (np.asarray(x, float) for x in (s, xi, W_tilde, sigma_tilde))
    eta_f, eta_s = np.asarray(eta_f, float), np.asarray(eta_s, float)
    V_s = blf_value(s, xi)
    V_W = 0.5 * np.einsum("...iu,...iu->...i", W, W) / eta_f
    V_sigma = sg * sg / (2.0 * eta_s)
    return V_s, V_W, V_sigma


def eq23(V_i):
    """V = sum_i V_i (eq. 23) [1/s^2]: the sum over the last axis (the joints)."""
    return np.sum(np.asarray(V_i, float), axis=-1)


def eq26(s, ds, xi, dxi, W_tilde, dW_hat, eta_f, sigma_tilde, dsigma_hat, eta_s, cross: float = 1.0):
    """V_i' of eq. 24 (eq. 26, before the laws are substituted), (..., n) [1/s^3]:

        s s' / (1 - xi^2) + b s^2 xi xi' / (1 - xi^2)^2 - W~^T Gamma^-1 W^' - sigma~ sigma^' / eta_sigma

    with W~' = -W^', sigma~' = -sigma^' (W*, sigma* constant). b = ``cross``: 1 is the exact derivative
    of eq. 24; the paper's eq. 26 prints 2. s [1/s], s' [1/s^2], xi [1], xi' [1/s]; W_tilde, dW_hat
    (..., n, units) [W^' per s]; sigma_tilde, dsigma_hat (..., n) [sigma^' per s]."""
    s, ds, xi, dxi = (np.asarray(x, float) for x in (s, ds, xi, dxi))
    W, dW, sg, dsg = (np.asarray(x, float) for x in (W_tilde, dW_hat, sigma_tilde, dsigma_hat))
    bar = 1.0 - xi * xi
    barrier = s * ds / bar + cross * s * s * xi * dxi / (bar * bar)
    adapt = np.einsum("...iu,...iu->...i", W, dW) / np.asarray(eta_f, float) + sg * dsg / np.asarray(eta_s, float)
    return barrier - adapt


def eq30(s, varsigma, W_tilde, W_hat, W_star, sigma_tilde, sigma_hat, sigma_star, eta_f_leak, eta_s_leak):
    """The three inequalities of eq. 30 as slacks (right side minus left side; >= 0 where they hold),
    each (..., n):

        (a) -s^2 / (|s| + varsigma) <= -|s| + varsigma                                     [1/s]
        (b) eta'_f W~^T W^ <= -eta'_f W~^T W~ / 2 + eta'_f W*^T W* / 2
        (c) eta'_sigma sigma~ sigma^ <= -eta'_sigma sigma~^2 / 2 + eta'_sigma sigma*^2 / 2

    (a) is the toolkit's reading of the garbled first inequality (toolkit/PAPER.md §13). With
    W~ = W* - W^ the slacks are varsigma^2 / (|s| + varsigma), eta'_f ||W^||^2 / 2 and
    eta'_sigma sigma^^2 / 2: the three hold for every argument (identities checked in the tests).
    s, varsigma [1/s]; W_tilde, W_hat (..., n, units), W_star (n, units); sigma_* (..., n)."""
    s, vs = np.asarray(s, float), np.asarray(varsigma, float)
    W, Wh, Ws = (np.asarray(x, float) for x in (W_tilde, W_hat, W_star))
    sg, sh, ss = (np.asarray(x, float) for x in (sigma_tilde, sigma_hat, sigma_star))
    efl, esl = np.asarray(eta_f_leak, float), np.asarray(eta_s_leak, float)
    a = (-np.abs(s) + vs) - (-s * s / (np.abs(s) + vs))
    dot = np.einsum("...iu,...iu->...i", W, Wh)
    WW = np.einsum("...iu,...iu->...i", W, W)
    Ws2 = np.einsum("iu,iu->i", Ws, Ws)
    b = (-efl * WW / 2 + efl * Ws2 / 2) - efl * dot
    c = (-esl * sg * sg / 2 + esl * ss * ss / 2) - esl * sg * sh
    return a, b, c


def eq31_mu(W_star, sigma_star, eta_f_leak, eta_s_leak, k_mu, rho):
    """mu of eq. 31, sum_i (eta'_fi W*_i^T W*_i / 2 + eta'_sigma_i sigma*_i^2 / 2 + sigma*_i k_i / rho_i)
    [1/s^3]. W_star (n, units); sigma_star (n,) [rad/s^2]; k_mu (n,) the k_i of eq. 31's last term
    (the toolkit's reading: the reaching gain k of eq. 27 [1/s], toolkit/PAPER.md §13); rho [rad]
    (..., n): rho_i(t) gives mu at each t, rho_ss its largest value (the constant eq. 33 needs)."""
    Ws = np.asarray(W_star, float)
    ss, efl, esl, k = (np.asarray(x, float) for x in (sigma_star, eta_f_leak, eta_s_leak, k_mu))
    const = np.sum(efl * np.einsum("iu,iu->i", Ws, Ws) / 2 + esl * ss * ss / 2)
    return const + np.sum(ss * k / np.asarray(rho, float), axis=-1)


def eq31(s, xi, W_tilde, W_hat, sigma_tilde, sigma_hat, c, eta_f_leak, eta_s_leak, W_star, sigma_star, k_mu, rho,
         gamma=0.0):  # fmt: skip
    """The two right sides of eq. 31, summed over the joints (...) [1/s^3]:

        first  = -sum c s^2/(1 - xi^2) - sum gamma |s| + sum eta'_f W~^T W^ + sum eta'_sigma sigma~ sigma^
                 + sum sigma* k / rho
        second = -sum c s^2/(1 - xi^2) - sum eta'_f W~^T W~ / 2 - sum eta'_sigma sigma~^2 / 2 + mu

    mu of :func:`eq31_mu` at the same rho; by eq. 30 (b), (c), first <= second. c: the gain of
    -c s^2 / (1 - xi^2), i.e. of eq. 27's -c rho s term (the toolkit's reaching gain k) [1/s];
    gamma: eq. 20's sgn gain (absent from eq. 27: 0 for BSMC) [1/s^2]; the rest as in
    :func:`eq30` and :func:`eq31_mu`."""
    s, xi, sg, sh = (np.asarray(x, float) for x in (s, xi, sigma_tilde, sigma_hat))
    W, Wh = np.asarray(W_tilde, float), np.asarray(W_hat, float)
    c, efl, esl, ss, k = (np.asarray(x, float) for x in (c, eta_f_leak, eta_s_leak, sigma_star, k_mu))
    reach = -np.sum(c * s * s / (1.0 - xi * xi), axis=-1)
    first = (
        reach
        - np.sum(np.asarray(gamma, float) * np.abs(s), axis=-1)
        + np.sum(efl * np.einsum("...iu,...iu->...i", W, Wh), axis=-1)
        + np.sum(esl * sg * sh, axis=-1)
        + np.sum(ss * k / np.asarray(rho, float), axis=-1)
    )
    second = (
        reach
        - np.sum(efl * np.einsum("...iu,...iu->...i", W, W) / 2, axis=-1)
        - np.sum(esl * sg * sg / 2, axis=-1)
        + eq31_mu(W_star, sigma_star, eta_f_leak, eta_s_leak, k_mu, rho)
    )
    return first, second


def eq33(dV, V, C, mu):
    """Eq. 33 at each sample: (holds, excess) with holds = dV <= -C V + mu and excess = dV + C V - mu
    [1/s^3] (> 0 where it fails). dV [1/s^3], V [1/s^2] (...); C [1/s] (eq. 33's min_i 2 C_i,
    :func:`eq32`); mu [1/s^3] (:func:`eq31_mu`)."""
    dV, V = np.asarray(dV, float), np.asarray(V, float)
    excess = dV + C * V - mu
    return excess <= 0.0, excess


def eq34(t, V0, C, mu):
    """Eq. 34, the integral of eq. 33 over [0, t]: (envelope, loose) with
    envelope = (V(0) - mu / C) exp(-C t) + mu / C and loose = V(0) + mu / C [1/s^2]; t [s] (...),
    V0 [1/s^2], C [1/s] > 0, mu [1/s^3]."""
    t = np.asarray(t, float)
    env = (V0 - mu / C) * np.exp(-C * t) + mu / C
    return env, np.full_like(env, V0 + mu / C)
