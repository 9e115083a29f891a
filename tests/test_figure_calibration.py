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


import audit_calibrate as ac  # noqa: E402
import numpy as np  # noqa: E402


def test_family_ranges_are_declared_with_units_and_provenance():
    """Reference: the requirement's family (gravity scale, friction scale, RBF grid and width,
    adaptation gains): each declared with a range lo < hi holding its nominal, a unit and 'choice'."""
    want = {"gravity scale", "friction scale", "RBF grid", "RBF width scale", "eta_f scale", "eta_sigma scale"}
    assert set(ac.FREE) == want, sorted(ac.FREE)
    for k, f in ac.FREE.items():
        assert f.lo < f.hi and f.lo <= f.nominal <= f.hi, (k, f)
        assert f.unit and f.source.startswith("choice:") and f.axis in ("log", "linear", "int"), (k, f)
    assert set(ac.FAMILY) == set(ah.HYPOTHESES), "a hypothesis without a family"
    for h, names in ac.FAMILY.items():
        assert want - {"gravity scale"} <= set(names), (h, names)
        assert ("gravity scale" in names) == h.startswith("a"), f"{h}: the gravity scale is (a)'s alone"


def test_the_registry_states_the_family_searched():
    """Reference: audit_calibrate.FREE: the calibrated claims' quantifier names every range searched."""
    from toolkit.claims_registry import REGISTRY

    q = REGISTRY["calibrated-" + ac._slug("Fig. 3 (a, b)")].quantifier
    for k, f in ac.FREE.items():
        assert f"{f.lo:g}-{f.hi:g}" in q, f"{k} {f.lo:g}-{f.hi:g} not in the claim's quantifier {q!r}"


def test_a_parameter_set_changes_the_scenario_it_names():
    """Reference: the paper's scenario's values (RBF scales 0.2 rad and 0.5 rad/s, eta_f, eta_s,
    g = 9.81 m/s^2) times the set's scales, to 1e-12."""
    from toolkit.scenario import paper_scenario

    p = {"gravity scale": 0.8, "friction scale": 2.0, "RBF grid": 7.0, "RBF width scale": 1.5}
    p |= {"eta_f scale": 0.1, "eta_sigma scale": 3.0}
    for law in ac.LAWS:
        base = paper_scenario(law)
        sc = base.with_changes(ac.changes_of(law, p))
        c, c0 = sc.controller, base.controller
        assert float(sc.plant.gravity) == pytest.approx(9.81 * 0.8, rel=1e-12)
        assert float(sc.plant.friction.scale) == 2.0 and c.rbf.grid.value == 7, law
        assert float(c.rbf.q_scale) == pytest.approx(0.3, rel=1e-12), law
        assert float(c.rbf.dq_scale) == pytest.approx(0.75, rel=1e-12), law
        assert [float(v) for v in c.eta_f] == pytest.approx([0.1 * float(v) for v in c0.eta_f], rel=1e-12), law
        if hasattr(c0, "eta_s"):
            assert [float(v) for v in c.eta_s] == pytest.approx([3.0 * float(v) for v in c0.eta_s], rel=1e-12)


def _fake_runs(target):
    """Measured ranges as a function of the set: every curve's extent is its axis' times
    target(params) (the same on every figure), so the best badness is known in closed form."""

    def runs(ctx, changes, params):
        k = target(params)
        out = {}
        for law in ac.LAWS:
            m = {}
            for fig in ah.FIGURES.values():
                for run, j, qty, (lo, hi) in fig:
                    if run == law:
                        m.setdefault(qty, [(0.0, 0.0), (0.0, 0.0)])[j] = (lo * k, hi * k)
            out[law] = m
        return out

    return runs


def test_verdicts_are_computed_from_the_search(tmp_path, monkeypatch):
    """Reference: a fake plant whose every curve is its axis times 0.8 + |log s_f| + (n - 5)^2: the
    nominal set (evaluated first) fits every figure at badness 0.8; one whose curves are 2x their
    axes at best fits none, the best ratio 2 in each case's label; the lattice n stays an integer
    in [3, 9] and the budget is kept."""
    from audit_common import Context

    ctx = Context(tmp_path, tmp_path, 10.0, True)
    seen = []

    def target(p):
        seen.append(p)
        return 0.8 + abs(np.log(p["eta_f scale"])) + (p["RBF grid"] - 5) ** 2

    monkeypatch.setattr(ac, "BUDGET", 10)
    monkeypatch.setattr(ac, "_runs", _fake_runs(target))
    it = ac.item_calibration(ctx)
    assert len(seen) == 30, f"{len(seen)} sets for 3 hypotheses x a budget of 10"
    assert all(float(p["RBF grid"]).is_integer() and 3 <= p["RBF grid"] <= 9 for p in seen), "n off its integer range"
    for h, names in ac.FAMILY.items():
        for k in names:
            f = ac.FREE[k]
            assert all(f.lo - 1e-9 <= p[k] <= f.hi + 1e-9 for p in seen if set(p) == set(names)), (h, k)
    verdicts = {f["key"]: f["verdict"] for f in it["findings"]}
    b = it["measured"]["best"]
    for fig in ac.PANELS:
        key = "calibrated-" + ac._slug(fig)
        assert verdicts[key] == "holds", (key, verdicts[key])
        # Fig. 6: every panel at 0.8 of its axis, the best N = 0.8 / sqrt(FILL) gives sqrt(FILL)
        want = math.sqrt(ah.FILL) if fig.startswith("Fig. 6") else 0.8
        for h in ac.HYPOTHESES:
            got = b[f"{fig} | {h}"]["badness"]
            assert got == pytest.approx(want, rel=5e-3), (fig, h, got)

    monkeypatch.setattr(ac, "_runs", _fake_runs(lambda p: 2.0 + abs(np.log(p["eta_f scale"]))))
    it = ac.item_calibration(ctx)
    verdicts = {f["key"]: f["verdict"] for f in it["findings"]}
    for fig, c in zip(ac.PANELS, it["claims"], strict=True):
        numbers = c["numbers"]
        key = "calibrated-" + ac._slug(fig)
        six = fig.startswith("Fig. 6")  # curves at >= 2x their axes: only a gear ratio N brings them in
        assert verdicts[key] == ("holds" if six else "does not hold"), (key, verdicts[key])
        for label, case in numbers["cases"].items():
            want = math.sqrt(ah.FILL) if six else 2.0
            assert case["badness"] == pytest.approx(want, rel=5e-3), (label, case)
            assert label.endswith(f"best ratio {case['ratio']:.3g}"), label
            assert ("N = " in label) == six, f"the gear ratio is Fig. 6's alone: {label}"


def test_seeds_are_sets_of_each_family_inside_its_ranges():
    """Reference: FREE's ranges and FAMILY's names: every seed of the default search is a set of its
    hypothesis' family, inside the declared box, the lattice an integer."""
    for h, seeds in ac.SEEDS.items():
        assert seeds, h
        for s in seeds:
            assert set(s) == set(ac.FAMILY[h]), (h, sorted(s))
            for k, v in s.items():
                f = ac.FREE[k]
                assert f.lo <= v <= f.hi and (f.axis != "int" or float(v).is_integer()), (h, k, v)
