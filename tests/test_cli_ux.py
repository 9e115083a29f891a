"""The command line as a new user meets it: subcommands listed, limits named in words, peak and
RMS, readable text without --json, no silent replacement of a record, the summary's max |xi|,
funnel verdict and RMS error, the joint-limit warning, help on every option. Each case runs the
real ``scorbot`` in a subprocess (exit status, stderr lines, the files left).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import pytest
from inprocess import scorbot_here

from toolkit.record import load_record

CLI = [sys.executable, "-m", "toolkit.cli"]


def scorbot(*args, cwd=None):
    return scorbot_here(args, cwd=cwd)  # in this process: tests/inprocess.py


def one_line(res, status, *needles):
    assert res.returncode == status, f"exit {res.returncode} (expected {status}), stderr: {res.stderr}"
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, f"expected exactly one line on stderr, got: {res.stderr!r}"
    for n in needles:
        assert n in lines[0], f"{n!r} not in {lines[0]!r}"
    return lines[0]


def test_study_alone_lists_its_subcommands():
    line = one_line(scorbot("study"), 2, "a subcommand is required: one of run, example, show")
    assert "study_command" not in line, line


def test_scorbot_without_a_command_lists_them():
    line = one_line(scorbot("--json"), 2, "a subcommand is required: one of dynamics, model, scenario, simulate")
    assert line.startswith("scorbot: error: ") and "required: COMMAND" not in line, line


def test_model_states_limit_in_words():
    line = one_line(scorbot("model", "--states", "2000000"), 2, "from 1 to 1000000", "random states")
    assert "MAX_" not in line, line


def test_coupling_limits_per_joint():
    # 0.7 rad fits the shoulder around the middle of its range (the centre is stated); 1.5 rad fits no centre
    ok = scorbot("coupling", "--amplitude", "0.7", "--json")
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["reference"]["center"][0] == pytest.approx(0.829031, abs=1e-6), "the shoulder's middle"
    one_line(
        scorbot("coupling", "--amplitude", "1.5"),
        2,
        "outside the joint limits of shoulder, [-0.610865, 2.26893] rad",
        "at most 1.4399 rad",
    )


def test_coupling_sweep_stays_inside_what_amplitude_accepts():
    res = scorbot("coupling", "--sweep", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert max(out["amplitudes"]) <= 0.610865, out["amplitudes"]
    assert len(out["amplitudes"]) == 17 and len(out["amplitudes_dropped"]) == 3, "0.01..1 rad, 20 log-spaced"
    assert all(out["within_joint_limits"]), "every amplitude swept keeps q_d inside the limits"
    top = scorbot("coupling", "--amplitude", f"{max(out['amplitudes'])!r}")
    assert top.returncode == 0, f"the largest swept amplitude is accepted by --amplitude: {top.stderr}"


def test_coupling_prints_peak_and_rms():
    res = scorbot("coupling")
    js = scorbot("coupling", "--json")
    assert res.returncode == 0 and js.returncode == 0, res.stderr + js.stderr
    j = json.loads(js.stdout)["joints"]
    names = {x["name"] for x in j}
    cells = [ln.split() for ln in res.stdout.splitlines()]
    rows = {c[0]: c[1:] for c in cells if c and c[0] in names}
    assert len(rows) == len(j) == 2, res.stdout
    for joint in j:
        r = [float(x) for x in rows[joint["name"]]]
        printed = [r[0], r[1], r[3], r[4]]  # peak tau, peak R, (ratio), rms tau, rms R
        want = [joint["peak"]["tau"], joint["peak"]["R"], joint["rms"]["tau"], joint["rms"]["R"]]
        np.testing.assert_allclose(printed, want, rtol=5e-4, err_msg=f"{joint['name']} peak and RMS of tau and R [N m]")


def test_simulate_never_replaces_the_default_record(tmp_path):
    first = scorbot("simulate", "--controller", "pd", "--duration", "0.05", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    a = tmp_path / "results" / "runs" / "pd.npz"
    before = a.read_bytes()
    second = scorbot("simulate", "--controller", "pd", "--duration", "0.1", cwd=tmp_path)
    assert second.returncode == 0, second.stderr
    assert a.read_bytes() == before, "results/runs/pd.npz must not be replaced"
    b = tmp_path / "results" / "runs" / "pd-2.npz"
    assert load_record(b).steps == 100, "the second run went to pd-2.npz"
    assert "pd.npz exists and is not replaced" in second.stdout, second.stdout
    named = scorbot("simulate", "--controller", "pd", "--duration", "0.1", "--out", str(a), cwd=tmp_path)
    assert named.returncode == 0 and load_record(a).steps == 100, "named with --out: replaced"


def test_simulate_summary_and_joint_limit_warning(tmp_path):
    out = tmp_path / "z.npz"
    res = scorbot("simulate", "--controller", "zero", "--duration", "0.4", "--out", str(out), "--json")
    assert res.returncode == 0, res.stderr
    line = one_line(res, 0, "warning: the run leaves the joint limits: shoulder at t = ")
    s = json.loads(res.stdout)
    rec = load_record(out)
    assert rec.meta["warnings"] == [line.split("warning: ", 1)[1]], "the warning is recorded in the meta"
    assert s["warnings"] == rec.meta["warnings"]
    e = rec.q - rec.q_des
    np.testing.assert_allclose(s["rms_error"], np.sqrt((e**2).mean(axis=0)), rtol=1e-12, err_msg="RMS e")
    np.testing.assert_allclose(s["max_abs_error"], np.abs(e).max(axis=0), rtol=1e-12, err_msg="max |e|")
    rho = 0.195 * np.exp(-4.0 * rec.t)[:, None] + 0.005  # eq. 41
    first = int(np.argmax((np.abs(e) / rho >= 1).any(axis=1)))
    assert s["funnel"] == "left" and s["left_at"] == pytest.approx(rec.t[first], abs=1e-12), s
    text = scorbot("inspect", str(out))
    assert text.returncode == 0 and "left the funnel at t = " in text.stdout, text.stdout
    assert "warning (recorded): the run leaves the joint limits" in text.stdout, text.stdout
    ok = scorbot("simulate", "--duration", "0.05", "--out", str(tmp_path / "b.npz"))
    assert ok.returncode == 0 and ok.stderr == "", f"a run inside the limits gives no warning: {ok.stderr!r}"
    assert "inside the funnel throughout" in ok.stdout and "RMS e = [" in ok.stdout, ok.stdout


def test_inspect_scenario_text_without_json(tmp_path):
    out = tmp_path / "a.npz"
    assert scorbot("simulate", "--controller", "pd", "--duration", "0.05", "--out", str(out)).returncode == 0
    text = scorbot("inspect", str(out), "--scenario")
    js = scorbot("inspect", str(out), "--scenario", "--json")
    assert text.returncode == 0 and js.returncode == 0, text.stderr + js.stderr
    assert json.loads(js.stdout)["schema"] == "scorbot-scenario"
    with pytest.raises(json.JSONDecodeError):
        json.loads(text.stdout)
    assert '  controller.name = "pd" [1]' in text.stdout and "  duration = 0.05 [s]" in text.stdout, text.stdout


def test_every_option_has_help():
    from toolkit.cli import build_parser

    missing = []
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name in ("dynamics", "model", "scenario", "simulate", "coupling", "replay", "inspect"):
        for a in sub.choices[name]._actions:
            if not a.help and not isinstance(a, argparse._HelpAction):
                missing.append(f"{name} {a.option_strings or a.dest}")
    assert missing == [], f"options without help: {missing}"


def test_report_footer_names_the_versions_and_commands_that_work():
    from importlib import metadata
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "analyses"))
    import report

    text = report.footer("x")
    for dist, shown in (("numba", "numba"), ("dask", "Dask"), ("distributed", "distributed"), ("pyarrow", "pyarrow")):
        assert f"{shown} {metadata.version(dist)}" in text, f"{dist}'s version missing from the footer"
    assert "<code>.venv/bin/python analyses/report.py --results results</code>" in text
    assert "<code>python analyses" not in text, "a bare python lacks the project's packages"
