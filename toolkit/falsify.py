"""Counterexamples searched for: a universal claim ("for every start inside the funnel", "for every
mass within ±30 %") decided by a search for its worst case, as S-TaLiRo does with a specification
and its robustness.

The robustness of a run is r = 1 - max_t max_i |ξ_i(t)| [1] (eq. 7): r > 0 while every error stays
inside its funnel, r <= 0 for a counterexample (a run stopped at the barrier records its |ξ| >= 1).
:func:`search` minimises r over the claim's domain (a box of scenario keys, :class:`Problem`) with
scipy's ``differential_evolution`` (vectorised: each generation is one call of
:func:`toolkit.study_engine.run_scenarios` on the batch engine) for a declared budget of runs;
:func:`random_search` draws the same number of points uniformly (the baseline). Every evaluated
point is kept, in order, so that the runs to the first counterexample can be counted.

The worst case is stored as a scenario (JSON, :meth:`toolkit.scenario.Scenario.to_json`) and
:func:`replay` runs it again through the same engine: the same max |ξ| to 1e-9.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Dim", "Problem", "PROBLEMS", "Result", "robustness", "search", "random_search", "replay", "falsify"]

REPLAY_TOL = 1e-9  # 1: a stored worst case must replay to the same max |xi| within this (relative, floor 1)


@dataclass(frozen=True)
class Dim:
    """One axis of a claim's domain: scenario key (``initial.q``), element (0, 1, or None for a
    scalar), bounds [unit of the key]; ``scale``: a multiplier of a nominal value (``ratio``)."""

    key: str
    index: int | None
    lo: float
    hi: float
    nominal: float | None = None


@dataclass(frozen=True)
class Problem:
    """claim: key in toolkit.claims_registry; law; dims: the domain; changes: fixed scenario changes
    (dotted key, value); text: the domain in words."""

    claim: str
    law: str
    dims: tuple
    changes: tuple = ()
    text: str = ""

    def base(self):
        from .scenario import paper_scenario

        return paper_scenario(self.law).with_changes(list(self.changes))

    def scenario(self, x, base=None):
        """The scenario of the domain point x (one value per dim)."""
        sc = base if base is not None else self.base()
        vals: dict = {}
        for d, v in zip(self.dims, x, strict=True):
            v = float(v) * (d.nominal if d.nominal is not None else 1.0)
            if d.index is None:
                vals[d.key] = v
            else:
                cur = vals.get(d.key) or list(_plain(sc, d.key))
                cur[d.index] = v
                vals[d.key] = cur
        return sc.with_changes(list(vals.items()))

    def point_text(self, x) -> str:
        return ", ".join(
            f"{d.key}{'' if d.index is None else f'[{d.index}]'} = "
            f"{float(v) * (d.nominal if d.nominal is not None else 1.0):.5g}"
            for d, v in zip(self.dims, x, strict=True)
        )


def _plain(sc, key):
    from .spec import plain

    node = sc
    for part in key.split("."):
        node = getattr(node, part)
    return list(plain(node))


def _m_n() -> list[float]:
    from .controllers._adaptive import nominal_inertia
    from .runner import load_robot
    from .scenario import paper_scenario

    return [float(x) for x in nominal_inertia(load_robot(paper_scenario("bsmc")))[0]]


_Q = (Dim("initial.q", 0, -0.19, 0.19), Dim("initial.q", 1, -0.19, 0.19))  # rad: 0.95 rho(0), q_d(0) = 0
_MASS = (Dim("robot.link_mass.upper_arm", None, 0.7, 1.3, 12.1), Dim("robot.link_mass.forearm", None, 0.7, 1.3, 3.59))


def problems() -> dict:
    """The searchable claims: {claim key: Problem} (M_n pinned at the nominal model's)."""
    pin = (("controller.M_n", _m_n()),)
    q = "e(0) in [-0.19, 0.19]^2 rad (0.95 rho(0))"
    return {
        "bsmc-every-start-search": Problem("bsmc-every-start-search", "bsmc", _Q, pin, q),
        "logblf-every-start-search": Problem("logblf-every-start-search", "logblf", _Q, pin, q),
        "logblf-mismatch-search": Problem(
            "logblf-mismatch-search", "logblf", _Q + _MASS, pin, q + ", m1, m2 x0.7-1.3 of Table 1"
        ),
    }


PROBLEMS = ("bsmc-every-start-search", "logblf-every-start-search", "logblf-mismatch-search")


def robustness(metrics_rows) -> np.ndarray:
    """r = 1 - max over joints of max |ξ| [1] per run (run_scenarios rows); a missing (non-finite)
    number: -1; a run that stopped: at most 0."""
    out = []
    for completed, _, _, _, m, _ in metrics_rows:
        r = 1.0 - max(np.inf if v is None else v for v in m["max_abs_xi"])
        if not np.isfinite(r):
            r = -1.0
        out.append(r if completed else min(r, 0.0))  # a run that stopped is a counterexample
    return np.array(out)


@dataclass
class Result:
    """points: (N, dims) in evaluation order; r: (N,) robustness [1]; method; seed; budget."""

    problem: Problem
    method: str
    seed: int
    budget: int
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    r: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def worst(self) -> int:
        return int(np.argmin(self.r))

    @property
    def first_counterexample(self) -> int | None:
        """Runs until the first counterexample (1-based), None if none within the budget."""
        bad = np.nonzero(self.r <= 0)[0]
        return int(bad[0]) + 1 if len(bad) else None

    def as_dict(self) -> dict:
        return {
            "claim": self.problem.claim,
            "method": self.method,
            "seed": self.seed,
            "budget": self.budget,
            "domain": self.problem.text,
            "runs": len(self.r),
            "runs_to_first_counterexample": self.first_counterexample,
            "worst_robustness": float(self.r.min()),
            "worst_point": self.problem.point_text(self.points[self.worst]),
            "points": [
                {"point": self.problem.point_text(x), "robustness": float(r)}
                for x, r in zip(self.points, self.r, strict=True)
            ],
        }


class _Evaluator:
    def __init__(self, problem: Problem, budget: int):
        self.problem, self.budget = problem, budget
        self.base = problem.base()
        self.points: list = []
        self.r: list = []

    def __call__(self, X: np.ndarray) -> np.ndarray:
        from .study_engine import run_scenarios

        X = np.atleast_2d(X)
        left = self.budget - len(self.r)
        take = X[: max(left, 0)]
        r = np.full(len(X), np.inf)
        if len(take):
            rows = run_scenarios([self.problem.scenario(x, self.base) for x in take])
            r[: len(take)] = robustness(rows)
            self.points.extend(take.tolist())
            self.r.extend(r[: len(take)].tolist())
        return r

    def result(self, method: str, seed: int) -> Result:
        return Result(self.problem, method, seed, self.budget, np.array(self.points), np.array(self.r))


def search(problem: Problem, budget: int = 200, seed: int = 0, popsize: int = 10) -> Result:
    """Differential evolution (scipy, vectorised, deferred updating, no polish) on r over the domain
    box for at most ``budget`` runs; popsize: multiplier of the dims (scipy's convention)."""
    from scipy.optimize import differential_evolution

    ev = _Evaluator(problem, budget)
    bounds = [(d.lo, d.hi) for d in problem.dims]
    per_gen = popsize * len(bounds)
    differential_evolution(
        lambda X: ev(X.T),
        bounds,
        popsize=popsize,
        maxiter=max(1, budget // per_gen),
        seed=seed,
        vectorized=True,
        updating="deferred",
        polish=False,
        tol=0.0,
        init="latinhypercube",
        callback=lambda *a, **k: len(ev.r) >= budget,
    )
    return ev.result("differential evolution", seed)


def random_search(problem: Problem, budget: int = 200, seed: int = 0, batch: int = 50) -> Result:
    """Uniform draws over the domain box, ``budget`` runs in batches (the baseline)."""
    rng = np.random.default_rng(seed)
    lo = np.array([d.lo for d in problem.dims])
    hi = np.array([d.hi for d in problem.dims])
    ev = _Evaluator(problem, budget)
    while len(ev.r) < budget:
        ev(rng.uniform(lo, hi, (min(batch, budget - len(ev.r)), len(lo))))
    return ev.result("random", seed)


def replay(scenario_json: str) -> float:
    """max over joints of max |ξ| [1] of the stored scenario, run again on the batch engine."""
    from .scenario import Scenario
    from .study_engine import run_scenarios

    row = run_scenarios([Scenario.from_json(scenario_json)])[0]
    return float(max(np.inf if v is None else v for v in row[4]["max_abs_xi"]))


def falsify(key: str, out, budget: int = 200, seed: int = 0) -> dict:
    """Search claim ``key``'s worst case (:func:`search`) and store it in ``out/key/``: search.json
    (every point and its robustness, in order; runs to the first counterexample), worst.json (the
    worst case as a scenario), worst.npz (its record, batch engine), replay.json (worst.json run
    again: the same max |ξ| within REPLAY_TOL, else an error). Returns search.json's content."""
    from pathlib import Path

    from .errors import InputError, ToolkitError
    from .io import write_json, write_text
    from .runner import run as run_scenario

    probs = problems()
    if key not in probs:
        raise InputError(f"no search for claim {key!r}; searchable: {', '.join(probs)}")
    if budget < 1:
        raise InputError(f"the budget must be at least 1 run, got {budget}")
    p = probs[key]
    res = search(p, budget=budget, seed=seed)
    sc = p.scenario(res.points[res.worst])
    text = sc.to_json()
    folder = Path(out) / key
    folder.mkdir(parents=True, exist_ok=True)
    write_text(folder / "worst.json", text)
    run_scenario(sc, engine="kernels").save(folder / "worst.npz")
    again = replay(text)
    found = 1.0 - float(res.r[res.worst])
    write_json(folder / "replay.json", {"max_abs_xi_search": found, "max_abs_xi_replay": again, "tol": REPLAY_TOL})
    if not abs(again - found) <= REPLAY_TOL * max(1.0, abs(found)):
        raise ToolkitError(f"{key}: the worst case replays to max |xi| {again}, the search found {found}")
    d = res.as_dict() | {"worst_scenario": f"falsify/{key}/worst.json", "replay_max_abs_xi": again}
    write_json(folder / "search.json", d)
    return d
