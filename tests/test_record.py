"""Run records: round trip, atomic save, and clear errors for bad files."""

import json

import numpy as np
import pytest
from inprocess import scorbot_here
from numpy.testing import assert_array_equal

from toolkit.record import RecordError, load_record
from toolkit.runner import run
from toolkit.scenario import paper_scenario


@pytest.fixture(scope="module")
def record(scorbot):
    return run(paper_scenario("pd").set("duration", 0.2))


def test_round_trip(record, tmp_path):
    path = record.save(tmp_path / "run.npz")
    back = load_record(path)
    for key in ("t", "q", "dq", "z", "q_des", "dq_des", "ddq_des", "u", "tau_dist"):
        assert_array_equal(getattr(back, key), getattr(record, key), err_msg=key)
    assert_array_equal(back.signals["e"], record.signals["e"])
    assert back.meta == json.loads(json.dumps(record.meta))
    assert back.q.shape == (201, 2) and back.u.shape == (200, 2)


def test_save_is_atomic(record, tmp_path, monkeypatch):
    path = record.save(tmp_path / "run.npz")
    before = path.read_bytes()

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(OSError):
        record.save(path)
    assert path.read_bytes() == before, "a failed save must leave the old file intact"
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"], "no temporary file left behind"


def test_bad_files(record, tmp_path):
    with pytest.raises(RecordError, match="not found"):
        load_record(tmp_path / "missing.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(RecordError, match="not an .npz"):
        load_record(tmp_path / "text.npz")
    good = record.save(tmp_path / "good.npz").read_bytes()
    (tmp_path / "trunc.npz").write_bytes(good[: len(good) // 2])
    with pytest.raises(RecordError, match="corrupt or truncated"):
        load_record(tmp_path / "trunc.npz")
    np.savez(tmp_path / "nometa.npz", t=np.zeros(3))
    with pytest.raises(RecordError, match="no 'meta'"):
        load_record(tmp_path / "nometa.npz")
    arrays = {k: getattr(record, k) for k in ("t", "q", "dq", "z", "q_des", "dq_des", "ddq_des", "u", "tau_dist")}
    np.savez(tmp_path / "v99.npz", meta=np.array(json.dumps({**record.meta, "schema_version": 99})), **arrays)
    with pytest.raises(RecordError, match="schema version"):
        load_record(tmp_path / "v99.npz")
    bad = dict(arrays, u=arrays["u"][:-3])
    np.savez(tmp_path / "shape.npz", meta=np.array(json.dumps(record.meta)), **bad)
    with pytest.raises(RecordError, match="'u' has shape"):
        load_record(tmp_path / "shape.npz")


def _cli(*args):
    return scorbot_here(args)  # in this process: tests/inprocess.py


def test_cli_simulate_json_and_inspect(tmp_path):
    out = tmp_path / "pd.npz"
    res = _cli("simulate", "--controller", "pd", "--duration", "0.5", "--out", str(out), "--json")
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)
    assert summary["controller"] == "pd" and summary["steps"] == 500 and summary["complete"] is True
    assert summary["out"] == str(out) and len(summary["max_abs_error"]) == 2
    rec = load_record(out)
    assert_array_equal(summary["max_abs_error"], np.abs(rec.q - rec.q_des).max(axis=0))
    res = _cli("inspect", str(out), "--json")
    assert res.returncode == 0 and json.loads(res.stdout)["steps"] == 500


@pytest.mark.parametrize(
    "args,needle",
    [
        (["simulate", "--controller", "nope"], "invalid choice"),
        (["simulate", "--controller", "pd", "--duration", "0"], "duration must be positive [s]"),
        (["simulate", "--controller", "pd", "--duration", "-2"], "duration must be positive [s]"),
        (["simulate", "--controller", "pd", "--period", "-1e-3"], "period must be positive [s]"),
        (["simulate", "--controller", "pd", "--period", "nan"], "period must be positive [s]"),
        (["inspect", "/nonexistent/run.npz"], "not found"),
    ],
)
def test_cli_simulate_bad_input(args, needle):
    res = _cli(*args)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert needle in lines[0], lines[0]


@pytest.mark.parametrize("bad,needle", [("missing", "not found"), ("text", "not an .npz"), ("fps", "--fps")])
def test_cli_replay_bad_input(record, tmp_path, bad, needle):
    good = record.save(tmp_path / "good.npz")
    (tmp_path / "text.npz").write_text("x")
    args = {
        "missing": [str(tmp_path / "none.npz")],
        "text": [str(tmp_path / "text.npz")],
        "fps": [str(good), "--fps", "0"],
    }[bad]
    res = _cli("replay", *args, "--html", str(tmp_path / "r.html"))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert needle in res.stderr


def test_cli_replay_different_models_refused(record, tmp_path):
    a = record.save(tmp_path / "a.npz")
    other = load_record(a)
    other.meta["plant"]["urdf_sha256"] = "0" * 64
    b = other.save(tmp_path / "b.npz")
    res = _cli("replay", str(a), str(b), "--html", str(tmp_path / "r.html"))
    assert res.returncode == 2 and "different" in res.stderr, res.stderr


def test_serve_listens_on_loopback_and_handles_a_busy_port():
    import socket
    import urllib.request

    from toolkit.replay import serve

    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    port = busy.getsockname()[1]
    server = serve("<html>ok</html>", port)
    try:
        host, got = server.server_address[:2]
        assert host == "127.0.0.1" and got != port, (host, got)
        assert urllib.request.urlopen(f"http://127.0.0.1:{got}/", timeout=5).read() == b"<html>ok</html>"
    finally:
        server.shutdown()
        busy.close()
