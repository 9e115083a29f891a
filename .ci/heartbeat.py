"""Run a command, pass its standard output through line by line, and print a short line of our own
whenever it has been silent for ``--every`` seconds (default 5), so that a long quiet stretch (pip
unpacking and installing, about 20 s with nothing said) never looks like a hang. Its standard error
is left as it is. The exit status is the command's (130 after Ctrl-C).

    python .ci/heartbeat.py [--every S] [--label TEXT] -- COMMAND [ARGS...]
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time


def main(argv: list[str]) -> int:
    every, label = 5.0, "still working"
    while argv and argv[0] != "--":
        if argv[0] == "--every" and len(argv) > 1:
            every, argv = float(argv[1]), argv[2:]
        elif argv[0] == "--label" and len(argv) > 1:
            label, argv = argv[1], argv[2:]
        else:
            print(f"heartbeat: unknown option {argv[0]!r} (usage: heartbeat.py [--every S] [--label TEXT] -- CMD)",
                  file=sys.stderr)  # fmt: skip
            return 2
    cmd = argv[1:]
    if not cmd:
        print("heartbeat: no command given (usage: heartbeat.py [--every S] [--label TEXT] -- CMD)", file=sys.stderr)
        return 2
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}  # a Python child (pip) says each line as it happens
    t0 = time.monotonic()
    last = [t0]
    lock = threading.Lock()
    done = threading.Event()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, env=env)

    def beat() -> None:
        while not done.wait(0.5):
            now = time.monotonic()
            with lock:
                if now - last[0] >= every:
                    sys.stdout.write(f"  ... {label} ({now - t0:.0f} s)\n")
                    sys.stdout.flush()
                    last[0] = now

    threading.Thread(target=beat, daemon=True).start()
    try:
        for line in iter(proc.stdout.readline, b""):
            with lock:
                sys.stdout.buffer.write(line)
                sys.stdout.flush()
                last[0] = time.monotonic()
        return proc.wait()
    except KeyboardInterrupt:  # the command got the Ctrl-C too (one process group): wait for it
        proc.wait()
        return 130
    finally:
        done.set()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
