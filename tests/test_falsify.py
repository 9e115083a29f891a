"""toolkit.falsify: the search keeps its budget, counts the runs to the first counterexample, and its
worst case replays from the stored scenario to the same max |xi| (1e-9)."""

from __future__ import annotations

import numpy as np

from toolkit import falsify


def test_worst_case_replays_from_its_scenario():
    p = falsify.problems()["bsmc-every-start-search"]
    res = falsify.search(p, budget=24, seed=1, popsize=6)
    assert len(res.r) == 24, f"the search ran {len(res.r)} runs for a budget of 24"
    found = 1.0 - float(res.r[res.worst])
    again = falsify.replay(p.scenario(res.points[res.worst]).to_json())
    assert abs(again - found) <= 1e-9 * max(1.0, abs(found)), f"replayed max |xi| {again} vs the search's {found}"


def test_random_search_budget_and_first_counterexample():
    p = falsify.problems()["bsmc-every-start-search"]
    res = falsify.random_search(p, budget=30, seed=3, batch=7)
    assert len(res.r) == 30 and res.points.shape == (30, 2), res.points.shape
    assert np.all(np.abs(res.points) <= 0.19 + 1e-12), "a point outside the domain 0.95 rho(0)"
    k = res.first_counterexample
    bad = np.nonzero(res.r <= 0)[0]
    assert (k is None and len(bad) == 0) or (k == bad[0] + 1 and np.all(res.r[: k - 1] > 0)), (k, res.r[:10])


def test_cli_falsify_stores_and_decides(tmp_path, capsys):
    import json

    from toolkit.cli import main

    assert main(["falsify", "bsmc-every-start-search", "--budget", "8", "--out", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["runs"] == 8 and out["verdict"] in ("holds", "does not hold"), out
    bad = out["runs_to_first_counterexample"]
    assert (out["verdict"] == "does not hold") == (bad is not None), "the verdict follows the counterexamples"
    sc = (tmp_path / "bsmc-every-start-search" / "worst.json").read_text()
    assert abs(falsify.replay(sc) - out["replay_max_abs_xi"]) <= 1e-12, "worst.json does not replay"
    assert main(["falsify", "bsmc-every-start-search", "--budget", "0", "--out", str(tmp_path)]) == 2
