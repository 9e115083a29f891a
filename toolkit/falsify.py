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

The search's runs are a study in the toolkit's store (:func:`write_store`, :mod:`toolkit.store`):
its spec (:meth:`Problem.spec`) holds the claim's fixed changes as its base and the evaluated
points, in order, as its ``[points]`` (one grid point per run), and each run's row is the row a
study writes (:func:`toolkit.study_chunk.run_row`) from the search's own engine result, with its
robustness r; ``scorbot study show DIR`` reads it, ``scorbot study show DIR --run K --scenario``
prints run K's scenario, and ``scorbot study run DIR/spec.toml --out DIR`` finds it complete. The
worst case is stored as a scenario (JSON, :meth:`toolkit.scenario.Scenario.to_json`) and
:func:`replay` runs it again through the same engine: the same max |ξ| to 1e-9.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .study_chunk import robustness  # the search's objective, one definition with the store's rows

__all__ = [
    "Dim", "Problem", "PROBLEMS", "Result", "robustness", "search", "random_search", "replay", "falsify",
    "write_store", "store_points",
]  # fmt: skip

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

    def values(self, x, base=None) -> dict:
        """{scenario key: value} of the domain point x (one value per dim; a per-joint key's other
        elements from the base)."""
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
        return vals

    def scenario(self, x, base=None):
        """The scenario of the domain point x (one value per dim)."""
        sc = base if base is not None else self.base()
        return sc.with_changes(list(self.values(x, sc).items()))

    def spec(self, points, seed: int = 0):
        """The study of the points (N, dims), in order (:class:`toolkit.study.StudySpec`): the law
        and the fixed changes as its base, the points' scenario values as its ``[points]``, one
        run each; seed: the search's (recorded; the study has no random axis)."""
        from .study import StudySpec

        base = self.base()
        vals = [self.values(x, base) for x in points]
        pts = tuple((k, tuple(v[k] for v in vals)) for k in (vals[0] if vals else {}))
        st = StudySpec(f"falsify-{self.claim}", 1, int(seed), (("controller.name", self.law), *self.changes), (), (),
                       "", pts)  # fmt: skip
        return StudySpec.from_toml(st.to_toml(), f"the study of {self.claim}'s search", check=False)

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


@dataclass
class Result:
    """points: (N, dims) in evaluation order; r: (N,) robustness [1]; method; seed; budget; rows:
    the engine's result of each run (:func:`toolkit.study_engine.run_scenarios`), in order."""

    problem: Problem
    method: str
    seed: int
    budget: int
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    r: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rows: list = field(default_factory=list)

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
        self.rows: list = []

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
            self.rows.extend(rows)
        return r

    def result(self, method: str, seed: int) -> Result:
        return Result(self.problem, method, seed, self.budget, np.array(self.points), np.array(self.r), self.rows)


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


STORE = "runs"  # the search's store: out/key/runs/


def write_store(res: Result, path) -> None:
    """Write the search's runs as a study into the store ``path`` (:mod:`toolkit.store`: spec.toml,
    study.json, one Parquet chunk per chunk of runs), each row from the search's own engine result
    (so its robustness is the search's, bit for bit). A store of another search there (another
    budget, seed or toolkit) is replaced; a store of this one is kept (its chunks checked)."""
    from .identity import study_identity
    from .store import StudyStore
    from .study_chunk import run_row
    from .study_run import chunk_size_for

    st = res.problem.spec(res.points, res.seed)
    size = chunk_size_for(st)
    ident = study_identity(st, size)
    _drop_other_store(Path(path), ident["id"])
    with StudyStore(path, st, size, ident) as store:
        chunks = store.chunks()
        for c in store.missing():
            store.write_chunk(c, [run_row(st, k, res.rows[k]) for k in chunks[c]])


def _drop_other_store(path: Path, ident: str) -> None:
    """Delete the files of a study store at ``path`` that is not study ``ident`` (its study.json,
    spec.toml, lock and chunks; anything else there stays, and the store then refuses the folder)."""
    import json
    import os

    info = path / "study.json"
    if path.is_symlink() or not info.is_file() or info.is_symlink():
        return  # no store, or one the store refuses itself (a link)
    try:
        old = json.loads(info.read_text(encoding="utf-8")).get("identity", {}).get("id")
    except (OSError, ValueError, AttributeError):
        old = None
    if old == ident:
        return
    chunks = path / "chunks"
    if chunks.is_dir() and not chunks.is_symlink():
        for f in chunks.iterdir():
            if f.name.startswith("chunk-") and f.name.endswith(".parquet"):
                f.unlink()
        if not any(chunks.iterdir()):
            chunks.rmdir()
    for name in ("study.json", "spec.toml", ".lock"):
        if os.path.lexists(path / name):
            (path / name).unlink()


def store_points(path) -> list[dict]:
    """[{"point", "robustness"}] of every run in the search's store ``path``, in run order (the
    evidence of the claim: toolkit.claims_registry), read back from the store's chunks."""
    from .store import read_store

    st, _, table = read_store(path)
    keys = [k for k, _ in st.points]
    out = []
    for k, r in zip(table.column("run").to_pylist(), table.column("robustness").to_pylist(), strict=True):
        vals = st.axis_values(int(k))
        text = ", ".join(f"{key} = {_g(vals[key])}" for key in keys)
        out.append({"point": text, "robustness": r})
    return out


def _g(v) -> str:
    return "[" + ", ".join(f"{float(x):.5g}" for x in v) + "]" if isinstance(v, list) else f"{float(v):.5g}"


def falsify(key: str, out, budget: int = 200, seed: int = 0) -> dict:
    """Search claim ``key``'s worst case (:func:`search`) and store it in ``out/key/``: runs/ (the
    search's runs, a study store: :func:`write_store`), search.json (the search: budget, runs to
    the first counterexample, the worst point and the store), worst.json (the worst case as a
    scenario), worst.npz (its record, batch engine), replay.json (worst.json run again: the same
    max |ξ| within REPLAY_TOL, else an error). Returns search.json's content and ``points``, every
    run's point and robustness read back from the store."""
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
    write_store(res, folder / STORE)
    write_text(folder / "worst.json", text)
    run_scenario(sc, engine="kernels").save(folder / "worst.npz")
    again = replay(text)
    found = 1.0 - float(res.r[res.worst])
    write_json(folder / "replay.json", {"max_abs_xi_search": found, "max_abs_xi_replay": again, "tol": REPLAY_TOL})
    if not abs(again - found) <= REPLAY_TOL * max(1.0, abs(found)):
        raise ToolkitError(f"{key}: the worst case replays to max |xi| {again}, the search found {found}")
    d = {k: v for k, v in res.as_dict().items() if k != "points"}
    d |= {"worst_scenario": f"falsify/{key}/worst.json", "store": f"falsify/{key}/{STORE}", "replay_max_abs_xi": again}
    write_json(folder / "search.json", d)
    return d | {"points": store_points(folder / STORE)}
