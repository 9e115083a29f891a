"""The main job (``make run``): every analysis on the bundled Scorbot model, into ``results/``.

Steps: the model check (``results/model_check/``), the coupling analysis (``results/coupling/``),
the reproduction of Figs. 3-6 (``results/reproduction/``), the audit (``results/audit/``), the
robustness maps (``results/robustness/``), the counterexample searches (``results/falsify/``), the
replay (``results/replay/replay.html``) and the one-page report ``results/index.html``. Re-runnable:
every file is overwritten atomically.
"""

from __future__ import annotations

import argparse
import sys
import time

import audit
import coupling
import falsify
import model_check
import report
import reproduce_paper
import robustness

STEPS = [
    ("model check (10^4 states)", lambda: model_check.main([])),
    ("coupling: reference, 20 x 20 sweep, nominal configurations, bounds", lambda: coupling.main([])),
    ("reproduction of Figs. 3-6 (SMC, FTSMC, BSMC x 2 readings)", lambda: reproduce_paper.main([])),
    ("audit of the paper (reads the reproduction's records)", lambda: audit.main([])),
    (
        "robustness maps, controller at the nominal model (10 s runs, 100 draws per mismatch point, 50 on period "
        "and disturbance; 10x more: analyses/robustness.py --full, 440 s measured)",
        lambda: robustness.main([]),
    ),
    (
        "counterexamples searched for (differential evolution, 200 runs per claim)",
        lambda: falsify.main([]),
    ),
    ("replay of the three controllers and results/index.html", lambda: report.main([])),
]


class _Watched:
    """A text stream that notes the time [s, monotonic] of its last write in ``last[0]``."""

    def __init__(self, stream, last):
        self._stream, self._last = stream, last

    def write(self, text):
        self._last[0] = time.monotonic()
        return self._stream.write(text)

    def writelines(self, lines):
        self._last[0] = time.monotonic()
        return self._stream.writelines(lines)

    def __getattr__(self, name):  # flush, isatty, fileno, encoding, ...: the stream's own
        return getattr(self._stream, name)


def _heartbeat(stage: list, every: float = 5.0):
    """Start a thread that prints ``  ... [k/n] still working (t s)`` whenever stdout and stderr have
    been silent for ``every`` s (a law's first compile, about 10 s, says so once and is then quiet);
    ``stage[0]`` is (label, start time). Returns the function that stops it (and puts the streams back)."""
    import threading

    last = [time.monotonic()]
    streams = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = _Watched(sys.stdout, last), _Watched(sys.stderr, last)
    done = threading.Event()

    def beat():
        while not done.wait(0.5):
            now = time.monotonic()
            if now - last[0] >= every and stage[0] is not None:
                label, t0 = stage[0]
                print(f"  ... {label} still working ({now - t0:.0f} s)", flush=True)

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()

    def stop():
        done.set()
        thread.join()
        sys.stdout, sys.stderr = streams

    return stop


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.parse_args(argv)  # no options: --help prints this and exits; anything else is refused
    t_all = time.perf_counter()
    stage = [None]
    stop = _heartbeat(stage)
    try:
        for k, (name, step) in enumerate(STEPS, 1):
            print(f"[{k}/{len(STEPS)}] {name} ...", flush=True)
            t0 = time.perf_counter()
            stage[0] = (f"[{k}/{len(STEPS)}]", time.monotonic())
            rc = step()
            stage[0] = None
            if rc != 0:
                print(f"main: step '{name}' failed with status {rc}", file=sys.stderr)
                return rc
            print(f"[{k}/{len(STEPS)}] {name} done in {time.perf_counter() - t0:.1f} s", flush=True)
    finally:
        stop()
    print(f"main job done in {time.perf_counter() - t_all:.1f} s; outputs under results/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
