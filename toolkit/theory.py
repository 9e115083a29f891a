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
  (eqs. 13-15), its residual eps (|eps| <= sigma* of eq. 22), and how close an adapted W^ gets.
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
