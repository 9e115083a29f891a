"""The gear-ratio calibration of Fig. 6 against its closed form: panels with worst ratios R_p at
N = 1 are best served by the N where the largest R_p / N meets FILL N / min R_p."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "analyses"))

import audit_hypotheses as ah  # noqa: E402


def _fits(R):
    return {f: {"worst_ratio_per_hypothesis": {"h": r}} for f, r in zip(ah.FIG6, R, strict=True)}


def test_best_gear_ratio_balances_the_widest_and_the_narrowest_panel():
    # R = (2, 1, 4), FILL = 0.5: max(4 / N, 0.5 N / 1) is least at N = sqrt(8), badness sqrt(2)
    c = ah.calibrate_fig6(_fits((2.0, 1.0, 4.0)))["h"]
    assert c["N"] == pytest.approx(math.sqrt(8.0), rel=5e-3), c
    assert c["worst"] == pytest.approx(math.sqrt(2.0), rel=5e-3) and c["fill"] == pytest.approx(
        1 / math.sqrt(8), rel=5e-3
    )


def test_panels_within_a_factor_two_fit_at_once():
    c = ah.calibrate_fig6(_fits((30.0, 20.0, 40.0)))["h"]  # max / min = 2 = 1 / FILL: fits exactly at N = 40
    assert c["worst"] <= 1.0 + 5e-3 and c["fill"] >= ah.FILL - 5e-3, c
