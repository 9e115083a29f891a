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


def test_search_runs_are_a_study_in_the_store(tmp_path, capsys):
    """Reference: the search's own Result (same budget and seed): the store holds one row per run,
    in order, with the run's point and the search's robustness bit for bit; ``scorbot study show``
    reads the store; run K's scenario from the store replays to the search's max |xi| (1e-9)."""
    from toolkit.cli import main
    from toolkit.store import read_store

    key = "logblf-mismatch-search"
    p = falsify.problems()[key]
    d = falsify.falsify(key, tmp_path, budget=8, seed=4)
    res = falsify.search(p, budget=8, seed=4)
    st, info, table = read_store(tmp_path / key / falsify.STORE)
    assert table.num_rows == 8 == st.total, f"{table.num_rows} rows for 8 runs"
    assert table.column("run").to_pylist() == list(range(8)), "rows out of the search's order"
    assert table.column("robustness").to_pylist() == res.r.tolist(), "robustness differs from the search's (exact)"
    assert [q["robustness"] for q in d["points"]] == res.r.tolist(), "falsify's points are not the store's"
    for k, x in enumerate(res.points):
        want = p.values(x)
        got = st.axis_values(k)
        assert got == want, f"run {k}: the store's parameters {got} are not the search's {want}"
        row = table.slice(k, 1).to_pylist()[0]
        assert [row["initial.q[1]"], row["initial.q[2]"]] == want["initial.q"], row
        assert row["robot.link_mass.forearm"] == want["robot.link_mass.forearm"], row
    w = int(np.argmin(res.r))
    again = falsify.replay(st.scenario(w).to_json())
    assert abs(again - (1.0 - res.r[w])) <= 1e-9, f"run {w} from the store replays to {again}, not {1 - res.r[w]}"
    capsys.readouterr()
    assert main(["study", "show", str(tmp_path / key / falsify.STORE)]) == 0
    shown = capsys.readouterr().out
    assert "8/8 runs done" in shown, shown[:300]
    assert main(["study", "show", str(tmp_path / key / falsify.STORE), "--json"]) == 0
    js = __import__("json").loads(capsys.readouterr().out)
    assert js["runs_done"] == 8 and "robustness" in js["columns"], js["columns"][-3:]
    # a study like any other: a chunk deleted is run again by the study runner, to the same rows
    from toolkit.study_run import run_study

    store = tmp_path / key / falsify.STORE
    chunk = sorted((store / "chunks").glob("chunk-*.parquet"))[-1]
    chunk.unlink()
    assert run_study(st, store).runs_new >= 1, "the deleted chunk was not run again"
    _, _, again = read_store(store)
    assert again.column("robustness").to_pylist() == res.r.tolist(), "the study's own runs differ from the search's"


def test_a_store_of_another_search_is_replaced(tmp_path):
    key = "bsmc-every-start-search"
    falsify.falsify(key, tmp_path, budget=4, seed=0)
    falsify.falsify(key, tmp_path, budget=6, seed=1)
    from toolkit.store import read_store

    st, _, table = read_store(tmp_path / key / falsify.STORE)
    assert table.num_rows == 6 and st.seed == 1, (table.num_rows, st.seed)
