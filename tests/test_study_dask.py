"""Studies on an external Dask scheduler: addresses refused in one line, a closed port at once, a
listener that is not a scheduler refused within the stated 10 s, SIGTERM while connecting, two studies of one name at
once, and a lost worker with nothing on stderr. Study cases run ``scorbot`` as a subprocess."""

import http.server
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from toolkit import InputError
from toolkit.store import read_store
from toolkit.study import StudySpec
from toolkit.study_run import parse_scheduler, run_study

SPEC = """
[study]
name = "same name"
runs = 6
seed = SEED
[base]
"controller.name" = "bsmc"
duration = 0.5
[grid]
"controller.varsigma" = [3.0, 10.0]
[random]
"robot.link_mass.forearm" = { uniform = [1.795, 5.385] }
"initial.q" = { uniform = [-0.1, 0.1] }
"""


def cmd(*args):
    return [sys.executable, "-m", "toolkit.cli", *map(str, args)]


def one_error(res, status, needle):
    lines = res.stderr.strip().splitlines()
    assert res.returncode == status, f"exit {res.returncode}, stderr: {res.stderr}"
    assert len(lines) == 1 and needle in lines[0], f"expected one line with {needle!r}, got: {res.stderr}"


@pytest.fixture
def spec_file(tmp_path):
    (tmp_path / "s.toml").write_text(SPEC.replace("SEED", "11"))
    return tmp_path / "s.toml"


@pytest.mark.parametrize(
    "address,needle",
    [
        ("tcp://127.0.0.1", "(HOST:PORT with a port)"),
        ("tcp://", "(HOST:PORT with a port)"),
        ("tcp://h:notaport", "(HOST:PORT with a port)"),
        ("tcp://[::1", "(HOST:PORT with a port)"),
        ("tcp://[::g]:1", "is not an IPv6 address"),
        ("tcp://127.0.0.1:0", "port 0 is outside 1-65535"),
        ("tcp://127.0.0.1:65536", "port 65536 is outside 1-65535"),
        ("inproc://nothing", "inproc:// is only inside one process"),
        ("udp://127.0.0.1:1", "must be an address like tcp://HOST:PORT"),
        ("tcp://a b:1", "spaces or control characters"),
        ("tcp://-h:1", "is not a host name"),
        ("tls://127.0.0.1:1", "tls:// needs the client's certificate"),
        ("localhost:1", "must be an address like tcp://HOST:PORT"),
    ],
)
def test_bad_addresses_are_one_line(tmp_path, spec_file, address, needle):
    res = subprocess.run(cmd("study", "run", spec_file, "--out", tmp_path / "st", "--scheduler", address, "--json"),
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    one_error(res, 2, needle)
    assert not (tmp_path / "st").exists(), "no store for a study that cannot start"


def test_a_nul_byte_in_the_address_is_refused():
    with pytest.raises(InputError, match="spaces or control characters"):
        parse_scheduler("tcp://127.0.0.1:1\0")  # argv cannot carry NUL; the Python API can


def _silent():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(8)  # the kernel accepts connections; nothing ever answers
    return s, s.getsockname()[1]


def _garbage():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(8)

    def serve():
        while True:
            try:
                c, _ = s.accept()
            except OSError:
                return
            c.sendall(bytes(range(256)) * 16)
            c.close()

    threading.Thread(target=serve, daemon=True).start()
    return s, s.getsockname()[1]


def _http():
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return srv, srv.server_address[1]


def _closed():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return None, port


@pytest.mark.parametrize(
    "server,needle",
    [
        (_silent, "no Dask scheduler answered at tcp://127.0.0.1:PORT within 10 s"),
        (_http, "tcp://127.0.0.1:PORT"),
        (_garbage, "answered, but not in Dask's protocol"),
        (_closed, "cannot reach a Dask scheduler at tcp://127.0.0.1:PORT: connection refused"),
    ],
)
def test_a_listener_that_is_not_a_scheduler_is_refused_within_10_s(tmp_path, spec_file, server, needle):
    srv, port = server()
    try:
        t0 = time.monotonic()
        args = ("study", "run", spec_file, "--out", tmp_path / "st", "--scheduler", f"tcp://127.0.0.1:{port}", "--json")
        res = subprocess.run(cmd(*args), capture_output=True, text=True, timeout=120)
        elapsed = time.monotonic() - t0
    finally:
        if isinstance(srv, socket.socket):
            srv.close()
        elif srv is not None:
            srv.shutdown()
            srv.server_close()
    one_error(res, 2, needle.replace("PORT", str(port)))
    assert elapsed < 25.0, f"refused after {elapsed:.1f} s (10 s timeout plus the start of Python and Dask)"
    if server is _closed:  # a refused connection is not waited on: only the start of Python (~2 s) and the spec
        assert elapsed < 8.0, f"a closed port refused after {elapsed:.1f} s"
    if server is _silent:
        assert elapsed >= 10.0, f"a listener that does not answer is given the whole 10 s ({elapsed:.1f} s)"
    assert not (tmp_path / "st").exists()


def test_sigterm_while_connecting_exits_143(tmp_path, spec_file):
    srv, port = _silent()
    try:
        p = subprocess.Popen(cmd("study", "run", spec_file, "--out", tmp_path / "st", "--scheduler",
                                 f"tcp://127.0.0.1:{port}", "--json"), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)  # fmt: skip
        time.sleep(5.0)  # past the imports, inside the 10 s handshake wait
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=60)
    finally:
        srv.close()
    res = subprocess.CompletedProcess(p.args, p.returncode, out, err)
    one_error(res, 143, "interrupted (SIGTERM)")
    assert out == "" and not (tmp_path / "st").exists(), "nothing printed or stored as if the study ran"


@pytest.fixture(scope="module")
def cluster():
    from distributed import Client, LocalCluster

    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
                     scheduler_port=0, env={"NUMBA_NUM_THREADS": "1"},
                     scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"})  # fmt: skip
    client = Client(c)
    yield c, client
    client.close()
    c.close()


def test_workers_with_a_scheduler_is_refused(tmp_path, spec_file, cluster):
    res = subprocess.run(cmd("study", "run", spec_file, "--out", tmp_path / "st", "--scheduler",
                             cluster[0].scheduler_address, "--workers", "2"), capture_output=True, text=True,
                         timeout=120)  # fmt: skip
    one_error(res, 2, "--workers is for the local cluster")
    assert not (tmp_path / "st").exists()


def test_two_studies_of_one_name_at_once_each_equal_the_study_alone(tmp_path, cluster):
    """Seeds 11 and 12, one name, one scheduler, at the same time: each store equals the same study
    run alone (in the calling process), row for row."""
    procs = {}
    for seed in (11, 12):
        (tmp_path / f"s{seed}.toml").write_text(SPEC.replace("SEED", str(seed)))
        procs[seed] = subprocess.Popen(
            cmd("study", "run", tmp_path / f"s{seed}.toml", "--out", tmp_path / f"on{seed}", "--scheduler",
                cluster[0].scheduler_address, "--chunk-size", "2", "--json"),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
    for seed, p in procs.items():
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0 and err == "", f"seed {seed}: exit {p.returncode}, stderr {err}"
        assert json.loads(out)["runs_done"] == 12
    tables = {}
    for seed in (11, 12):
        st = StudySpec.from_toml(SPEC.replace("SEED", str(seed)))
        run_study(st, tmp_path / f"alone{seed}", chunk_size=2)
        alone, on = read_store(tmp_path / f"alone{seed}")[2], read_store(tmp_path / f"on{seed}")[2]
        assert on.equals(alone), f"seed {seed}: the store made beside the other equals the study alone"
        tables[seed] = on
    assert not tables[11].equals(tables[12]), "the two studies differ (the comparison can fail)"


def test_a_lost_worker_leaves_stderr_empty(tmp_path):
    """A worker killed (SIGKILL) mid-study: its chunks run again, exit 0, and Dask's own warnings
    ("Couldn't gather keys", a lost worker) do not reach stderr."""
    from distributed import Client, LocalCluster

    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
                     scheduler_port=0, env={"NUMBA_NUM_THREADS": "1"},
                     scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"})  # fmt: skip
    client = Client(c)
    try:
        pids = list(client.run(os.getpid).values())
        (tmp_path / "s.toml").write_text(SPEC.replace("SEED", "11").replace("duration = 0.5", "duration = 4.0"))
        p = subprocess.Popen(cmd("study", "run", tmp_path / "s.toml", "--out", tmp_path / "st", "--scheduler",
                                 c.scheduler_address, "--chunk-size", "1", "--json"), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)  # fmt: skip
        chunks = tmp_path / "st" / "chunks"
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and not (chunks.is_dir() and any(chunks.glob("chunk-*.parquet"))):
            time.sleep(0.02)
        os.kill(pids[0], signal.SIGKILL)
        out, err = p.communicate(timeout=600)
    finally:
        client.close()
        c.close()
    assert p.returncode == 0 and err == "", f"exit {p.returncode}, stderr: {err}"
    assert json.loads(out)["runs_done"] == 12 and read_store(tmp_path / "st")[2].num_rows == 12


def test_a_local_cluster_beside_a_taken_port_8787_leaves_stderr_empty(tmp_path, spec_file):
    """Dask's HTTP port 8787 taken (by another cluster): the study's own cluster uses a free port
    of 127.0.0.1, with no "Port 8787 is already in use" warning on stderr."""
    s = socket.socket()
    try:
        s.bind(("127.0.0.1", 8787))
        s.listen(1)
    except OSError:
        pass  # taken already: the case under test
    try:
        res = subprocess.run(cmd("study", "run", spec_file, "--out", tmp_path / "st", "--workers", "1", "--json"),
                             capture_output=True, text=True, timeout=300)  # fmt: skip
    finally:
        s.close()
    assert res.returncode == 0 and res.stderr == "", f"exit {res.returncode}, stderr: {res.stderr}"
    assert "local Dask cluster" in json.loads(res.stdout)["scheduler"]
