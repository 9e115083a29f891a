"""The metrics of a run, declared once: names, units, windows and thresholds. The run loop of both
engines computes them (toolkit/batch/_loop.py); a run record carries them in ``meta["metrics"]``
and a study's store in its columns ``NAME_1``, ``NAME_2``, ... (one per joint), under the same names.

Window: the samples t_k in [0.2 T, T] of the run's planned duration T (2-10 s for the paper's 10 s
runs), unless a run gives its own (``rms_window``). Per joint i:

* ``max_abs_xi`` [1]: max over every sample of |e_i| / rho_i (e = q - q_d, rho of eq. 8);
* ``violation_fraction`` [1]: share of the samples with |e_i| >= rho_i;
* ``first_violation_time`` [s]: the first such sample (NaN: none);
* ``rms_error`` [rad]: RMS of e_i over the window's samples;
* ``max_abs_xi_window`` [1]: max |xi_i| over the window's samples;
* ``max_abs_u`` [N m]: max |u_i| over the steps;
* ``total_variation_u`` [N m]: sum of |u_k - u_k-1| over the whole run;
* ``chatter_tv_u`` [N m]: the same over the steps k, k-1 both in the window;
* ``chatter_hf_rms_u`` [N m]: RMS of u about its centred moving average of ``HF_WINDOW`` seconds
  (an odd number of samples, 2 floor(HF_WINDOW / (2 T_s)) + 1: 51 at 1 kHz) over the window's
  steps whose whole moving-average window lies inside the run;
* ``chatter_jump_fraction`` [1]: share of the window's steps k (k-1 in it too) with
  |u_k - u_k-1| > ``JUMP_THRESHOLD``;
* ``final_<signal>``: the law's signal at the last control step, for each signal it declares final
  (e.g. ||W^_i||, sigma^_i).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "METRICS",
    "HF_WINDOW",
    "JUMP_THRESHOLD",
    "WINDOW_START",
    "metric_columns",
    "metrics_of_arrays",
    "hf_samples",
]

HF_WINDOW = 0.051
"""choice: 51 ms, the centred moving average of chatter_hf_rms_u (51 samples at 1 kHz, odd so that it
is centred; a 0.4 Hz reference and its first harmonics pass it almost unchanged) [s]."""

JUMP_THRESHOLD = 1.0
"""choice: |u_k - u_k-1| [N m] above which a step counts as a jump (1000 N m/s at 1 kHz: the smooth
part of any paper run changes u by < 0.1 N m per step)."""

WINDOW_START = 0.2
"""choice: the window starts at 0.2 T of the run's duration T (2 s of the paper's 10 s runs), after
the funnel's start transient (alpha = 4 1/s: exp(-8) of rho_0 - rho_ss left) [1]."""

METRICS = (
    ("max_abs_xi", "1"),
    ("violation_fraction", "1"),
    ("first_violation_time", "s"),
    ("rms_error", "rad"),
    ("max_abs_xi_window", "1"),
    ("max_abs_u", "N m"),
    ("total_variation_u", "N m"),
    ("chatter_tv_u", "N m"),
    ("chatter_hf_rms_u", "N m"),
    ("chatter_jump_fraction", "1"),
)
"""(name, unit) of every per-joint metric, in the order of the run loop's output columns."""


def metric_columns(finals: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The per-joint metric names of a law with final signals ``finals``."""
    return tuple(m for m, _ in METRICS) + tuple(f"final_{s}" for s in finals)


# -- the accumulation, compiled once: the run loop calls it sample by sample, and
# metrics_of_arrays replays a record's arrays through the same functions. They call nothing outside
# this file, so numba's own cache (keyed by this file's stamp) is safe for them. --------------------
# Accumulator layout (float64) for n joints and a moving average of hw samples:
#   M (NMET n) | nviol (n) | u_prev (n) | bsum (n) | buf (n hw) | inwin of the buffered steps (hw) |
#   [nwin, npairs, nhf, was_win]
_NM = len(METRICS)


@njit(cache=True)
def acc_new(n, hw):
    """A fresh accumulator (first violation time -1: none yet)."""
    acc = np.zeros(_NM * n + 3 * n + n * hw + hw + 4)
    for i in range(n):
        acc[2 * n + i] = -1.0  # M[first_violation_time, i]
    return acc


@njit(cache=True)
def acc_sample(acc, n, hw, tk, lo, hi, e, rho):
    """Sample k at t_k [s] with errors e [rad] and funnel rho [rad] (n,); returns whether t_k is in
    the window [lo, hi] [s]."""
    base = _NM * n + 3 * n + n * hw + hw
    inwin = tk >= lo - 1e-12 and tk <= hi + 1e-12
    if inwin:
        acc[base] += 1.0
    for i in range(n):
        x = abs(e[i]) / rho[i]
        if x > acc[i] or x != x:
            acc[i] = x
        if x >= 1.0:
            acc[_NM * n + i] += 1.0
            if acc[2 * n + i] < 0.0:
                acc[2 * n + i] = tk
        if inwin:
            acc[3 * n + i] += e[i] * e[i]
            if x > acc[4 * n + i] or x != x:
                acc[4 * n + i] = x
    return inwin


@njit(cache=True)
def acc_step(acc, n, hw, k, inwin, u, dut):
    """The torque u [N m] (n,) held on step k (whose start is in the window if ``inwin``); dut: the
    jump threshold [N m]."""
    up, bs, bf = _NM * n + n, _NM * n + 2 * n, _NM * n + 3 * n
    bw = bf + n * hw
    base = bw + hw
    hh = hw // 2
    slot = k % hw
    acc[bw + slot] = 1.0 if inwin else 0.0
    pair = k > 0 and inwin and acc[base + 3] > 0.5
    if pair:
        acc[base + 1] += 1.0
    centre = (k - hh) % hw
    full = k >= hw - 1 and acc[bw + centre] > 0.5  # the centre sample k - hh has its whole window
    for i in range(n):
        ui = u[i]
        if abs(ui) > acc[5 * n + i]:
            acc[5 * n + i] = abs(ui)
        if k > 0:
            du = abs(ui - acc[up + i])
            acc[6 * n + i] += du
            if pair:
                acc[7 * n + i] += du
                if du > dut:
                    acc[9 * n + i] += 1.0
        if k >= hw:
            acc[bs + i] -= acc[bf + i * hw + slot]
        acc[bf + i * hw + slot] = ui
        acc[bs + i] += ui
        if slot == hw - 1:  # re-sum exactly once per window (no drift of the running sum)
            s = 0.0
            for j in range(hw):
                s += acc[bf + i * hw + j]
            acc[bs + i] = s
        if full:
            dev = acc[bf + i * hw + centre] - acc[bs + i] / hw
            acc[8 * n + i] += dev * dev
        acc[up + i] = ui
    if full:
        acc[base + 2] += 1.0
    acc[base + 3] = 1.0 if inwin else 0.0


@njit(cache=True)
def acc_finish(acc, n, hw, cut, out):
    """The metrics of a run of ``cut`` steps (cut + 1 samples) into out[m * n + i] (NMET n)."""
    nv = _NM * n
    base = _NM * n + 3 * n + n * hw + hw
    nwin, npairs, nhf = acc[base], acc[base + 1], acc[base + 2]
    for i in range(n):
        out[i] = acc[i]
        out[n + i] = acc[nv + i] / (cut + 1)
        out[2 * n + i] = acc[2 * n + i] if acc[2 * n + i] >= 0.0 else np.nan
        out[3 * n + i] = math.sqrt(acc[3 * n + i] / nwin) if nwin > 0 else np.nan
        out[4 * n + i] = acc[4 * n + i] if nwin > 0 else np.nan
        out[5 * n + i] = acc[5 * n + i] if cut > 0 else np.nan
        out[6 * n + i] = acc[6 * n + i]
        out[7 * n + i] = acc[7 * n + i]
        out[8 * n + i] = math.sqrt(acc[8 * n + i] / nhf) if nhf > 0 else np.nan
        out[9 * n + i] = acc[9 * n + i] / npairs if npairs > 0 else np.nan


@njit(cache=True)
def metrics_of_arrays(t, e, rho, u, lo, hi, hw, dut):
    """The metrics of a record's arrays through the run loop's own accumulation: t (K+1,) [s], e, rho
    (K+1, n) [rad], u (K, n) [N m]; window [lo, hi] [s]; hw samples; jump threshold dut [N m].
    Returns (NMET, n)."""
    n = e.shape[1]
    K = u.shape[0]
    acc = acc_new(n, hw)
    for k in range(K + 1):
        inwin = acc_sample(acc, n, hw, t[k], lo, hi, e[k], rho[k])
        if k == K:
            break
        acc_step(acc, n, hw, k, inwin, u[k], dut)
    out = np.empty(_NM * n)
    acc_finish(acc, n, hw, K, out)
    return out.reshape(_NM, n)


def hf_samples(period: float, window: float = HF_WINDOW) -> int:
    """The odd number of samples 2 floor(window / (2 period)) + 1 of the moving average."""
    return 2 * int(math.floor(window / (2 * period) + 1e-9)) + 1
