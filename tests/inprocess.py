"""scorbot's command line run inside the test's own process.

``scorbot_here(args)`` returns what ``python -m toolkit.cli ARGS`` would (exit status, standard
output and standard error, as a ``subprocess.CompletedProcess``) by calling ``toolkit.cli.main``
with both file descriptors 1 and 2 captured, so that what C++ libraries write is caught too.
It saves the interpreter start and the toolkit's imports of every call (0.6-2.5 s each on a
loaded 2-core machine, most of the test suite's time before). A test of what a real process does
(signals, resource limits, the environment, the entry points, the compile notice of a fresh
process) still starts one; :func:`needs_process` says which calls those are.

An exception that escapes ``main`` is written as the interpreter would write it (a traceback on
stderr, status 1), so that every "one line, no traceback" check keeps its meaning.
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import tempfile
import traceback
import warnings

PROCESS_FLAGS = ("--workers", "--scheduler")  # a Dask cluster: a process of its own


def needs_process(args) -> bool:
    """True for a call that starts a Dask cluster (kept in a process of its own)."""
    return any(str(a) in PROCESS_FLAGS for a in args)


def scorbot_here(args, cwd=None, input: str | None = None) -> subprocess.CompletedProcess:
    """Run ``scorbot ARGS`` in this process (in ``cwd``, with ``input`` on stdin); see the module."""
    from toolkit.cli import main

    argv = [str(a) for a in args]
    out = io.TextIOWrapper(io.BytesIO(), encoding="utf-8", write_through=True)
    err = io.TextIOWrapper(io.BytesIO(), encoding="utf-8", write_through=True)
    stdin = io.TextIOWrapper(io.BytesIO((input or "").encode("utf-8")), encoding="utf-8")
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    here = os.getcwd()
    with tempfile.TemporaryFile() as f1, tempfile.TemporaryFile() as f2:
        saved = os.dup(1), os.dup(2)
        try:
            os.dup2(f1.fileno(), 1)
            os.dup2(f2.fileno(), 2)
            if cwd is not None:
                os.chdir(cwd)
            with (
                warnings.catch_warnings(),  # main's own warning filters end with the call
                contextlib.redirect_stdout(out),
                contextlib.redirect_stderr(err),
                _stdin(stdin),
            ):
                try:
                    code = main(argv)
                except SystemExit as e:  # argparse's --help and usage errors
                    if isinstance(e.code, int) or e.code is None:
                        code = e.code or 0
                    else:
                        print(e.code, file=sys.stderr)
                        code = 1
                except BaseException:  # as the interpreter reports an uncaught exception
                    traceback.print_exc(file=sys.stderr)
                    code = 1
        finally:
            os.chdir(here)
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
        f1.seek(0)
        f2.seek(0)
        stdout = _text(out) + f1.read().decode("utf-8", errors="replace")
        stderr = _text(err) + f2.read().decode("utf-8", errors="replace")
    return subprocess.CompletedProcess(["scorbot", *argv], code, stdout, stderr)


@contextlib.contextmanager
def _stdin(stream):
    saved = sys.stdin
    sys.stdin = stream
    try:
        yield
    finally:
        sys.stdin = saved


def _text(stream) -> str:
    stream.flush()
    return stream.buffer.getvalue().decode("utf-8", errors="replace")
