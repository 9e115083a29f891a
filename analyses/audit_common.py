"""What the audit's items share: the context (robot, the reproduction's records, a cache of
variant runs), the item record and a few measures. See ``analyses/audit.py``."""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from toolkit.claims_registry import decide_key
from toolkit.metrics import record_funnel
from toolkit.record import load_record
from toolkit.runner import build, load_robot, run_built
from toolkit.scenario import Scenario, paper_scenario

REPRO_RUNS = ("smc", "ftsmc", "bsmc", "bsmc_consistent", "logblf")

LAWS = {  # run name: (law, variant changes); the laws every hypothesis is run with
    "smc": ("smc", ()),
    "ftsmc": ("ftsmc", ()),
    "bsmc": ("bsmc", ()),
    "bsmc_consistent": ("bsmc", ("controller.reading=consistent",)),
    "logblf": ("logblf", ()),
}


@dataclass
class Run:
    """A run made by the audit: its record and the network weights W^ (n, units) at its end (None
    for a law without a network)."""

    rec: object
    W_hat: object = None


def _simulate(sc, robot) -> Run:
    rec = run_built(build(sc, robot))
    est = rec.meta["controller"].get("final_estimates")
    return Run(rec, None if est is None else np.array(est["W_hat"]))


def _worker(sc_json: str) -> Run:
    """A forked worker's run (the scenario travels as JSON, the record comes back pickled)."""
    sc = Scenario.from_json(sc_json)
    return _simulate(sc, load_robot(sc))


@dataclass
class Context:
    """repro: the reproduction's folder; out: the audit's; duration: of the variant runs [s];
    full: the larger searches (audit_calibrate.BUDGET_FULL)."""

    repro: Path
    out: Path
    duration: float = 10.0
    quiet: bool = False
    full: bool = False
    _robot: object = None
    _repro_runs: dict | None = None
    _cache: dict = field(default_factory=dict)
    _robots: dict = field(default_factory=dict)

    @property
    def robot(self):
        if self._robot is None:
            self._robot = load_robot(paper_scenario("bsmc"))
        return self._robot

    @property
    def runs(self) -> dict:
        """The reproduction's records (made here if missing)."""
        if self._repro_runs is None:
            names = REPRO_RUNS
            if not all((self.repro / "runs" / f"{n}.npz").is_file() for n in names):
                import reproduce_paper

                reproduce_paper.run(self.repro, self.duration)
            self._repro_runs = {n: load_record(self.repro / "runs" / f"{n}.npz") for n in names}
        return self._repro_runs

    def robot_for(self, sc):
        """The scenario's robot (its URDF, link masses and gravity), loaded once per distinct one."""
        key = json.dumps([sc.to_dict()["robot"], float(sc.plant.gravity)], sort_keys=True)
        if key not in self._robots:
            self._robots[key] = load_robot(sc)
        return self._robots[key]

    def scenario(self, law: str, changes=()):
        return paper_scenario(law).with_changes([f"duration={self.duration}", *changes])

    def variant(self, law: str, *changes, label: str | None = None) -> Run:
        """Run the paper's scenario with ``law`` and the dotted-key changes (cached by both, so that
        items share runs)."""
        key = (law, tuple(changes))
        if key not in self._cache:
            sc = self.scenario(law, changes)
            t0 = time.perf_counter()
            self._cache[key] = _simulate(sc, self.robot_for(sc))
            self._say(label or f"{law} {' '.join(changes)}", time.perf_counter() - t0)
        return self._cache[key]

    def prefetch(self, keys, workers: int = 2) -> None:
        """Make the runs of ``keys`` [(law, changes)] not made yet, over ``workers`` forked
        processes (1: in this process)."""
        todo = list(dict.fromkeys(k for k in keys if k not in self._cache))
        if workers <= 1 or len(todo) < 2:
            for law, changes in todo:
                self.variant(law, *changes)
            return
        jobs = [self.scenario(law, changes).to_json() for law, changes in todo]
        t0 = time.perf_counter()
        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("fork")) as pool:
            for k, run in zip(todo, pool.map(_worker, jobs), strict=True):
                self._cache[k] = run
                self._say(f"{k[0]} {' '.join(k[1])}", time.perf_counter() - t0)

    def _say(self, label: str, seconds: float) -> None:
        if not self.quiet:
            print(f"  audit run: {label[:70]} ({seconds:.1f} s)", file=sys.stderr, flush=True)


def item(key: str, claim: str, measured: dict, note: str = "", claims=(), **extra) -> dict:
    """One audit item: what is checked (claim), the numbers (measured), the registry's claims it
    decides [(claim key, evidence numbers)] (toolkit.claims_registry) and a note of further numbers
    (no verdict in it). ``verdict``: the decided claims' sentences, computed; ``claims``: the
    evidence, so that the report decides them again from the file."""
    found = [decide_key(k, clean(n)) for k, n in claims]
    text = " ".join(f.sentence for f in found)
    return {
        "item": key,
        "claim": claim,
        "measured": clean(measured),
        "claims": [{"key": k, "numbers": clean(n)} for k, n in claims],
        "verdict": (text + (f" Numbers: {note}" if note else "")).strip(),
        "findings": [f.as_dict() for f in found],
        **extra,
    }


def clean(x):
    """JSON-safe copy: numpy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(x, dict):
        return {str(k): clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return clean(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def late_xi(rec, t0: float = 1.0) -> np.ndarray:
    """max |xi_i| [1] for t >= t0 [s] (after half the run if it is shorter than 2 t0)."""
    t0 = min(t0, 0.5 * float(rec.t[-1]))
    xi = np.abs(rec.q - rec.q_des) / record_funnel(rec)(rec.t)[0]
    return xi[rec.t >= t0].max(axis=0)


def late(rec, frac: float = 0.2):
    """Boolean masks of the samples (K+1,) and the steps (K,) with t >= frac * T [s]."""
    T = float(rec.meta.get("duration", rec.t[-1]))
    m = rec.t >= frac * T - 1e-12
    return m, m[: len(rec.u)]


def fmt(x, digits: int = 3):
    """Numbers rounded for a verdict line."""
    a = np.asarray(x, dtype=float)
    return np.round(a, digits).tolist() if a.ndim else round(float(a), digits)
