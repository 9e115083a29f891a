"""Hostile command lines and hostile output targets, each against the real ``scorbot`` in a
subprocess: exit status, exactly one line on stderr naming the problem, nothing left behind.
Also the exit statuses of toolkit/cli.py (0, 2, 3, 130/143, 141), signals during a run and
during a save, and the live replay server's Host check (raw http.client requests).
"""

from __future__ import annotations

import http.client
import json
import os
import shutil
import signal
import socket
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from inprocess import scorbot_here

from toolkit.cli import EXIT_BROKEN_PIPE, EXIT_INCOMPLETE, EXIT_INTERRUPTED
from toolkit.io import TEMP_SUFFIX
from toolkit.record import load_record

CLI = [sys.executable, "-m", "toolkit.cli"]


def scorbot(*args, cwd=None, env=None, umask=None, prefix=(), timeout=300):
    """``scorbot ARGS``: in this process (tests/inprocess.py) unless the call needs a process of its
    own (an environment, a umask, a wrapper command)."""
    if env is None and umask is None and not prefix:
        return scorbot_here(args, cwd=cwd)

    def pre():
        if umask is not None:
            os.umask(umask)

    return subprocess.run(
        [*prefix, *CLI, *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout, preexec_fn=pre
    )


def assert_one_line(res, status, *needles):
    assert res.returncode == status, f"exit {res.returncode} (expected {status}), stderr: {res.stderr}"
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, f"expected exactly one line on stderr, got: {res.stderr!r}"
    assert "Traceback" not in res.stderr
    for needle in needles:
        assert needle in lines[0], f"'{needle}' not in: {lines[0]}"


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(TEMP_SUFFIX) or p.name.startswith(" "))


@pytest.fixture(scope="module")
def run_record(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "pd.npz"
    res = scorbot("simulate", "--controller", "pd", "--duration", "0.2", "--out", str(path))
    assert res.returncode == 0, res.stderr
    return path


# -- numbers and options -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "args,needles",
    [
        (["model", "--states", "1000000000000"], ["--states", "from 1 to 1000000 (the limit on random states"]),
        (["model", "--states", "0"], ["--states"]),
        (["model", "--seed", "-1"], ["--seed", ">= 0"]),
        (["dynamics", "--q", "0", "0", "--dq", "1e308", "1e308", "--json"], ["not finite", "refused"]),
        (["dynamics", "--q", "0", "0", "--dq", "1e308", "1e308"], ["not finite", "refused"]),
        (["dynamics", "--q", "0", "0", "--dq", "-inf", "0"], ["--dq must be finite"]),
        (["dynamics", "--q", "-nan", "0", "--dq", "0", "0"], ["--q must be finite"]),
        (["coupling", "--frequency", "1000"], ["Nyquist", "500 Hz"]),
        (["coupling", "--frequency", "500"], ["Nyquist"]),
        (["coupling", "--amplitude", "5"], ["--amplitude", "joint limits"]),
        (["coupling", "--nominal", "10", "10"], ["joint limits"]),
        (["coupling", "--sweep", "--amplitude", "0.2"], ["--amplitude does not apply to --sweep"]),
        (["coupling", "--sweep", "--frequency", "1"], ["--frequency does not apply to --sweep"]),
        (["coupling", "--amplitude", "-1e-3"], ["--amplitude must be a positive"]),
        (["replay", "x.npz", "--open", "--port", "70000"], ["--port", "65535"]),
        (["replay", "x.npz", "--serve", "--port", "-1"], ["--port"]),
        (["replay", "x.npz", "--fps", "1e9"], ["--fps", "at most 240,"]),
        (["replay", "x.npz", "--fps", "-inf"], ["--fps"]),
        (["simulate", "--controller", "pd", "--out", "-7.npz"], ["--out", "expected one argument"]),
    ],
)
def test_bad_numbers_and_options(tmp_path, args, needles):
    res = scorbot(*args, cwd=tmp_path)
    assert_one_line(res, 2, *needles)
    assert list(tmp_path.iterdir()) == [], "nothing may be written"


def test_negative_numbers_are_values_and_file_names_are_not_rewritten(tmp_path):
    res = scorbot("dynamics", "--q", "-1e-1", "-.2", "--dq", "-1E0", "-0", "--json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["q"] == [-0.1, -0.2]
    res = scorbot("simulate", "--controller", "pd", "--duration", "0.01", "--out=-7.npz", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["-7.npz"]


def test_coupling_nyquist_is_the_boundary(tmp_path):
    res = scorbot("coupling", "--frequency", "499", "--amplitude", "0.01", "--json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    ref = json.loads(res.stdout)["reference"]
    assert ref["frequency"] == 499 and ref["rate"] == 1000, "the grid whose Nyquist frequency is checked"


def test_usage_version_and_help(tmp_path):
    res = scorbot(cwd=tmp_path)
    assert res.returncode == 2 and "usage: scorbot" in res.stderr
    for command in ("dynamics", "model", "simulate", "coupling", "replay", "inspect"):
        assert command in res.stderr, f"{command} missing from the usage"
    res = scorbot("--version")
    assert res.returncode == 0
    import toolkit

    assert res.stdout.strip() == f"scorbot {toolkit.__version__}"
    res = scorbot("--help")
    assert res.returncode == 0 and "toolkit/PAPER.md" in res.stdout and "Exit status" in res.stdout


# -- outputs -------------------------------------------------------------------------------------


def _simulate_to(out, cwd, **kw):
    return scorbot("simulate", "--controller", "pd", "--duration", "0.02", "--out", str(out), cwd=cwd, **kw)


def test_fifo_symlink_device_and_folder_are_not_replaced(tmp_path):
    fifo = tmp_path / "fifo.npz"
    os.mkfifo(fifo)
    target = tmp_path / "target.npz"
    target.write_bytes(b"keep")
    link = tmp_path / "link.npz"
    link.symlink_to(target)
    folder = tmp_path / "folder.npz"
    folder.mkdir()
    cases = [(fifo, "a FIFO"), (link, "a symbolic link"), (folder, "a folder")]
    if os.geteuid() == 0:
        dev = tmp_path / "null.npz"
        os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
        cases.append((dev, "a device"))
    for path, kind in cases:
        assert_one_line(_simulate_to(path, tmp_path), 2, str(path), kind)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode) and os.path.islink(link) and folder.is_dir()
    assert target.read_bytes() == b"keep"
    if os.geteuid() == 0:
        assert stat.S_ISCHR(os.lstat(tmp_path / "null.npz").st_mode)
    assert leftovers(tmp_path) == []


def test_os_errors_are_one_line(tmp_path):
    under_file = tmp_path / "file.npz"
    under_file.write_bytes(b"x")
    long_name = tmp_path / ("n" * 300 + ".npz")
    long_path = tmp_path / "/".join(["d" * 200] * 25) / "x.npz"
    for path, reason in [
        (under_file / "x.npz", "Not a directory"),
        (long_name, "File name too long"),
        (long_path, "File name too long"),
    ]:
        assert_one_line(_simulate_to(path, tmp_path), 2, "cannot write", reason)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.npz"]


def _without_dac_override():
    if os.geteuid() != 0:
        return []
    if not shutil.which("setpriv"):
        pytest.skip("running as root without setpriv: permissions cannot be made to apply")
    return ["setpriv", "--bounding-set=-dac_override,-dac_read_search", "--"]


def test_permission_denied(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    res = _simulate_to(ro / "x.npz", tmp_path, prefix=_without_dac_override())
    assert_one_line(res, 2, str(ro / "x.npz"), "Permission denied")
    res = _simulate_to(ro / "sub" / "x.npz", tmp_path, prefix=_without_dac_override())
    assert_one_line(res, 2, "cannot create its folder", "Permission denied")
    assert list(ro.iterdir()) == []


@pytest.fixture()
def tiny_tmpfs(tmp_path):
    """A 64 KiB tmpfs (root only), unmounted afterwards."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k,mode=0777", "tmpfs", str(mnt)], capture_output=True)
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {res.stderr.decode().strip()}")
    yield mnt
    subprocess.run(["umount", str(mnt)], check=True)


def test_full_disk_and_read_only_file_system(tiny_tmpfs, tmp_path, run_record):
    old = tiny_tmpfs / "replay.html"
    old.write_text("old")
    res = scorbot("replay", str(run_record), "--html", str(old), cwd=tmp_path)  # ~1.4 MB into 64 KiB
    assert_one_line(res, 2, str(old), "No space left on device")
    assert old.read_text() == "old", "the old file must survive a failed save"
    assert sorted(p.name for p in tiny_tmpfs.iterdir()) == ["replay.html"], "no temporary file left"
    subprocess.run(["mount", "-o", "remount,ro", str(tiny_tmpfs)], check=True)
    res = _simulate_to(tiny_tmpfs / "x.npz", tmp_path)
    assert_one_line(res, 2, "Read-only file system")


def test_modes_follow_the_umask_and_existing_modes_are_kept(tmp_path):
    new = tmp_path / "new.npz"
    assert _simulate_to(new, tmp_path, umask=0o027).returncode == 0
    assert stat.S_IMODE(new.stat().st_mode) == 0o640
    assert _simulate_to(tmp_path / "other.npz", tmp_path, umask=0o002).returncode == 0
    assert stat.S_IMODE((tmp_path / "other.npz").stat().st_mode) == 0o664
    new.chmod(0o604)
    assert _simulate_to(new, tmp_path, umask=0o077).returncode == 0
    assert stat.S_IMODE(new.stat().st_mode) == 0o604, "an existing file keeps its mode"
    assert load_record(new).steps == 20


def _dead_pid() -> int:
    pid = 4_000_000
    while True:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return pid
        except PermissionError:
            pass
        pid -= 1


def test_sigkill_during_a_save_leaves_a_temporary_that_the_next_save_removes(tmp_path):
    """Documented in toolkit/io.py: a SIGKILL'ed save leaves its hidden temporary; any later save
    into the folder deletes temporaries whose process is gone. The old file is intact throughout."""
    out = tmp_path / "run.npz"
    out.write_bytes(b"old")
    code = textwrap.dedent(
        f"""
        import sys, time
        from toolkit.io import atomic_write
        def slow(tmp):
            with open(tmp, "wb") as f:
                f.write(b"partial")
                f.flush()
                print("writing", flush=True)
                time.sleep(60)
        atomic_write({str(out)!r}, slow)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "writing"
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    left = leftovers(tmp_path)
    assert len(left) == 1 and left[0].startswith(".run.npz."), left
    assert out.read_bytes() == b"old"
    stale = tmp_path / f".other.npz.{_dead_pid()}.0123abcd{TEMP_SUFFIX}"
    stale.write_bytes(b"x")
    assert _simulate_to(tmp_path / "next.npz", tmp_path).returncode == 0
    assert leftovers(tmp_path) == [], "stale temporaries are removed by the next save"


def test_ctrl_c_during_a_save_is_deferred_until_the_file_is_complete(tmp_path):
    out = tmp_path / "x.txt"
    code = textwrap.dedent(
        f"""
        import os, signal
        from toolkit.io import atomic_write
        def writer(tmp):
            with open(tmp, "wb") as f:
                f.write(b"first half ")
                os.kill(os.getpid(), signal.SIGINT)  # a (second) Ctrl-C in the middle of the save
                os.kill(os.getpid(), signal.SIGTERM)
                f.write(b"second half")
        signal.signal(signal.SIGTERM, lambda *a: print("SIGTERM after the save", flush=True))
        try:
            atomic_write({str(out)!r}, writer)
        except KeyboardInterrupt:
            print("KeyboardInterrupt after the save:", open({str(out)!r}).read(), flush=True)
        """
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert "KeyboardInterrupt after the save: first half second half" in res.stdout, res.stdout
    assert "SIGTERM after the save" in res.stdout, res.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.txt"]


# -- signals, pipes and exit statuses -------------------------------------------------------------


def test_sigterm_during_a_run_saves_an_incomplete_record_and_exits_3(tmp_path):
    out = tmp_path / "long.npz"
    for delay in (4.0, 8.0, 16.0):  # the run must have started (imports take ~2 s; a loaded machine more)
        p = subprocess.Popen(
            [*CLI, "simulate", "--controller", "pd", "--duration", "2000", "--out", str(out)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        time.sleep(delay)
        p.send_signal(signal.SIGTERM)
        stdout, stderr = p.communicate(timeout=300)
        if p.returncode == 128 + signal.SIGTERM:  # still starting up: no record, one line
            assert len(stderr.strip().splitlines()) == 1 and "interrupted (SIGTERM)" in stderr, stderr
            assert not out.exists()
            continue
        assert p.returncode == EXIT_INCOMPLETE, (p.returncode, stderr)
        assert "Traceback" not in stderr
        rec = load_record(out)
        assert rec.complete is False and "interrupted" in rec.meta["stop_reason"]
        assert 0 < rec.steps < 2_000_000
        res = scorbot("inspect", str(out))
        assert res.returncode == 0 and "INCOMPLETE" in res.stdout, res
        assert leftovers(tmp_path) == []
        return
    pytest.fail("the run never started within 16 s")


def test_ctrl_c_before_any_record(tmp_path):
    p = subprocess.Popen(
        [*CLI, "model", "--states", "1000000"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path
    )
    time.sleep(3.0)
    p.send_signal(signal.SIGINT)
    _, stderr = p.communicate(timeout=120)
    assert p.returncode == EXIT_INTERRUPTED == 130, (p.returncode, stderr)
    assert stderr.strip().splitlines() == ["scorbot model: interrupted (Ctrl-C)"], stderr
    assert list(tmp_path.iterdir()) == []


def test_closed_stdout_is_exit_141_without_traceback(tmp_path):
    r, w = os.pipe()
    os.close(r)  # nobody reads: the first write gets EPIPE (like `scorbot ... | head` once head exits)
    res = subprocess.run(
        [*CLI, "dynamics", "--q", "0", "0", "--dq", "0", "0"], stdout=w, stderr=subprocess.PIPE, text=True, timeout=120
    )
    os.close(w)
    assert res.returncode == EXIT_BROKEN_PIPE == 141, res.stderr
    assert res.stderr == "", res.stderr


def test_complete_run_exits_0_and_inspect_of_an_incomplete_record_exits_0(tmp_path, run_record):
    res = _simulate_to(tmp_path / "ok.npz", tmp_path)
    assert res.returncode == 0, res.stderr
    rec = load_record(run_record)
    rec.meta.update(complete=False, stop_reason="interrupted at t = 0.1 s")
    cut = rec.save(tmp_path / "cut.npz")
    res = scorbot("inspect", str(cut), "--json")
    assert res.returncode == 0 and json.loads(res.stdout)["complete"] is False


# -- replay outputs and the live server ------------------------------------------------------------


def test_replay_default_output_is_never_replaced_nor_the_report(tmp_path, run_record):
    res = scorbot("replay", str(run_record), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    page = tmp_path / "replay.html"
    before = page.read_bytes()
    res = scorbot("replay", str(run_record), cwd=tmp_path)
    assert_one_line(res, 2, "replay.html exists", "--html")
    assert page.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["replay.html"], "results/replay/replay.html never made"
    res = scorbot("replay", str(run_record), "--html", str(page), cwd=tmp_path)
    assert res.returncode == 0, res.stderr


def _serve(args, cwd, env=None):
    p = subprocess.Popen(
        [*CLI, "replay", *args, "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd, env=env
    )
    line = p.stderr.readline()
    assert line.startswith("serving the replay at http://127.0.0.1:"), line + p.stderr.read()
    url = line.split(" at ", 1)[1].split()[0]
    return p, url


def test_replay_open_serves_and_opens_the_browser(tmp_path, run_record):
    opened = tmp_path / "opened.txt"
    browser = tmp_path / "browser.sh"
    browser.write_text(f'#!/bin/sh\necho "$1" > {opened}\n')
    browser.chmod(0o755)
    env = dict(os.environ, BROWSER=str(browser))
    p, url = _serve([str(run_record), "--open", "--port", "0"], tmp_path, env)
    try:
        for _ in range(100):
            if opened.exists() and opened.read_text().strip():
                break
            time.sleep(0.1)
        assert opened.read_text().strip() == url
        port = int(url.rsplit(":", 1)[1].strip("/"))
        c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        c.request("GET", "/")
        assert c.getresponse().status == 200
    finally:
        p.send_signal(signal.SIGINT)
        stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 0, stderr
    assert json.loads(stdout)["url"] == url
    assert sorted(x.name for x in tmp_path.iterdir()) == ["browser.sh", "opened.txt"], "--open writes no HTML"


def test_serve_with_busy_65535(tmp_path, run_record):
    busy = socket.socket()
    try:
        busy.bind(("127.0.0.1", 65535))
    except OSError:
        pass  # already taken by someone else: busy all the same
    busy.listen()
    try:
        p, url = _serve([str(run_record), "--serve", "--port", "65535"], tmp_path)
        p.send_signal(signal.SIGTERM)  # SIGTERM stops serving like Ctrl-C
        _, stderr = p.communicate(timeout=60)
        assert p.returncode == 0, stderr
        assert not url.endswith(":65535/")
    finally:
        busy.close()


@pytest.fixture(scope="module")
def server():
    from toolkit.replay import serve

    s = serve("<html>replay</html>", 0)
    yield s
    s.shutdown()
    s.server_close()


def _request(port, host, path="/", method="GET"):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    c.putrequest(method, path, skip_host=True, skip_accept_encoding=True)
    for h in [host] if isinstance(host, str) else host:
        c.putheader("Host", h)
    c.endheaders()
    r = c.getresponse()
    body = r.read()
    c.close()
    return r.status, body


def test_server_accepts_loopback_host_names_with_its_port(server):
    port = server.server_address[1]
    for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"LOCALHOST:{port}", f"[::1]:{port}"):
        status, body = _request(port, host)
        assert (status, body) == (200, b"<html>replay</html>"), host
    assert _request(port, f"127.0.0.1:{port}", method="HEAD") == (200, b"")


@pytest.mark.parametrize(
    "host,status",
    [
        ("evil.example:{port}", 421),  # DNS rebinding: another site's name resolving to 127.0.0.1
        ("evil.example", 421),
        ("127.0.0.1:{other}", 421),
        ("localhost", 421),
        ("127.0.0.1.evil.example:{port}", 421),
        ("localhost:{port}@evil.example", 421),
        ((), 400),  # no Host header
        (("127.0.0.1:{port}", "evil.example"), 400),  # two Host headers
    ],
)
def test_server_refuses_other_host_headers(server, host, status):
    port = server.server_address[1]
    hosts = [h.format(port=port, other=port + 1) for h in ([host] if isinstance(host, str) else host)]
    got, body = _request(port, hosts)
    assert got == status, (hosts, got)
    assert b"replay" not in body


def test_server_serves_only_the_page(server):
    port = server.server_address[1]
    assert _request(port, f"127.0.0.1:{port}", "/etc/passwd")[0] == 404


def test_serve_refuses_bad_ports():
    from toolkit.errors import InputError
    from toolkit.replay import serve

    for port in (70000, -1, True, 7000.5):
        with pytest.raises(InputError, match="--port"):
            serve("x", port)


def test_enospc_in_the_writer_in_process(tmp_path, monkeypatch):
    """ENOSPC raised inside the writer (a monkeypatched write): OutputError naming the path, old file
    intact, no temporary."""
    from toolkit.io import OutputError, write_text

    out = tmp_path / "a.txt"
    out.write_text("old")

    import toolkit.io as tio

    monkeypatch.setattr(tio, "open", lambda *a, **k: _Full(), raising=False)
    with pytest.raises(OutputError, match=r"cannot write .*a\.txt: No space left on device"):
        write_text(out, "new")
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


class _Full:
    def __enter__(self):
        return self

    def __exit__(self, *a):
        return False

    def write(self, data):
        import errno

        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_json_output_is_finite_everywhere(tmp_path):
    res = scorbot("coupling", "--json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout, parse_constant=lambda c: pytest.fail(f"non-finite {c} in JSON"))
    assert np.isfinite(out["joints"][0]["peak_ratio_R_tau"])


ANALYSES = [
    "audit",
    "bench_coupling",
    "bench_model",
    "bench_replay",
    "bench_simulate",
    "coupling",
    "main",
    "model_check",
    "report",
    "reproduce_paper",
]


@pytest.mark.parametrize("name", ANALYSES)
def test_analysis_help_is_complete_and_does_no_work(tmp_path, name):
    script = Path(__file__).resolve().parents[1] / "analyses" / f"{name}.py"
    res = subprocess.run(
        [sys.executable, str(script), "--help"], capture_output=True, text=True, cwd=tmp_path, timeout=120
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("usage:"), res.stdout[:200]
    doc = __import__("ast").get_docstring(__import__("ast").parse(script.read_text()))
    first_paragraph = " ".join(doc.split("\n\n")[0].split())
    assert first_paragraph in " ".join(res.stdout.split()), f"{name}: the description is cut short"
    lines = res.stdout.split("options:", 1)[1].splitlines()
    for k, line in enumerate(lines):
        if line.startswith("  -"):  # an option; its help on the same line or the next, indented
            option = line.split("  ")[1]
            same = line[2 + len(option) :].strip()
            following = lines[k + 1] if k + 1 < len(lines) else ""
            assert same or following.startswith(" " * 8), f"{name}: option without help: {line}"
    assert list(tmp_path.iterdir()) == [], f"{name} --help wrote {list(tmp_path.iterdir())}"
    bad = subprocess.run(
        [sys.executable, str(script), "--no-such-option"], capture_output=True, text=True, cwd=tmp_path
    )
    assert bad.returncode == 2 and list(tmp_path.iterdir()) == []


def test_check_writable_refuses_before_any_work(tmp_path):
    """toolkit.io.check_writable: what atomic_write would refuse, refused up front; creates nothing."""
    from toolkit.io import OutputError, check_writable

    (tmp_path / "file").write_text("x")
    os.mkfifo(tmp_path / "fifo")
    for path, reason in [
        (tmp_path / "file" / "x.npz", "Not a directory"),
        (tmp_path / "fifo", "a FIFO"),
        (tmp_path, "a folder"),
        (tmp_path / ("n" * 240), "File name too long"),
    ]:
        with pytest.raises(OutputError, match=reason):
            check_writable(path)
    assert check_writable(tmp_path / "new" / "sub" / "x.npz") == tmp_path / "new" / "sub" / "x.npz"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fifo", "file"]
