"""Replay and inspect of records whose derived numbers are not finite, the replay server's
handling of clients that disconnect, and replay's option checks: each against the real
``scorbot`` in a subprocess (exit status, one stderr line, the files written).
"""

from __future__ import annotations

import json
import signal
import socket
import struct
import subprocess
import sys
import time

import numpy as np
import pytest

from toolkit.record import load_record
from toolkit.summary import run_metrics

CLI = [sys.executable, "-m", "toolkit.cli"]


def scorbot(*args, cwd=None):
    return subprocess.run([*CLI, *args], capture_output=True, text=True, cwd=cwd, timeout=300)


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    d = tmp_path_factory.mktemp("rep")
    path = d / "bsmc.npz"
    res = scorbot("simulate", "--duration", "0.05", "--out", str(path))
    assert res.returncode == 0, res.stderr
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if k != "meta"}
        meta = json.loads(str(z["meta"]))
    return path, arrays, meta


def _write(path, arrays, meta, **extra):
    np.savez(path, meta=np.array(json.dumps(meta)), **{**arrays, **extra})
    return path


@pytest.fixture(scope="module")
def hostile(base, tmp_path_factory):
    """Records that load_record accepts whose rho is not usable: (a) rho_0 = rho_ss with
    alpha = -1e308 (0 * exp(inf) = NaN), (b) no funnel in the meta and a zero 'rho' signal."""
    _, arrays, meta = base
    d = tmp_path_factory.mktemp("hostile")
    a = json.loads(json.dumps(meta))
    for f in (a["scenario"]["funnel"], a["funnel"]):
        f["rho_0"]["value"] = f["rho_ss"]["value"]
        f["alpha"]["value"] = [-1e308, -1e308]
    b = json.loads(json.dumps(meta))
    del b["scenario"], b["funnel"]
    k = len(arrays["u"])
    return {
        "alpha": _write(d / "alpha.npz", arrays, a),
        "zero_rho": _write(d / "zero_rho.npz", arrays, b, sig__rho=np.zeros((k, 2))),
    }


@pytest.mark.parametrize("name", ["alpha", "zero_rho"])
def test_unusable_funnel_is_reported_and_drawn_as_e(hostile, name, tmp_path):
    path = hostile[name]
    rec = load_record(path)  # accepted: the arrays are finite
    m = run_metrics(rec)
    assert m["funnel"] == "unusable" and m["max_abs_xi"] is None, m
    res = scorbot("inspect", str(path), "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout, parse_constant=lambda c: pytest.fail(f"non-finite {c} in JSON"))
    assert out["funnel"] == "unusable" and "not finite and positive" in out["funnel_note"], out["funnel_note"]
    res = scorbot("inspect", str(path))
    assert res.returncode == 0 and "funnel unusable" in res.stdout, res.stdout + res.stderr
    page = tmp_path / "r.html"
    res = scorbot("replay", str(path), "--html", str(page), "--json")
    assert res.returncode == 0, res.stderr
    assert res.stderr == "", res.stderr
    text = page.read_text(encoding="utf-8")
    assert "is unusable" in text and '"mode":"e"' in text, "the plot falls back to e with a note"
    data = text.split("window.REPLAY_DATA = ", 1)[1].split(";\n", 1)[0].replace("<\\/", "</")
    data = json.loads(data, parse_constant=lambda c: pytest.fail(f"non-finite {c} in the page's data"))
    assert data["mode"] == "e" and len(data["runs"]) == 1, "one run, drawn as e"


def test_usable_funnel_is_unchanged(base):
    m = run_metrics(load_record(base[0]))
    assert m["funnel"] == "inside", m
    rec = load_record(base[0])
    e = rec.q - rec.q_des
    rho = (0.2 - 0.005) * np.exp(-4.0 * (rec.t - rec.t[0]))[:, None] + 0.005  # eq. 41
    np.testing.assert_allclose(m["max_abs_xi"], (np.abs(e) / rho).max(axis=0), rtol=1e-12, err_msg="max |xi|")
    np.testing.assert_allclose(m["rms_error"], np.sqrt((e**2).mean(axis=0)), rtol=1e-12, err_msg="RMS e")


def test_port_without_serve_is_refused(base, tmp_path):
    res = scorbot("replay", str(base[0]), "--html", str(tmp_path / "x.html"), "--port", "8000")
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "--port 8000 applies to --serve or --open only" in lines[0], res.stderr
    assert not (tmp_path / "x.html").exists(), "nothing written"


def test_server_swallows_client_disconnects(base, tmp_path):
    p = subprocess.Popen(
        [*CLI, "replay", str(base[0]), "--serve", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    try:
        line = p.stderr.readline()
        assert line.startswith("serving the replay at http://127.0.0.1:"), line
        port = int(line.split(" at ", 1)[1].split()[0].rsplit(":", 1)[1].strip("/"))
        for i in range(10):  # 5 reset mid-request, 5 close before reading the (large) page
            s = socket.create_connection(("127.0.0.1", port), timeout=10)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)
            if i % 2 == 0:
                s.sendall(b"GET / HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n\r\n" % port)
            else:
                s.sendall(b"GET / HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n" % port)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))  # close = RST
            s.close()
        time.sleep(1.0)
    finally:
        p.send_signal(signal.SIGTERM)
        _, stderr = p.communicate(timeout=60)
    assert p.returncode == 0, stderr
    assert "Traceback" not in stderr and stderr.strip() == "", f"disconnects must be silent, stderr: {stderr!r}"


def test_inspect_escapes_control_characters_of_the_record(base, tmp_path):
    _, arrays, meta = base
    m = json.loads(json.dumps(meta))
    m["controller"]["name"] = "\x1b[31mred\nsecond line"
    path = _write(tmp_path / "ansi.npz", arrays, m)
    res = scorbot("inspect", str(path))
    assert res.returncode == 0, res.stderr
    first = res.stdout.splitlines()[0]
    assert "\x1b" not in res.stdout, "no terminal escape reaches the terminal"
    assert first.endswith("controller \\x1b[31mred\\nsecond line, 50 steps, complete"), first


@pytest.mark.parametrize("rho", [np.full((50, 2), 5e-324), np.full((50, 2), np.inf), -np.ones((50, 2))])
def test_rho_signal_that_cannot_divide(base, rho, tmp_path):
    _, arrays, meta = base
    m = json.loads(json.dumps(meta))
    del m["scenario"], m["funnel"]
    path = _write(tmp_path / "r.npz", arrays, m, sig__rho=rho)
    out = run_metrics(load_record(path))
    assert out["funnel"] == "unusable" and out["max_abs_xi"] is None, out
    res = scorbot("replay", str(path), "--html", str(tmp_path / "r.html"))
    assert res.returncode == 0 and res.stderr == "", res.stderr


def test_joint_limit_warning_rule(base):
    from toolkit.summary import joint_limit_warning

    rec = load_record(base[0])
    q1 = rec.q[:, 0]
    inside = joint_limit_warning(rec, ["a", "b"], [q1.min() - 1e-9, -1], [q1.max() + 1e-9, 1])
    assert inside is None, inside
    w = joint_limit_warning(rec, ["a", "b"], [q1.min() + 1e-9, -1], [np.inf, 1])
    assert w is not None and w.startswith("the run leaves the joint limits: a at t = 0 s"), w
    assert joint_limit_warning(rec, ["a", "b"], [0, 0], [0, 0]) is None, "lower = upper: no range given"
    assert joint_limit_warning(rec, ["a", "b"], [-np.inf] * 2, [np.inf] * 2) is None, "continuous joints"
