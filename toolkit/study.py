"""Studies: many runs of one base scenario over grid axes (every combination) and random axes
(independent seeded draws), executed in chunks on Dask and streamed to a resumable Parquet store.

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

Run k (0 <= k < grid points x runs) is grid point k // runs, draw k % runs; its random values come
from ``numpy.random.default_rng(SeedSequence(seed, spawn_key=(k,)))``, one draw per random axis in
the spec's order (two per axis for a per-joint key), so every run can be rebuilt alone
(:meth:`StudySpec.scenario`) and ``scorbot simulate --scenario`` reproduces its metrics.

The store (a folder) holds ``spec.toml`` (the spec as given), ``study.json`` (its name, size,
toolkit version) and ``chunks/chunk-NNNNNN.parquet``: one Parquet file per finished chunk of runs,
written atomically as the chunk finishes. Parquet through pyarrow was chosen for the per-run table:
columnar, compressed, read by pandas, polars, DuckDB and Spark alike, and a chunk is one
self-contained file, so a stopped study keeps every finished chunk and a restart runs only the
missing ones. A lock file (``fcntl.flock``) keeps two studies from writing one store at once.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import logging
import math
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import tomllib

from . import __version__
from .errors import InputError, ToolkitError

__all__ = ["StudySpec", "StudyStore", "run_chunk", "run_study", "EXAMPLE_SPEC", "StudyResult", "MAX_RUNS"]

MAX_RUNS = 10_000_000  # choice: a store of 10^7 rows (~2 GB of Parquet); beyond it, split the study
DISTS = ("uniform", "normal", "loguniform")
STORE_VERSION = 1


@dataclasses.dataclass(frozen=True)
class StudySpec:
    """name; runs: draws per grid point; seed; base, grid, random: as in the module docstring
    (tuples of (key, value) in the spec's order); text: the TOML as given."""

    name: str
    runs: int
    seed: int
    base: tuple
    grid: tuple
    random: tuple
    text: str

    # -- parsing ------------------------------------------------------------------------------------
    @classmethod
    def from_toml(cls, text: str, where: str = "study spec") -> StudySpec:
        try:
            d = tomllib.loads(text)
        except (tomllib.TOMLDecodeError, RecursionError) as exc:
            raise InputError(f"{where}: not valid TOML ({exc})") from None
        unknown = sorted(set(d) - {"study", "base", "grid", "random"})
        if unknown:
            raise InputError(f"{where}: unknown table [{unknown[0]}] (expected study, base, grid, random)")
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
        keys = [k for k, _ in grid] + [k for k, _, _ in rnd]
        dup = {k for k in keys if keys.count(k) > 1}
        if dup:
            raise InputError(f"{where}: key '{sorted(dup)[0]}' is on more than one axis")
        out = cls(name, runs, seed, base, tuple(grid), tuple(rnd), text)
        if out.total > MAX_RUNS:
            raise InputError(f"{where}: {out.total} runs exceed the limit of {MAX_RUNS:.0e} per study")
        out.check()
        return out

    @classmethod
    def from_file(cls, path) -> StudySpec:
        path = Path(path)
        try:
            if path.stat().st_size > 1_000_000:
                raise InputError(f"study spec {path} is larger than 1 MB")
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot read study spec {path}: {getattr(exc, 'strerror', None) or exc}") from None
        return cls.from_toml(text, str(path))

    def with_changes(self, runs: int | None = None, sets=()) -> StudySpec:
        """A copy with ``runs`` draws per grid point and extra base keys ("KEY=VALUE")."""
        base = list(self.base)
        for c in sets:
            k, sep, v = c.partition("=")
            if not sep:
                raise InputError(f"--set needs KEY=VALUE, got {c!r}")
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
                return json.dumps(v)
            if isinstance(v, (list, tuple)):
                return "[" + ", ".join(val(x) for x in v) + "]"
            raise InputError(f"cannot write {v!r} into a study spec")

        lines = ["[study]", f"name = {json.dumps(self.name)}", f"runs = {self.runs}", f"seed = {self.seed}", "[base]"]
        lines += [f"{json.dumps(k)} = {val(v)}" for k, v in self.base]
        lines.append("[grid]")
        lines += [f"{json.dumps(k)} = {val(list(v))}" for k, v in self.grid]
        lines.append("[random]")
        lines += [f"{json.dumps(k)} = {{ {d} = {val(list(p))} }}" for k, d, p in self.random]
        return "\n".join(lines) + "\n"

    def check(self) -> None:
        """Build the scenario of the first draw of every grid point (up to 1000 of them) and of the
        last run: every key checked (existence, shape, unit, sign, and that each law on a grid takes
        the base's law parameters) before any work starts."""
        n = self.grid_points
        for g in range(min(n, 1000)):
            self.scenario(g * self.runs)
        if self.total > 1:
            self.scenario(self.total - 1)

    # -- the runs -----------------------------------------------------------------------------------
    @property
    def grid_points(self) -> int:
        return math.prod(len(v) for _, v in self.grid) if self.grid else 1

    @property
    def total(self) -> int:
        return self.grid_points * self.runs

    def _base_scenario(self):
        key = json.dumps(self.base, sort_keys=True, default=str)  # base values may be lists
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
        return sc.with_changes([(k, v) for k, v in base.items()])

    def axis_values(self, index: int) -> dict:
        """{key: value} of run ``index`` on every axis (grid and random)."""
        if not (0 <= index < self.total):
            raise InputError(f"run index {index} is outside the study's 0..{self.total - 1}")
        g, _ = divmod(index, self.runs)
        vals = {}
        for (k, values), j in zip(self.grid, _unravel(g, [len(v) for _, v in self.grid]), strict=True):
            vals[k] = values[j]
        if self.random:
            rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(index,)))
            kinds = _kinds(self._base_scenario())
            for k, dist, (a, b) in self.random:
                n = 2 if kinds.get(k) == "joint" else 1
                if dist == "uniform":
                    x = rng.uniform(a, b, n)
                elif dist == "normal":
                    x = rng.normal(a, b, n)
                else:
                    x = np.exp(rng.uniform(math.log(a), math.log(b), n))
                vals[k] = x.tolist() if n == 2 else float(x[0])
        return vals

    def scenario(self, index: int):
        """The scenario of run ``index``: the base, then its grid and random values. A law chosen on
        an axis (``controller.name``) is set first and the base's law parameters applied to it after,
        so that they are never dropped (a law that does not take one is refused)."""
        axes = self.axis_values(index)
        if "controller.name" in axes:
            from .scenario import paper_scenario

            base = dict(self.base)
            base.pop("controller.name", None)
            sc = paper_scenario(axes.pop("controller.name"), urdf=base.pop("robot.urdf", None))
            sc = sc.with_changes(list(base.items()))
        else:
            sc = self._base_scenario()
        for k, v in axes.items():
            sc = sc.set(k, v, f"study '{self.name}' run {index}: axis {k}")
        return sc


_BASES: dict = {}
_KINDS: dict = {}


def _kinds(sc) -> dict:
    """{key: leaf kind} of a scenario (cached per scenario)."""
    if id(sc) not in _KINDS:
        _KINDS[id(sc)] = (sc, {k: info.kind for k, info, _ in sc.keys()})
    return _KINDS[id(sc)][1]


def _is_num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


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


def _unravel(g, sizes):
    out = []
    for n in reversed(sizes):
        g, j = divmod(g, n)
        out.append(j)
    return list(reversed(out))


# -- one chunk of runs (what a Dask task does) -------------------------------------------------------
def run_chunk(spec_text: str, indices: list[int], engine: str = "auto", threads: int | None = 1) -> list[dict]:
    """Rows (one per run) of the runs ``indices`` of the study: its axis values, completion, stop
    time and reason, and the run's metrics per joint, from the batch engine (compiled kernels on
    the planar closed form; Pinocchio's ABA for another 2-DoF model, or with engine="python").
    Pure: the same indices give the same rows. threads: numba threads (1 inside a Dask worker)."""
    from .study_engine import run_scenarios

    st = StudySpec.from_toml(spec_text)
    scs, ok, rows = [], [], {}
    for k in indices:
        try:
            scs.append(st.scenario(k))
            ok.append(k)
        except InputError as exc:  # e.g. a drawn value the scenario refuses: a failed run, kept
            rows[k] = _row(st, k, None, str(exc))
    for k, res in zip(ok, run_scenarios(scs, threads=threads, engine=engine) if scs else [], strict=True):
        rows[k] = _row(st, k, res, None)
    return [rows[k] for k in indices]


def _row(st: StudySpec, k: int, res, error) -> dict:
    g, r = divmod(k, st.runs)
    row = {"run": k, "grid_point": g, "draw": r}
    for key, v in st.axis_values(k).items():
        if isinstance(v, list):
            for i, x in enumerate(v):
                row[f"{key}[{i + 1}]"] = float(x)
        else:
            row[key] = v if isinstance(v, str) else float(v)
    if res is None:
        row.update(completed=False, failed=True, stop_time=0.0, stop_reason=error, sim_seconds=0.0, engine="")
        return row
    completed, stop_time, reason, sim, metrics, engine = res
    row.update(
        completed=completed, failed=False, stop_time=stop_time, stop_reason=reason, sim_seconds=sim, engine=engine
    )
    for name, per_joint in metrics.items():
        for i, v in enumerate(per_joint, 1):
            row[f"{name}_{i}"] = v
    return row


# -- the store ------------------------------------------------------------------------------------------
class StudyStore:
    """A folder of Parquet chunks (see the module docstring). Use as a context manager: it holds
    the store's lock while open."""

    def __init__(self, path, st: StudySpec, chunk_size: int):
        self.path = Path(path)
        self.spec = st
        self.chunk_size = chunk_size
        self._lock = None

    def __enter__(self):
        from .io import write_json, write_text

        try:  # a folder of the user's that is not a store is never written into
            foreign = self.path.is_dir() and not (self.path / "study.json").is_file() and any(self.path.iterdir())
        except OSError as exc:
            raise ToolkitError(f"cannot open the study store {self.path}: {exc.strerror}") from None
        if foreign:
            raise ToolkitError(f"{self.path} is not empty and not a study store: use a new or empty folder for --out")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            (self.path / "chunks").mkdir(exist_ok=True)
            self._lock = open(self.path / ".lock", "a")  # noqa: SIM115 (held while the store is open)
        except OSError as exc:
            raise ToolkitError(f"cannot open the study store {self.path}: {exc.strerror}") from None
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise ToolkitError(
                f"the study store {self.path} is in use by another study (lock {self.path / '.lock'})"
            ) from None
        info = self.path / "study.json"
        mine = {
            "store_version": STORE_VERSION,
            "name": self.spec.name,
            "runs_total": self.spec.total,
            "chunk_size": self.chunk_size,
        }
        if info.is_file():
            try:
                old = json.loads(info.read_text(encoding="utf-8"))
                old_spec = (self.path / "spec.toml").read_text(encoding="utf-8")
            except (OSError, ValueError) as exc:
                raise ToolkitError(f"{self.path} is not a readable study store ({exc})") from None
            if old_spec != self.spec.text or {k: old.get(k) for k in mine} != mine:
                raise ToolkitError(
                    f"{self.path} holds another study ('{old.get('name')}', {old.get('runs_total')} runs, chunks of "
                    f"{old.get('chunk_size')}); use another --out, or the same spec, --runs and --set"
                )
        else:
            write_text(self.path / "spec.toml", self.spec.text)
            write_json(info, mine | {"toolkit_version": __version__, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")})
        return self

    def __exit__(self, *exc):
        if self._lock is not None:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()

    def chunks(self) -> list[list[int]]:
        n = self.spec.total
        return [list(range(a, min(a + self.chunk_size, n))) for a in range(0, n, self.chunk_size)]

    def chunk_file(self, c: int) -> Path:
        return self.path / "chunks" / f"chunk-{c:06d}.parquet"

    def missing(self) -> list[int]:
        """The chunks still to run; a chunk file that is there but unreadable is refused now, before
        any work (delete it to have it run again)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        out = []
        for c in range(len(self.chunks())):
            f = self.chunk_file(c)
            if not f.is_file():
                out.append(c)
                continue
            try:
                pq.read_metadata(f)
            except (OSError, pa.ArrowException) as exc:
                raise ToolkitError(f"{f} is not a readable chunk ({exc}); delete it to run it again") from None
        return out

    def write_chunk(self, c: int, rows: list[dict]) -> None:
        """Write chunk c atomically. Every chunk has the same columns and types (a metric that no run
        of the chunk has, e.g. no first violation, is a float64 column of nulls, not a null-typed one),
        so that any Parquet reader reads the folder as one table."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        from .io import atomic_write
        from .study_engine import METRIC_NAMES

        cols = [f"{m}_{i}" for m in METRIC_NAMES for i in (1, 2)]
        rows = [{**dict.fromkeys(cols), **r} for r in rows]
        table = pa.Table.from_pylist(rows)
        for i, f in enumerate(table.schema):
            if pa.types.is_null(f.type):
                table = table.set_column(i, pa.field(f.name, pa.float64()), table.column(i).cast(pa.float64()))
        atomic_write(self.chunk_file(c), lambda tmp: pq.write_table(table, tmp))


def read_store(path):
    """(spec, info, table) of a study store; table: a pyarrow Table of every finished run, sorted by run."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    try:
        info = json.loads((path / "study.json").read_text(encoding="utf-8"))
        st = StudySpec.from_toml((path / "spec.toml").read_text(encoding="utf-8"), str(path / "spec.toml"))
    except (OSError, ValueError) as exc:
        raise InputError(f"{path} is not a study store ({getattr(exc, 'strerror', None) or exc})") from None
    files = sorted((path / "chunks").glob("chunk-*.parquet"))
    try:
        tables = [pq.read_table(f) for f in files]
    except (OSError, pa.ArrowException) as exc:
        raise InputError(f"{path}: a chunk is unreadable ({exc})") from None
    table = (
        pa.concat_tables(tables, promote_options="default") if tables else pa.table({"run": pa.array([], pa.int64())})
    )
    if tables:
        table = table.sort_by("run")
    return st, info, table


# -- execution ------------------------------------------------------------------------------------------
@dataclasses.dataclass
class StudyResult:
    """What ``scorbot study run --json`` prints."""

    out: str
    runs_total: int
    runs_new: int
    runs_done: int
    runs_failed: int
    sim_seconds: float
    wall_time: float
    engine: str
    scheduler: str
    workers: int
    interrupted: bool = False

    def as_dict(self) -> dict:
        return dataclasses.asdict(self) | {"units": {"sim_seconds": "s (simulated run-seconds)", "wall_time": "s"}}


KERNEL_STEP_COST = 5e-7  # s per step and run of the compiled kernels (BSMC, measured by analyses/bench_study.py)
IN_PROCESS_BELOW = 3.0  # choice: s of estimated work under which a local cluster (~3 s to start) is not worth it


def work_estimate(st: StudySpec) -> float:
    """Estimated wall time [s] of the study's runs on one core of the compiled kernels."""
    sc = st.scenario(0)
    return st.total * float(sc.duration) / float(sc.period) * KERNEL_STEP_COST


def chunk_size_for(st: StudySpec) -> int:
    """Runs per task: about 2 s of kernel work (Dask's ~1 ms per task is then negligible), and at
    most 1/8 of the study, so that the chunks spread over the workers; between 1 and 10000."""
    sc = st.scenario(0)
    per_run = float(sc.duration) / float(sc.period) * KERNEL_STEP_COST
    return int(min(10_000, max(1, min(round(2.0 / per_run), math.ceil(st.total / 8)))))


def run_study(
    st: StudySpec,
    out,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    chunk_size: int | None = None,
) -> StudyResult:
    """Run the missing chunks of the study into the store ``out``. scheduler: the address of an
    existing Dask scheduler (tcp://HOST:PORT), else a local cluster of ``workers`` processes (one
    per core by default), or the calling process for a study too small to be worth one."""
    t0 = time.perf_counter()
    chunk_size = chunk_size or chunk_size_for(st)
    with StudyStore(out, st, chunk_size) as store:
        chunks = store.chunks()
        todo = store.missing()
        n_new = sum(len(chunks[c]) for c in todo)
        done0 = st.total - n_new
        engine, sched, nw = (
            "toolkit.batch (numba kernels on the planar closed form; Pinocchio ABA otherwise)",
            "none",
            1,
        )
        interrupted = False
        finished = done0
        try:
            est = work_estimate(st) * n_new / max(st.total, 1)
            if todo and scheduler is None and est < IN_PROCESS_BELOW and not workers:
                sched = f"in-process (about {est:.2g} s of work: too small for a cluster)"
                if progress:
                    progress(finished, st.total)
                for c in todo:
                    store.write_chunk(c, run_chunk(st.text, chunks[c], threads=None))
                    finished += len(chunks[c])
                    if progress:
                        progress(finished, st.total)
            elif todo:
                from distributed import Client, LocalCluster, as_completed

                if scheduler is not None:
                    client = Client(scheduler, timeout="10s")
                    cluster = None
                    sched = scheduler
                else:
                    nw = workers or os.cpu_count() or 1
                    cluster = LocalCluster(
                        n_workers=nw,
                        threads_per_worker=1,
                        processes=True,
                        host="127.0.0.1",
                        dashboard_address=None,
                        scheduler_port=0,
                        silence_logs=logging.ERROR,  # the workers' warnings on Ctrl-C are not the user's line
                        env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
                    )
                    client = Client(cluster)
                    sched = f"local Dask cluster {cluster.scheduler_address} ({nw} worker processes, 1 thread each)"
                try:
                    nw = len(client.scheduler_info()["workers"]) or nw
                    if progress:  # the first report once the cluster answers (no bar before an error)
                        progress(finished, st.total)
                    futs = {
                        client.submit(
                            run_chunk, st.text, chunks[c], key=f"{st.name}-chunk-{c}", pure=False, retries=3
                        ): c
                        for c in todo
                    }
                    for fut in as_completed(futs):
                        c = futs[fut]
                        store.write_chunk(c, fut.result())
                        finished += len(chunks[c])
                        if progress:
                            progress(finished, st.total)
                finally:
                    client.close()
                    if cluster is not None:
                        cluster.close()
        except KeyboardInterrupt:
            interrupted = True
        _, _, table = read_store(out)
        failed = int(np.sum(~np.asarray(table.column("completed"))) if table.num_rows else 0)
        sim = float(np.sum(table.column("sim_seconds"))) if table.num_rows else 0.0
    return StudyResult(
        out=str(out),
        runs_total=st.total,
        runs_new=finished - done0,
        runs_done=table.num_rows,
        runs_failed=failed,
        sim_seconds=sim,
        wall_time=time.perf_counter() - t0,
        engine=engine,
        scheduler=sched,
        workers=nw,
        interrupted=interrupted,
    )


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
