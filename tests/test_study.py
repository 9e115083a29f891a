"""Studies: a spec's runs rebuilt alone, a resumable Parquet store, Dask execution that
survives a killed worker with the same result, and the CLI."""

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest
from inprocess import needs_process, scorbot_here

from toolkit import InputError
from toolkit.metrics import run_metrics
from toolkit.record import load_record
from toolkit.store import read_store
from toolkit.study import StudySpec
from toolkit.study_run import run_study

SPEC = """
[study]
name = "test-study"
runs = 4
seed = 7
[base]
"controller.name" = "bsmc"
duration = 0.3
[grid]
"controller.varsigma" = [3.0, 10.0]
[random]
"robot.link_mass.forearm" = { uniform = [1.795, 5.385] }
"initial.q" = { uniform = [-0.1, 0.1] }
"""


def cli(*args, cwd=None):
    """``scorbot ARGS``: in this process (tests/inprocess.py) unless it starts a Dask cluster."""
    if not needs_process(args):
        return scorbot_here(args, cwd=cwd)
    return subprocess.run(
        [sys.executable, "-m", "toolkit.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=600
    )


@pytest.fixture(scope="module")
def spec():
    return StudySpec.from_toml(SPEC)


@pytest.fixture(scope="module")
def reference_store(tmp_path_factory, spec):
    out = tmp_path_factory.mktemp("study") / "ref"
    res = run_study(spec, out, chunk_size=2)
    assert res.runs_done == spec.total == 8 and res.runs_new == 8
    return out


def test_runs_follow_from_the_spec_and_their_index(spec):
    a, b = spec.axis_values(5), spec.axis_values(5)
    assert a == b, "a run's values are a function of (spec, index)"
    assert spec.axis_values(5)["controller.varsigma"] == 10.0 and spec.axis_values(3)["controller.varsigma"] == 3.0
    draws = np.array([spec.axis_values(k)["robot.link_mass.forearm"] for k in range(spec.total)])
    assert len(set(draws.tolist())) == spec.total, "independent draws per run"
    assert np.all((draws >= 1.795) & (draws <= 5.385))
    assert len(spec.axis_values(0)["initial.q"]) == 2, "a per-joint key draws one value per joint"


@pytest.mark.parametrize(
    "text,needle",
    [
        ("[study]\nruns = 0\n", "runs must be an integer >= 1"),
        ("[study]\nname='x'\n[grid]\n'controller.varsigm' = [1.0]\n", "unknown key 'controller.varsigm'"),
        ("[study]\nname='x'\n[random]\n'controller.varsigma' = { uniform = [2.0, 1.0] }\n", "lo < hi"),
        ("[study]\nname='x'\n[random]\n'controller.varsigma' = { poisson = [2.0, 1.0] }\n", "must be one of"),
        ("[study]\nname='x'\n[grid]\n'controller.varsigma' = [-1.0]\n", "must be positive"),
        ("[study\n", "not valid TOML"),
        ("[study]\nname='x'\nruns=100000000\n[grid]\nduration=[1.0,2.0]\n", "exceed the limit"),
    ],
)
def test_bad_specs_refused(text, needle):
    with pytest.raises(InputError) as exc:
        StudySpec.from_toml(text)
    assert needle in str(exc.value), str(exc.value)


def test_a_run_rebuilt_alone_reproduces_its_metrics(tmp_path, reference_store, spec):
    """scorbot study show DIR --run K --scenario, then scorbot simulate --scenario (the Pinocchio
    single-run path): the same metrics as the store's (batch kernels), to 1e-9 relative (the two
    paths agree to 1e-12 rad in q; tests/test_engines.py)."""
    _, _, table = read_store(reference_store)
    for k in (1, 6):
        res = cli("study", "show", str(reference_store), "--run", str(k), "--scenario", "--json")
        assert res.returncode == 0, res.stderr
        (tmp_path / "sc.json").write_text(res.stdout)
        res = cli("simulate", "--scenario", str(tmp_path / "sc.json"), "--out", str(tmp_path / "r.npz"))
        assert res.returncode in (0, 3), res.stderr
        rec = load_record(tmp_path / "r.npz")
        m = run_metrics(rec)
        row = table.filter(np.asarray(table.column("run")) == k).to_pylist()[0]
        assert row["completed"] == rec.complete
        for i in (1, 2):
            for name in ("max_abs_xi", "rms_error", "max_abs_u", "total_variation_u"):
                a, b = row[f"{name}_{i}"], m[i - 1][name]
                assert abs(a - b) <= 1e-9 * max(abs(b), 1e-12), f"run {k} {name}_{i}: store {a} vs rerun {b}"


def test_resume_runs_only_what_is_missing(tmp_path, reference_store, spec):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(reference_store, out)
    os.unlink(out / "chunks" / "chunk-000001.parquet")
    os.unlink(out / "chunks" / "chunk-000003.parquet")
    res = run_study(spec, out, chunk_size=2)
    assert res.runs_new == 4 and res.runs_done == 8
    assert read_store(out)[2].equals(read_store(reference_store)[2]), "a resumed study equals an uninterrupted one"
    again = run_study(spec, out, chunk_size=2)
    assert again.runs_new == 0, "a finished study started again runs nothing"


def test_a_store_holds_one_study(tmp_path, reference_store):
    other = StudySpec.from_toml(SPEC.replace("seed = 7", "seed = 8"))
    with pytest.raises(Exception, match="holds another study"):
        run_study(other, reference_store, chunk_size=2)


def test_two_studies_never_write_one_store(tmp_path, spec):
    from toolkit.store import StudyStore

    with StudyStore(tmp_path / "s", spec, 2):
        with pytest.raises(Exception, match="in use by another study"):
            with StudyStore(tmp_path / "s", spec, 2):
                pass


def test_killed_worker_is_survived_with_the_same_result(tmp_path, reference_store, spec):
    """A worker of a local Dask cluster killed (SIGKILL) mid-study: its chunks run again, and the
    store equals the one made with no fault."""
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
                           scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"})  # fmt: skip
    client = Client(cluster)
    pids = list(client.run(os.getpid).values())
    killed = []

    def progress(done, total):
        if 0 < done < total and not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    try:
        res = run_study(spec, tmp_path / "faulty", scheduler=cluster.scheduler_address, progress=progress, chunk_size=1)
    finally:
        client.close()
        cluster.close()
    assert killed, "the worker was killed mid-study"
    assert res.runs_done == spec.total
    assert read_store(tmp_path / "faulty")[2].equals(read_store(reference_store)[2])


def test_cli_study_run_json_and_example(tmp_path):
    res = cli("study", "example")
    assert res.returncode == 0 and "[grid]" in res.stdout and "[random]" in res.stdout
    ex = StudySpec.from_toml(res.stdout)
    assert ex.grid and ex.random
    (tmp_path / "s.toml").write_text(SPEC)
    res = cli("study", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "st"), "--runs", "1", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    for key in (
        "out",
        "runs_total",
        "runs_new",
        "runs_done",
        "runs_failed",
        "runs_left_funnel",
        "sim_seconds",
        "wall_time",
        "engine",
        "scheduler",
        "workers",
    ):
        assert key in out, key
    assert out["runs_total"] == 2 and out["runs_done"] == 2
    import re

    # no cluster without --workers or --scheduler, and no work estimate from a constant cost per step
    assert re.fullmatch(r"in-process \(\d+ numba threads\)", out["scheduler"]), out["scheduler"]
    res = cli("study", "show", str(tmp_path / "st"), "--json")
    assert res.returncode == 0 and json.loads(res.stdout)["runs_done"] == 2


def test_sigterm_keeps_finished_chunks_and_a_restart_completes(tmp_path):
    """SIGTERM (what timeout, kill and schedulers send) mid-study: exit status 3, the finished
    chunks stay in the store, and the same command run again completes it to the no-fault result.
    A study of 200 runs of 10 s in chunks of 2 (a few seconds), so that the signal lands mid-study."""
    import time

    text = SPEC.replace("runs = 4", "runs = 100").replace("duration = 0.3", "duration = 10.0")
    long_spec = StudySpec.from_toml(text)
    n_chunks = long_spec.total // 2
    ref = run_study(long_spec, tmp_path / "ref", chunk_size=2)
    assert ref.runs_done == long_spec.total
    (tmp_path / "s.toml").write_text(text)
    cmd = [sys.executable, "-m", "toolkit.cli", "study", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "st"),
           "--chunk-size", "2"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    chunks = tmp_path / "st" / "chunks"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (chunks.is_dir() and any(chunks.glob("chunk-*.parquet"))):
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    done = len(list(chunks.glob("chunk-*.parquet")))
    assert proc.returncode == 3, err
    assert 1 <= done < n_chunks, f"{done} of {n_chunks} chunks done when the signal arrived"
    lines = out.strip().splitlines()
    assert lines[0].startswith(f"test-study: interrupted; {2 * done}/200 runs in the store") and (
        f"({2 * done} new)" in lines[0]
    ), f"the summary says it was interrupted and counts every saved chunk as new: {out}"
    resume = f"scorbot study run {tmp_path / 's.toml'} --out {tmp_path / 'st'} --chunk-size 2"
    assert lines[1] == f"to resume (only the missing runs run): {resume}", out
    assert not list((tmp_path / "st").rglob(".*.parquet*")), "no temporary file left behind"
    res = cli("study", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "st"), "--chunk-size", "2", "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["runs_new"] == long_spec.total - 2 * done
    assert read_store(tmp_path / "st")[2].equals(read_store(tmp_path / "ref")[2])


def test_ctrl_c_during_a_one_run_chunk_stops_the_in_process_study_at_once(tmp_path):
    """Ctrl-C while a chunk of one long run runs in the calling process (the batch engine's serial
    path, which holds Ctrl-C for its own runs): the study stops at once with exit status 3, keeps the
    chunks saved before, drops the running one, and a resume completes it to the uninterrupted rows."""
    import time

    text = "\n".join(["[study]", 'name = "long runs"', "runs = 4", "seed = 7", "[base]", '"controller.varsigma" = 10.0',
                      "duration = 1500.0", "[random]", '"initial.q" = { uniform = [-0.05, 0.05] }', ""])  # fmt: skip
    # run 0 leaves the funnel at 7 s; runs 1-3 complete their 1500 s, about 1 s each
    (tmp_path / "s.toml").write_text(text)
    cmd = [sys.executable, "-m", "toolkit.cli", "study", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "st"),
           "--chunk-size", "1", "--json"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    chunks = tmp_path / "st" / "chunks"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not (chunks.is_dir() and any(chunks.glob("chunk-*.parquet"))):
        time.sleep(0.01)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    elapsed = time.monotonic() - t0
    done = len(list(chunks.glob("chunk-*.parquet")))
    assert proc.returncode == 3, f"exit {proc.returncode}: {err}"
    d = json.loads(out)
    assert d["interrupted"] and d["runs_done"] == done and 1 <= done < 4, (d, done)
    assert elapsed < 10.0, f"stopped {elapsed:.1f} s after Ctrl-C (a run of this study takes about 1 s)"
    res = cli("study", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "st"), "--chunk-size", "1", "--json")
    assert res.returncode == 0 and json.loads(res.stdout)["runs_new"] == 4 - done, res.stderr
    ref = run_study(StudySpec.from_toml(text), tmp_path / "ref", chunk_size=1)
    assert ref.runs_done == 4 and read_store(tmp_path / "st")[2].equals(read_store(tmp_path / "ref")[2])


@pytest.mark.parametrize(
    "args,needle",
    [
        (["study", "run", "/nonexistent.toml", "--out", "OUT"], "cannot read study spec"),
        (["study", "run", "SPEC", "--out", "AFILE"], "cannot open the study store"),
        (["study", "run", "SPEC", "--out", "OUT", "--workers", "0"], "--workers must be between 1 and 512"),
        (["study", "run", "SPEC", "--out", "OUT", "--runs", "0"], "--runs must be a positive integer"),
        (["study", "run", "SPEC", "--out", "OUT", "--set", "controller.nope=1"], "unknown key 'controller.nope'"),
        (["study", "run", "SPEC", "--out", "OUT", "--scheduler", "localhost:1"], "--scheduler must be an address"),
        (["study", "show", "OUT"], "is not a study store"),
    ],
)
def test_cli_study_bad_input_is_one_line(tmp_path, args, needle):
    (tmp_path / "s.toml").write_text(SPEC)
    (tmp_path / "afile").write_text("x")
    subst = {"SPEC": str(tmp_path / "s.toml"), "OUT": str(tmp_path / "out"), "AFILE": str(tmp_path / "afile")}
    res = cli(*[subst.get(a, a) for a in args])
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in res.stderr, res.stderr
    assert not (tmp_path / "out" / "chunks").exists() or not any((tmp_path / "out" / "chunks").iterdir())


def test_cli_runs_and_set_change_the_study_that_runs(tmp_path):
    """--runs and --set reach the workers and the store (the stored spec is the one that ran)."""
    (tmp_path / "s.toml").write_text(SPEC)
    out = tmp_path / "st"
    res = cli("study", "run", str(tmp_path / "s.toml"), "--out", str(out), "--runs", "3", "--set", "duration=0.2",
              "--set", "plant.friction.scale=1.5", "--json")  # fmt: skip
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    assert d["runs_total"] == 6 and d["runs_done"] == 6
    assert d["sim_seconds"] == pytest.approx(6 * 0.2, rel=1e-12), "every run simulated the --set duration"
    st, _, table = read_store(out)
    assert st.runs == 3 and dict(st.base)["duration"] == 0.2
    sc = st.scenario(4)
    assert sc.plant.friction.scale.value == 1.5


def test_a_law_on_the_grid_keeps_the_base_law_parameters():
    text = SPEC.replace('"controller.name" = "bsmc"', '"controller.varsigma" = 3.0').replace(
        '"controller.varsigma" = [3.0, 10.0]', '"controller.name" = ["bsmc", "smc"]'
    )
    st = StudySpec.from_toml(text)
    assert [p.value for p in st.scenario(0).controller.varsigma] == [3.0, 3.0], "bsmc keeps the base's varsigma"
    assert [p.value for p in st.scenario(st.runs).controller.varsigma] == [3.0, 3.0], "so does smc"
    with pytest.raises(InputError, match="unknown key 'controller.varsigma'"):
        StudySpec.from_toml(text.replace('["bsmc", "smc"]', '["bsmc", "pd"]'))  # pd takes no varsigma: refused


def test_the_store_reads_as_one_table_and_foreign_folders_are_refused(tmp_path):
    import pyarrow.parquet as pq

    st = StudySpec.from_toml(SPEC)
    run_study(st, tmp_path / "st", chunk_size=1)
    assert pq.read_table(tmp_path / "st" / "chunks").num_rows == st.total, "one schema over all chunks"
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("precious")
    with pytest.raises(Exception, match="not empty and not a study store"):
        run_study(st, tmp_path / "mine", chunk_size=1)
    assert [p.name for p in (tmp_path / "mine").iterdir()] == ["notes.txt"], "nothing written into the folder"


def test_points_are_the_slowest_grid_axis_and_zipped():
    """Reference: the spec's own lists: grid point g is point g // 2 with the grid's value g % 2;
    lists of different lengths are refused; the spec reads back from its TOML."""
    from toolkit.errors import InputError
    from toolkit.study import StudySpec

    text = """[study]
name = "pts"
runs = 1
[base]
duration = 0.05
[grid]
"controller.varsigma" = [3.0, 10.0]
[points]
"initial.q" = [[0.1, -0.1], [0.05, 0.02], [0.0, 0.0]]
"robot.link_mass.forearm" = [3.0, 3.5, 4.0]
"""
    st = StudySpec.from_toml(text)
    assert st.grid_points == 6 and st.total == 6, (st.grid_points, st.total)
    for g in range(6):
        v = st.axis_values(g)
        assert v["initial.q"] == [[0.1, -0.1], [0.05, 0.02], [0.0, 0.0]][g // 2], (g, v)
        assert v["robot.link_mass.forearm"] == [3.0, 3.5, 4.0][g // 2], (g, v)
        assert v["controller.varsigma"] == [3.0, 10.0][g % 2], (g, v)
    again = StudySpec.from_toml(st.to_toml())
    assert again.points == st.points and again.grid == st.grid, "points do not read back from TOML"
    with pytest.raises(InputError, match="one length"):
        StudySpec.from_toml(text.replace("[3.0, 3.5, 4.0]", "[3.0, 3.5]"))
