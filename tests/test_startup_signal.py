"""Ctrl-C at any moment of start-up (while the toolkit's modules import) ends the `scorbot` console
script with one line and status 130, never a traceback."""

import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SCRIPT = Path(sys.executable).with_name("scorbot")


@pytest.mark.skipif(not SCRIPT.is_file() and shutil.which("scorbot") is None, reason="scorbot script not installed")
@pytest.mark.parametrize("delay", [0.05, 0.1, 0.15, 0.3, 0.6])
def test_ctrl_c_during_start_up(tmp_path, delay):
    exe = str(SCRIPT) if SCRIPT.is_file() else shutil.which("scorbot")
    proc = subprocess.Popen([exe, "model", "--states", "100000"], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if "init_import_site" in err:  # the interpreter's own start-up, before any line of the toolkit runs
        pytest.skip("the signal arrived while Python itself was starting (its site module), before scorbot's code")
    assert "Traceback" not in err, err
    if proc.returncode != 0:  # it may have finished already at the longest delays on a fast machine
        assert proc.returncode == 130, (proc.returncode, err)
        assert len(err.strip().splitlines()) == 1 and "interrupted" in err, err
