"""What C++ libraries print on the process's fd 2 while Pinocchio loads a URDF (urdfdom,
assimp, console_bridge), captured so that a problem becomes one line of the toolkit's own
(split from :mod:`toolkit.model`)."""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
import tempfile

from .urdf_checks import one_line

__all__ = ["captured_stderr", "first_message"]


@contextlib.contextmanager
def captured_stderr():
    """Send fd 2 (and fd 1) to temporary files while C++ code prints on them; yields a dict
    whose "text" holds what was printed to fd 2, once the block ends. Process-wide while it
    lasts (any thread's output to fd 1/2 goes to the files); a closed fd is left alone."""
    out: dict = {"text": ""}
    for s in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            s.flush()
    saved = {}
    for fd in (1, 2):
        with contextlib.suppress(OSError):
            saved[fd] = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 3)  # never 1 or 2 (one may be closed)
    with tempfile.TemporaryFile() as err, tempfile.TemporaryFile() as sink:
        try:
            for fd in saved:
                os.dup2((sink if fd == 1 else err).fileno(), fd)
            yield out
        finally:
            for fd, copy in saved.items():
                os.dup2(copy, fd)
                os.close(copy)
            err.seek(0)
            out["text"] = err.read(4000).decode("utf-8", "replace")


def first_message(text: str) -> str:
    """The first 'Error:' line urdfdom/console_bridge printed, if any, on one line."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for ln in lines:
        if ln.lower().startswith("error"):
            return one_line(ln.split(":", 1)[1] if ":" in ln else ln, 200)
    return one_line(lines[0], 200) if lines else ""
