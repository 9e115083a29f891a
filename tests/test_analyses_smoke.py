"""Smoke tests of the analysis scripts on a short sample: they run and write what they promise."""

import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "analyses"))

import model_check  # noqa: E402


def test_model_check_writes_table_and_figure(tmp_path):
    assert model_check.main(["--states", "300", "--out", str(tmp_path)]) == 0
    for name in ("consistency.csv", "consistency.json", "model_check.png", "model_check.svg"):
        assert (tmp_path / name).stat().st_size > 0, f"{name} missing or empty"
    table = json.loads((tmp_path / "consistency.json").read_text())
    assert table["n_states"] == 300
    m = next(r for r in table["rows"] if r["quantity"] == "M")
    assert m["max_rel"] <= 1e-12, f"M vs eq. 40 in the written table: {m['max_rel']}"
    assert table["skew_residual"]["pinocchio"] <= 1e-9 < table["skew_residual"]["printed"]


def test_model_check_bad_input_exit_2(tmp_path, capsys):
    assert model_check.main(["--states", "0", "--out", str(tmp_path)]) == 2
    assert model_check.main(["--urdf", str(tmp_path / "missing.urdf"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("error" in line for line in err)


import coupling  # noqa: E402


def test_coupling_analysis_writes_outputs(tmp_path):
    assert coupling.main(["--out", str(tmp_path), "--duration", "1", "--grid", "3"]) == 0
    for name in (
        "reference.csv",
        "reference.json",
        "splits.csv",
        "coupling_joint1.png",
        "coupling_joint2.svg",
        "sweep.json",
        "sweep.png",
        "nominal.json",
        "nominal.png",
        "bounds.json",
        "check.json",
    ):
        assert (tmp_path / name).stat().st_size > 0, f"{name} missing or empty"
    check = json.loads((tmp_path / "check.json").read_text())["max_abs_difference_pinocchio_vs_closed_form"]
    assert max(check.values()) < 1e-10, f"closed form vs Pinocchio on the reference: {check}"
    bounds = json.loads((tmp_path / "bounds.json").read_text())
    lam = bounds["eq4_inertia"]["M_ii_over_joint_range"]
    assert all(0 < lo <= hi for lo, hi in zip(lam["lambda_l"], lam["lambda_h"], strict=True))


import audit  # noqa: E402
import reproduce_paper  # noqa: E402


def test_reproduction_and_audit_short_horizon(tmp_path):
    repro = tmp_path / "repro"
    assert reproduce_paper.main(["--out", str(repro), "--duration", "0.3"]) == 0
    metrics = json.loads((repro / "metrics.json").read_text())
    assert set(metrics["controllers"]) >= {"smc", "ftsmc", "bsmc"}
    keys = {
        "max_abs_xi",
        "violation_fraction",
        "first_violation_time",
        "rms_error",
        "rms_window",
        "max_abs_u",
        "total_variation_u",
        "chatter_tv_u",
        "chatter_hf_rms_u",
        "chatter_jump_fraction",
        "final_W_norm",
        "final_sigma_hat",
        "max_abs_xi_window",
    }
    for c in metrics["controllers"].values():
        assert len(c["joints"]) == 2 and all(set(j) == keys for j in c["joints"])
        for j in c["joints"]:  # the window follows the run's duration: [0.2 T, T]
            assert j["rms_window"] == pytest.approx([0.06, 0.3], abs=1e-12), j["rms_window"]
    for name in ("smc", "ftsmc", "bsmc"):
        assert (repro / "runs" / f"{name}.npz").is_file()
    for fig in (
        "fig3_tracking_smc_ftsmc",
        "fig4ab_tracking_bsmc",
        "fig4cd_errors",
        "fig5a_xi",
        "fig5bc_adaptation",
        "fig6_inputs",
    ):
        assert (repro / f"{fig}.png").stat().st_size > 0 and (repro / f"{fig}.svg").stat().st_size > 0
    out = tmp_path / "audit"
    assert audit.main(["--reproduction", str(repro), "--out", str(out), "--duration", "0.3"]) == 0
    items = json.loads((out / "audit.json").read_text())["items"]
    g = next(i for i in items if i["item"].startswith("10.2"))
    assert abs(g["measured"]["G1_at_q0_N_m"] - 60.6) < 0.05
    assert (out / "varsigma.png").is_file()
    # every item decides registry claims; the page decides them again and shows a verdict for each
    from toolkit.claims_registry import REGISTRY

    keys = [c["key"] for i in items for c in i["claims"]]
    assert keys and all(k in REGISTRY for k in keys), [k for k in keys if k not in REGISTRY]
    import report

    assert report.main(["--results", str(tmp_path)]) == 0
    page = (tmp_path / "index.html").read_text()
    shown = re.findall(r'<span class="verdict (\w+)">', page)
    assert len(shown) >= len(set(keys)), f"{len(shown)} verdicts on the page for {len(set(keys))} claims"


def test_csv_tables_parse_with_the_header_width(tmp_path):
    """Fields holding commas (e.g. 'printed C dq, eq. 40') are quoted: every row has the header's width."""
    import csv

    assert model_check.main(["--states", "200", "--out", str(tmp_path)]) == 0
    with open(tmp_path / "consistency.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert all(len(r) == len(rows[0]) for r in rows), [len(r) for r in rows]
    assert any(r[1] == "printed C dq, eq. 40" for r in rows)


import falsify as falsify_script  # noqa: E402
import robustness  # noqa: E402

from toolkit.controllers._adaptive import nominal_inertia  # noqa: E402
from toolkit.runner import load_robot  # noqa: E402
from toolkit.scenario import paper_scenario  # noqa: E402


def test_robustness_maps_pin_the_controller_model_and_count(tmp_path):
    out = tmp_path / "rob"
    assert robustness.main(["--out", str(out), "--draws", "2", "--duration", "0.3"]) == 0
    maps = json.loads((out / "maps.json").read_text())
    M_n = nominal_inertia(load_robot(paper_scenario("bsmc")))[0]
    assert maps["controller_M_n_kg_m2"] == pytest.approx(M_n.tolist(), rel=1e-12), "M_n not the nominal model's"
    m2 = maps["mass_forearm"]
    assert m2["mismatch"] and m2["values"][0] == pytest.approx(0.7 * 3.59, abs=1e-9)
    for law in robustness.LAWS:
        for fr in m2[law]["leave"]:
            assert fr["n"] == 2 and 0 <= fr["k"] <= 2 and fr["ci"][0] <= fr["p"] <= fr["ci"][1], fr
    assert maps["nominal"]["bsmc"]["n"] == 3 * 2, "the nominal points of the three mismatch axes are pooled"
    # the stored run's scenario carries the pinned M_n while its plant's forearm mass is 0.7 x Table 1
    from toolkit.store import read_store

    st, _, table = read_store(out / "mass_forearm")
    sc = st.scenario(int(table.column("run").to_pylist()[0]))
    assert [p.value for p in sc.controller.M_n] == pytest.approx(M_n.tolist(), rel=1e-12)


def test_falsify_stores_a_replayable_worst_case(tmp_path):
    out = tmp_path / "fals"
    assert falsify_script.main(["--out", str(out), "--budget", "12", "--claim", "bsmc-every-start-search"]) == 0
    d = json.loads((out / "bsmc-every-start-search" / "search.json").read_text())
    assert d["runs"] == 12 and "points" not in d, d["runs"]
    from toolkit.falsify import store_points

    assert len(store_points(out / "bsmc-every-start-search" / "runs")) == 12, "the store does not hold every run"
    rep = json.loads((out / "bsmc-every-start-search" / "replay.json").read_text())
    assert abs(rep["max_abs_xi_replay"] - rep["max_abs_xi_search"]) <= 1e-9 * max(1.0, rep["max_abs_xi_search"])
    assert (out / "bsmc-every-start-search" / "worst.npz").is_file()


def test_the_main_job_is_never_silent_for_more_than_5_s(monkeypatch, capsys):
    """A stage quiet for 5.8 s (a law's first compile says so once, then takes about 10 s): the main
    job prints a line of its own after 5 s of silence, and puts stdout and stderr back after."""
    import time

    import main as main_job

    monkeypatch.setattr(main_job, "STEPS", [("a quiet stage", lambda: (time.sleep(5.8), 0)[1])])
    before = sys.stdout, sys.stderr
    assert main_job.main([]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[:2] == ["[1/1] a quiet stage ...", "  ... [1/1] still working (5 s)"], lines
    assert lines[2].startswith("[1/1] a quiet stage done in 5.8 s"), lines
    assert (sys.stdout, sys.stderr) == before, "the streams are the caller's again"
