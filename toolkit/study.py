"""Studies: many runs of one base scenario over grid axes (every combination) and random axes
(independent seeded draws), executed in chunks (in the calling process, or on Dask) and streamed to
a resumable Parquet store.

A study spec is a TOML file::

    [study]
    name = "forearm-mass-and-varsigma"
    runs = 200          # draws of the random axes per grid point
    seed = 1
    [base]              # scenario keys, as `scorbot scenario --set` takes them
    "controller.name" = "bsmc"
    duration = 10.0
    [grid]              # key = [values]
    "controller.varsigma" = [3.0, 10.0]
    [random]            # key = { uniform = [lo, hi] } | { normal = [mean, sd] } | { loguniform = [lo, hi] }
    "robot.link_mass.forearm" = { uniform = [1.795, 5.385] }
    [points]            # key = [value per point]: given points, every list of one length (zipped)
    "initial.q" = [[0.1, -0.1], [0.05, 0.02]]

Given points (``[points]``, e.g. the runs of a search, :mod:`toolkit.falsify`) are one more axis of
the grid, its slowest: grid point g is point g // P (P: the product of the grid axes' lengths) with
the grid axes' combination g % P, so the grid axes' values of a grid point read as without points.
A study with points has one more column, ``robustness`` = 1 - max_t max_i |ξ_i(t)| [1]
(:func:`toolkit.falsify.robustness`: at most 0 for a run that stopped, -1 where |ξ| is not finite).

Run k (0 <= k < grid points x runs) is grid point k // runs, draw k % runs; its random values come
from ``numpy.random.default_rng(SeedSequence(seed, spawn_key=(k,)))``, one draw per random axis in
the spec's order (two per axis for a per-joint key), so every run can be rebuilt alone
(:meth:`StudySpec.scenario`) and ``scorbot simulate --scenario`` reproduces its metrics.

The store (a folder of one Parquet file per finished chunk, with the study's identity and every
chunk's runs and checksum) is :mod:`toolkit.store`; running the chunks is :mod:`toolkit.study_run`.
Parquet through pyarrow was chosen for the per-run table: columnar, compressed, read by pandas,
polars, DuckDB and Spark alike, and a chunk is one self-contained file, so a stopped study keeps
every finished chunk and a restart runs only the missing ones.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from pathlib import Path

import numpy as np

from .errors import InputError, ToolkitError
from .inputs import load_toml
from .scenario import is_element_key

__all__ = ["StudySpec", "EXAMPLE_SPEC", "MAX_RUNS"]  # and, through the module's __getattr__: run_chunk,

MAX_RUNS = 10_000_000  # choice: a store of 10^7 rows (~2 GB of Parquet); beyond it, split the study
DISTS = ("uniform", "normal", "loguniform")
MAX_CHECKED_POINTS = 10_000  # choice: checks before a study (~0.4 ms each, ~4 s); past it, fewer points (check())
# choice: a normal axis is checked at mean -+ 4 sd before the study (P(|z| > 4) = 6.3e-5: a draw the
# runs refuse beyond that is a failed row; a spec whose refusals would be more common is refused)
NORMAL_CHECK_SD = 4.0


@dataclasses.dataclass(frozen=True)
class StudySpec:
    """name; runs: draws per grid point; seed; base, grid, random, points: as in the module docstring
    (tuples of (key, value) in the spec's order; points: (key, (value per point))); text: the TOML
    as given."""

    name: str
    runs: int
    seed: int
    base: tuple
    grid: tuple
    random: tuple
    text: str
    points: tuple = ()

    # -- parsing ------------------------------------------------------------------------------------
    @classmethod
    def from_toml(cls, text: str, where: str = "study spec", check: bool = True) -> StudySpec:
        """The spec of a TOML text; check: every run checked (:meth:`check`) before it is returned."""
        d = load_toml(text, where)  # the input layer: TOML's syntax, nesting, int64, finite numbers, strings
        unknown = sorted(set(d) - {"study", "base", "grid", "random", "points"})
        if unknown:
            raise InputError(f"{where}: unknown table [{unknown[0]}] (expected study, base, grid, random, points)")
        st = d.get("study")
        if not isinstance(st, dict):
            raise InputError(f"{where}: needs a [study] table with name, runs, seed")
        bad = sorted(set(st) - {"name", "runs", "seed"})
        if bad:
            raise InputError(f"{where}: unknown key '{bad[0]}' in [study]")
        name, runs, seed = st.get("name", "study"), st.get("runs", 1), st.get("seed", 0)
        if not isinstance(name, str) or not name:
            raise InputError(f"{where}: [study] name must be a non-empty string")
        for k, v in (("runs", runs), ("seed", seed)):
            if isinstance(v, bool) or not isinstance(v, int) or v < (1 if k == "runs" else 0):
                raise InputError(f"{where}: [study] {k} must be an integer >= {1 if k == 'runs' else 0}, got {v!r}")
        base = tuple(_flatten(d.get("base", {}), where, "base"))
        grid = []
        for k, v in _flatten(d.get("grid", {}), where, "grid"):
            if not isinstance(v, list) or not v:
                raise InputError(f"{where}: [grid] {k} must be a non-empty list of values")
            grid.append((k, tuple(v)))
        rnd = []
        for k, v in _flatten(d.get("random", {}), where, "random", leaf_tables=True):
            if not isinstance(v, dict) or len(v) != 1 or next(iter(v)) not in DISTS:
                raise InputError(
                    f"{where}: [random] {k} must be one of {{ {' | '.join(d_ + ' = [a, b]' for d_ in DISTS)} }}"
                )
            dist, par = next(iter(v.items()))
            if not (isinstance(par, list) and len(par) == 2 and all(_is_num(x) for x in par)):
                raise InputError(f"{where}: [random] {k}: {dist} needs two numbers, got {par!r}")
            a, b = float(par[0]), float(par[1])
            if dist == "normal" and not b > 0:
                raise InputError(f"{where}: [random] {k}: normal needs sd > 0, got {b}")
            if dist in ("uniform", "loguniform") and not a < b:
                raise InputError(f"{where}: [random] {k}: {dist} needs lo < hi, got [{a}, {b}]")
            if dist == "loguniform" and not a > 0:
                raise InputError(f"{where}: [random] {k}: loguniform needs lo > 0, got {a}")
            rnd.append((k, dist, (a, b)))
        points = []
        for k, v in _flatten(d.get("points", {}), where, "points"):
            if not isinstance(v, list) or not v or not all(_is_value(x) for x in v):
                raise InputError(f"{where}: [points] {k} must be a non-empty list of numbers or of lists of numbers")
            points.append((k, tuple(v)))
        if len({len(v) for _, v in points}) > 1:
            raise InputError(f"{where}: the [points] lists must all have one length (one value per point)")
        keys = [k for k, _ in grid] + [k for k, _, _ in rnd] + [k for k, _ in points]
        dup = {k for k in keys if keys.count(k) > 1}
        if dup:
            raise InputError(f"{where}: key '{sorted(dup)[0]}' is on more than one axis")
        unlocked = [k for k in keys if k.startswith("robot.lock.") and k not in dict(base)]
        if unlocked:  # locking a joint removes it: the runs would be on arms of other joint counts
            raise InputError(
                f"{where}: {unlocked[0]} on an axis needs {unlocked[0]} in [base] too: a study is on one "
                f"arm, and locking a joint takes it out (the axis then moves the locked joint's position)"
            )
        out = cls(name, runs, seed, base, tuple(grid), tuple(rnd), text, tuple(points))
        if out.total > MAX_RUNS:
            raise InputError(f"{where}: {out.total} runs exceed the limit of {MAX_RUNS:.0e} per study")
        if check:
            out.check()
        return out

    @classmethod
    def from_file(cls, path, check: bool = True) -> StudySpec:
        path = Path(path)
        try:
            if path.stat().st_size > 1_000_000:
                raise InputError(f"study spec {path} is larger than 1 MB")
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot read study spec {path}: {getattr(exc, 'strerror', None) or exc}") from None
        return cls.from_toml(text, str(path), check)

    def with_changes(self, runs: int | None = None, sets=()) -> StudySpec:
        """A copy with ``runs`` draws per grid point and extra base keys ("KEY=VALUE")."""
        base = list(self.base)
        axes = {k: "random" for k, _, _ in self.random} | {k: "points" for k, _ in self.points}
        axes |= {k: "grid" for k, _ in self.grid}
        for c in sets:
            k, sep, v = c.partition("=")
            if not sep:
                raise InputError(f"--set needs KEY=VALUE, got {c!r}")
            if k.strip() in axes:
                kind = axes[k.strip()]
                raise InputError(f"--set {k.strip()}: that key is a {kind} axis of the study; change it in the spec")
            base.append((k.strip(), _parse(v.strip())))
        if runs is not None and (isinstance(runs, bool) or runs < 1):
            raise InputError(f"--runs must be a positive integer, got {runs}")
        if runs is None and not sets:
            return self
        out = dataclasses.replace(self, runs=runs or self.runs, base=tuple(dict(base).items()))
        out = dataclasses.replace(out, text=out.to_toml())  # what the workers and the store see
        if out.total > MAX_RUNS:
            raise InputError(f"{out.total} runs exceed the limit of {MAX_RUNS:.0e} per study")
        out.check()
        return out

    def to_toml(self) -> str:
        """The spec as TOML (the text a changed spec is stored and sent to the workers as)."""

        def val(v):
            if isinstance(v, bool):
                return "true" if v else "false"
            if isinstance(v, (int, float)):
                return repr(float(v)) if isinstance(v, float) else str(v)
            if isinstance(v, str):
                return _toml_str(v)
            if isinstance(v, (list, tuple)):
                return "[" + ", ".join(val(x) for x in v) + "]"
            raise InputError(f"cannot write {v!r} into a study spec")

        lines = ["[study]", f"name = {_toml_str(self.name)}", f"runs = {self.runs}", f"seed = {self.seed}", "[base]"]
        lines += [f"{_toml_str(k)} = {val(v)}" for k, v in self.base]
        lines.append("[grid]")
        lines += [f"{_toml_str(k)} = {val(list(v))}" for k, v in self.grid]
        lines.append("[random]")
        lines += [f"{_toml_str(k)} = {{ {d} = {val(list(p))} }}" for k, d, p in self.random]
        if self.points:
            lines.append("[points]")
            lines += [f"{_toml_str(k)} = {val(list(v))}" for k, v in self.points]
        text = "\n".join(lines) + "\n"
        try:  # what is stored must read back as this spec
            again = StudySpec.from_toml(text, check=False)
        except InputError as exc:
            raise InputError(f"the changed spec cannot be written as TOML ({exc})") from None
        if (again.name, again.base, again.grid, again.random, again.points) != (
            self.name,
            self.base,
            self.grid,
            self.random,
            self.points,
        ):
            raise InputError("the changed spec does not read back as itself from TOML; refused")
        return text

    def check(self) -> None:
        """Check the study's runs before any work starts, as the batch engine would take them
        (:func:`toolkit.study_engine.batch_inputs`: every key's existence, shape, unit and sign, the
        files, the steps and substeps limits, and that each law on a grid takes the base's law
        parameters): every grid point without its draws (past MAX_CHECKED_POINTS points: every value
        of each grid axis, the other axes at their first value), and each uniform or loguniform random
        axis at both ends of its range, and each normal axis at its mean -+ NORMAL_CHECK_SD standard
        deviations, on every one of those points (on grid point 0 alone when that would be more than
        MAX_CHECKED_POINTS checks). What only a run finds (a normal draw further out, 6e-5 of the
        draws at 4 sd, or a combination of values) is stored as a failed row."""
        n = self.grid_points
        sizes = self._sizes()
        if n <= MAX_CHECKED_POINTS:
            points = range(n)
        else:
            points = sorted({_ravel([j if a == i else 0 for a in range(len(sizes))], sizes)
                             for i, m in enumerate(sizes) for j in range(m)})  # fmt: skip
        timing = [k for k, _, _ in self.random if k in ("duration", "period")]
        if timing:  # a continuous draw is almost never a whole number of periods: every run would fail
            raise InputError(
                f"study '{self.name}': a random axis on {timing[0]} draws values that are not whole numbers of "
                "periods, so every run would fail; put it on the grid (e.g. [grid] duration = [5.0, 10.0])"
            )
        kinds = _kinds(self._base_scenario())
        ends = [(k, x, what) for k, d, (a, b) in self.random for x, what in _ends(d, a, b)]
        with_ends = set(points) if len(points) * (1 + len(ends)) <= MAX_CHECKED_POINTS else {0}
        for g in [0, *points]:
            sc = self._check_run(
                lambda g=g: self.scenario(g * self.runs, draws=False), f"grid point {g} ({self._point_text(g)})"
            )
            for k, x, what in ends if g in with_ends else ():
                v = [x] * self.joints if kinds.get(k) == "joint" else x
                where = f"grid point {g} ({self._point_text(g)}), random axis {k} at {x:g} ({what})"
                self._check_run(
                    lambda v=v, k=k, sc=sc, where=where: sc.set(k, v, f"study '{self.name}': {where}"), where
                )
            with_ends.discard(g)

    def _check_run(self, make, where: str):
        """The scenario make() builds, checked as the batch engine takes it; InputError naming ``where``."""
        from .simulate import steps_for
        from .study_engine import batch_inputs

        try:
            sc = make()
            steps_for(float(sc.duration), float(sc.period))
            batch_inputs([sc])
        except ToolkitError as exc:
            raise InputError(f"study '{self.name}': {where}: {exc}") from None
        return sc

    def _point_text(self, g: int) -> str:
        return ", ".join(f"{k}={v}" for k, v in self._grid_axes(g).items()) or "the base"

    def _sizes(self) -> list[int]:
        """The lengths of the grid's axes, the points' first (the slowest) when there are points."""
        return ([len(self.points[0][1])] if self.points else []) + [len(v) for _, v in self.grid]

    def _grid_axes(self, g: int) -> dict:
        """{key: value} of grid point g on the points' keys and the grid axes."""
        js = _unravel(g, self._sizes())
        out = {}
        if self.points:
            out = {k: v[js[0]] for k, v in self.points}
            js = js[1:]
        for (k, v), j in zip(self.grid, js, strict=True):
            out[k] = v[j]
        return out

    # -- the runs -----------------------------------------------------------------------------------
    @property
    def grid_points(self) -> int:
        return math.prod(self._sizes())

    @property
    def total(self) -> int:
        return self.grid_points * self.runs

    @functools.cached_property
    def _base_key(self) -> str:
        return json.dumps(self.base, sort_keys=True, default=str)  # base values may be lists

    @functools.cached_property
    def _random_plan(self) -> list:
        """(key, distribution, (a, b), per joint) of every random axis (a per-joint key draws n values)."""
        kinds = _kinds(self._base_scenario())
        return [(k, d, p, kinds.get(k) == "joint") for k, d, p in self.random]

    @functools.cached_property
    def joints(self) -> int:
        """The joint count n of the base's arm (after its locks): a random per-joint axis draws n
        values, each metric has n columns."""
        return len(self._fitted_base().initial.q)

    def _base_scenario(self):
        key = self._base_key
        if key not in _BASES:
            if len(_BASES) > 32:
                _BASES.clear()
            _BASES[key] = self._make_base()
        return _BASES[key]

    def _make_base(self):
        from .scenario import paper_scenario

        base = dict(self.base)
        name = base.pop("controller.name", "bsmc")
        sc = paper_scenario(name, urdf=base.pop("robot.urdf", None))
        return sc.with_changes([(k, v) for k, v in base.items() if not is_element_key(k)])

    def _fitted_base(self):
        """The base fitted to its arm (loads the robot), with the base's KEY[i] values set."""
        key = ("fitted", self._base_key)
        if key not in _BASES:
            _BASES[key] = _fitted(self._base_scenario(), dict(self.base))
        return _BASES[key]

    def know_joints(self, n: int) -> None:
        """Take the arm's joint count from a store that recorded it (reading a store needs no robot)."""
        self.__dict__["joints"] = int(n)

    def axis_values(self, index: int) -> dict:
        """{key: value} of run ``index`` on every axis (grid and random)."""
        if not (0 <= index < self.total):
            raise InputError(f"run index {index} is outside the study's 0..{self.total - 1}")
        g, _ = divmod(index, self.runs)
        vals = self._grid_axes(g)
        if self.random:
            rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(index,)))
            for k, dist, (a, b), per_joint in self._random_plan:
                n = self.joints if per_joint else 1
                if dist == "uniform":
                    x = rng.uniform(a, b, n)
                elif dist == "normal":
                    x = rng.normal(a, b, n)
                else:
                    x = np.exp(rng.uniform(math.log(a), math.log(b), n))
                vals[k] = x.tolist() if per_joint else float(x[0])
        return vals

    def scenario(self, index: int, draws: bool = True):
        """The scenario of run ``index``: the base, then its grid and random values (draws=False: its
        grid values only). A law chosen on an axis (``controller.name``) is set first and the base's
        law parameters applied to it after, so that they are never dropped (a law that does not take
        one is refused)."""
        axes = self.axis_values(index)
        if not draws:
            axes = {k: v for k, v in axes.items() if k in dict(self.grid) or k in dict(self.points)}
        if "controller.name" in axes:
            from .scenario import paper_scenario

            base = dict(self.base)
            base.pop("controller.name", None)
            sc = paper_scenario(axes.pop("controller.name"), urdf=base.pop("robot.urdf", None))
            sc = _fitted(sc.with_changes([kv for kv in base.items() if not is_element_key(kv[0])]), base)
        else:
            sc = self._fitted_base()
        for k, v in axes.items():
            sc = sc.set(k, v, f"study '{self.name}' run {index}: axis {k}")
        return sc


_BASES: dict = {}
_KINDS: dict = {}


def _fitted(sc, base: dict):
    """The scenario fitted to its arm (toolkit.loading.fit_to_robot: every per-joint value for its n
    joints), then the base's KEY[i] values set on it."""
    from .loading import fit_to_robot, load_robot

    sc = fit_to_robot(sc, load_robot(sc))
    for k, v in base.items():
        if is_element_key(k):
            sc = sc.set(k, v)
    return sc


def _kinds(sc) -> dict:
    """{key: leaf kind} of a scenario (cached per scenario)."""
    if id(sc) not in _KINDS:
        _KINDS[id(sc)] = (sc, {k: info.kind for k, info, _ in sc.keys()})
    return _KINDS[id(sc)][1]


def _ends(dist: str, a: float, b: float) -> list[tuple[float, str]]:
    """(value, what it is) of each value a random axis is checked at before a study: a uniform or
    loguniform range's ends [a, b], a normal's mean a -+ NORMAL_CHECK_SD standard deviations b."""
    if dist != "normal":
        return [(a, f"an end of its {dist} range"), (b, f"an end of its {dist} range")]
    n = f"{NORMAL_CHECK_SD:g}"
    return [(a + s * NORMAL_CHECK_SD * b, f"mean {c} {n} sd of its normal; a normal axis is checked {n} sd either side")
            for s, c in ((-1, "-"), (1, "+"))]  # fmt: skip


def _is_num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _is_value(x) -> bool:
    """A point's value: a number, or a non-empty list of numbers (one per joint)."""
    return _is_num(x) or (isinstance(x, list) and bool(x) and all(_is_num(y) for y in x))


def _parse(text):
    try:
        return json.loads(text)
    except ValueError:
        return text


def _flatten(table, where, name, prefix="", leaf_tables=False):
    """Dotted keys of a TOML table: quoted ("controller.c") or nested ([grid.controller] c = ...)."""
    if not isinstance(table, dict):
        raise InputError(f"{where}: [{name}] must be a table")
    for k, v in table.items():
        key = prefix + k
        if isinstance(v, dict) and not (leaf_tables and set(v) <= set(DISTS)):
            yield from _flatten(v, where, name, key + ".", leaf_tables)
        else:
            yield key, v


def _toml_str(s: str) -> str:
    """A TOML basic string: JSON's escapes (TOML shares them), characters outside the Basic
    Multilingual Plane as themselves (JSON's surrogate pairs are not TOML), DEL escaped."""
    try:
        s.encode("utf-8")
    except UnicodeEncodeError:
        raise InputError(f"{s!r} holds a lone surrogate, which no TOML or UTF-8 file can hold") from None
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _ravel(js, sizes) -> int:
    g = 0
    for j, n in zip(js, sizes, strict=True):
        g = g * n + j
    return g


def _unravel(g, sizes):
    out = []
    for n in reversed(sizes):
        g, j = divmod(g, n)
        out.append(j)
    return list(reversed(out))


EXAMPLE_SPEC = """# A study: BSMC on the paper's scenario (Section 4) under forearm-mass mismatch, for two
# boundary layers varsigma. Run it with:  scorbot study run example.toml --out results/studies/example
[study]
name = "example-forearm-mass-and-varsigma"
runs = 6            # draws of the random axes per grid point (2 grid points: 12 runs)
seed = 1

[base]              # scenario keys, as `scorbot scenario --set` takes them
"controller.name" = "bsmc"
duration = 2.0      # [s] (the paper's runs are 10 s)

[grid]              # key = [values]: every combination
"controller.varsigma" = [3.0, 10.0]      # [1/s]

[random]            # key = { uniform = [lo, hi] } | { normal = [mean, sd] } | { loguniform = [lo, hi] }
"robot.link_mass.forearm" = { uniform = [1.795, 5.385] }   # [kg], Table 1's 3.59 kg x 0.5 .. 1.5
"initial.q" = { uniform = [-0.15, 0.15] }                   # [rad], inside rho(0) = 0.2 rad (eq. 41)
"""
