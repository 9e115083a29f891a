"""The run loop of one (law, plant) pair, compiled on first use and cached under the hash of every
source it compiles.

numba's cache (``cache=True``) is keyed by the stamp of the file that defines the compiled
function, not by the files of the functions it calls. The run loop (toolkit/batch/_loop.py) calls
the law's step (its own file), the adaptive part (toolkit/controllers/_adaptive.py), the physics
(toolkit/physics.py) and a plant (toolkit/batch/_plant_cf.py or _plant_pin.py). So the loop
is copied for each pair into a module ``loop_<law>_<plant><n>_<hash>.py`` whose hash covers all of
those sources: an edit of any of them is a new module, compiled afresh, never an old cache entry.
The plant's step (toolkit/batch/_step.py: LuGre, RK4, refinement on the plant's solve) is copied
the same way once per plant and joint count, ``step_<plant><n>_<hash>.py``, and cached on its own:
every law's loop links that one compile (a second law's first compile takes about half the time
of the first's).
The modules live in one folder (:func:`kernel_dir`), shared by every process of the machine
(Dask workers load what the client compiled). Only the pair a run needs is compiled. Two processes
that start the same uncached loop at once (a study's first two tasks on two Dask workers) split
the loop's callees between them (:func:`compile_first`): each compiles one half into numba's cache
first and loads the other's when the loop reaches it.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import signal
import sys
import threading
from contextlib import contextmanager
from pathlib import Path

__all__ = ["loop_module", "kernel_dir", "catching_signals", "compile_first", "PLANTS"]

_HERE = Path(__file__).resolve().parent
_PKG = _HERE.parent
PLANTS = {"cf": "_plant_cf", "chain": "_plant_chain", "pin": "_plant_pin"}
_LAW_LINE = "from ..controllers.base import _zero_step as law_step  # <law>"
_INIT_LINE = "from ..controllers.base import no_state as law_init  # <init>"
_FINAL_LINE = "from ..controllers.base import no_final as law_final  # <final>"
_PLANT_LINE = "from . import _plant_cf as plant  # <plant>"
_N_LINE = "NJ = 2  # <n> joints of the run loop (the generated module's own count; the template's: 2)"
_STEP_LINE = "from . import _step as step  # <step>"
_STEP_N_LINE = "NJ = 2  # <n> joints of the plant step (the generated module's own count; the template's: 2)"
_STEP_SHARED = (_HERE / "_step.py", _PKG / "physics.py")
_SHARED = (
    _HERE / "_loop.py",
    _HERE / "_step.py",
    _HERE / "_views.py",
    _PKG / "physics.py",
    _PKG / "metric_defs.py",
    _PKG / "controllers" / "_adaptive.py",
    _PKG / "controllers" / "base.py",
)
_LOADED: dict[tuple, object] = {}
_LOCK = threading.Lock()
_STAMP = 946684800  # the generated modules' mtime [s since the epoch: 2000-01-01]
_FIRST: list[int | None] = [None]  # the half of a loop's callees this process compiles first (compile_first)


def kernel_dir() -> Path:
    """The folder of the generated loop modules: ``$SCORBOT_KERNEL_DIR``, else ``_generated``
    beside this file if writable, else ``$XDG_CACHE_HOME/scorbot-toolkit/kernels``."""
    env = os.environ.get("SCORBOT_KERNEL_DIR")
    if env:
        return Path(env)
    local = _HERE / "_generated"
    try:
        local.mkdir(exist_ok=True)
        if os.access(local, os.W_OK):
            return local
    except OSError:
        pass
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "scorbot-toolkit" / "kernels"


def _source_hash(law_file: Path | None, plant: str) -> str:
    """The hash of every source a loop (or, law_file None, a plant step) compiles, and numba's version."""
    h = hashlib.sha256()
    files = (*_SHARED, law_file) if law_file is not None else _STEP_SHARED
    for f in (*files, _HERE / f"{PLANTS[plant]}.py"):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    import numba

    h.update(numba.__version__.encode())
    return h.hexdigest()[:16]


def _text(law, plant: str, n: int) -> str:
    fn = law.step.py_func
    src = (_HERE / "_loop.py").read_text()
    if any(line not in src for line in (_LAW_LINE, _INIT_LINE, _FINAL_LINE, _PLANT_LINE, _N_LINE, _STEP_LINE)):
        raise RuntimeError("toolkit/batch/_loop.py lost its marked import lines")
    src = src.replace(_LAW_LINE, f"from {fn.__module__} import {fn.__name__} as law_step  # <law>")
    ini = law.init.py_func if law.init is not None else None
    init = f"from {ini.__module__} import {ini.__name__}" if ini else "from toolkit.controllers.base import no_state"
    src = src.replace(_INIT_LINE, f"{init} as law_init  # <init>")
    fin = law.final.py_func if law.final is not None else None
    final = f"from {fin.__module__} import {fin.__name__}" if fin else "from toolkit.controllers.base import no_final"
    src = src.replace(_FINAL_LINE, f"{final} as law_final  # <final>")
    src = src.replace(_PLANT_LINE, f"from toolkit.batch import {PLANTS[plant]} as plant  # <plant>")
    src = src.replace(_N_LINE, f"NJ = {int(n)}  # <n> joints of the run loop")
    step = _step_module(plant, n).__name__
    src = src.replace(_STEP_LINE, f"import sys\n\nstep = sys.modules[{step!r}]  # <step>: loaded by compile.py first")
    src = src.replace("from ..metric_defs import", "from toolkit.metric_defs import")
    src = src.replace("from ..physics import", "from toolkit.physics import")
    src = src.replace("from ._views import", "from toolkit.batch._views import")
    head = f"# generated by toolkit/batch/compile.py from _loop.py for {law.name} on {plant}, {n} joints; do not edit\n"
    return head + src


def _step_text(plant: str, n: int) -> str:
    src = (_HERE / "_step.py").read_text()
    if any(line not in src for line in (_PLANT_LINE, _STEP_N_LINE)):
        raise RuntimeError("toolkit/batch/_step.py lost its marked import lines")
    src = src.replace(_PLANT_LINE, f"from toolkit.batch import {PLANTS[plant]} as plant  # <plant>")
    src = src.replace(_STEP_N_LINE, f"NJ = {int(n)}  # <n> joints of the plant step")
    src = src.replace("from ..physics import", "from toolkit.physics import")
    head = f"# generated by toolkit/batch/compile.py from _step.py for {plant}, {n} joints; do not edit\n"
    return head + src


def _step_module(plant: str, n: int):
    """The plant step of ``plant`` for ``n`` joints (toolkit/batch/_step.py), generated and imported
    on first use; every law's loop on that plant links the one cached compile. Called under _LOCK."""
    key = ("step", plant, int(n))
    if key not in _LOADED:
        name = f"step_{plant}{int(n)}_{_source_hash(None, plant)}"
        _LOADED[key] = _import_generated(name, _step_text(plant, n), f"step_{plant}{int(n)}_")
    return _LOADED[key]


def _import_generated(name: str, text: str, prefix: str):
    """Write ``text`` as the module ``name`` in :func:`kernel_dir` (atomically, if it differs),
    remove the older generations of ``prefix``, and import it as ``toolkit_kernels.<name>``."""
    folder = kernel_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.py"
    if not path.exists() or path.read_text() != text:
        tmp = folder / f".{name}.{os.getpid()}.tmp"
        tmp.write_text(text)
        # numba keys a cache entry by its source's (mtime, size): one fixed mtime for a name whose
        # text is fixed by its hash, so that processes writing it at once (Dask workers) agree on
        # the stamp and load each other's compiles instead of discarding them as stale (where the
        # file system refuses the time, each process keeps its own compile, as before)
        try:
            os.utime(tmp, (_STAMP, _STAMP))
        except OSError:
            pass
        os.replace(tmp, path)
        _prune(folder, prefix, name)
    spec = importlib.util.spec_from_file_location(f"toolkit_kernels.{name}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def loop_module(law, plant: str = "cf", n: int = 2):
    """The compiled run loop of ``law`` (a :class:`toolkit.controllers.base.Law`; None: the
    template's placeholder law, for the plant alone) on ``plant`` ("cf": the planar 2R closed form;
    "chain": the compiled serial chain; "pin": Pinocchio's ABA) for ``n`` joints, generated and
    imported on first use. Says so on stderr when its cache is empty (the first use compiles it:
    seconds) and stderr is a terminal (or SCORBOT_COMPILE_NOTICE=1)."""
    what = "the plant" if law is None else f"the kernels of {law.name}"
    if law is None:
        from ..controllers.base import LAW as law
    if law.step is None:
        from ..errors import InputError

        raise InputError(f"law {law.name!r} declares no compiled step")
    law_file = Path(inspect.getfile(law.step.py_func)).resolve()
    key = (law.name, plant, int(n), law_file)
    with _LOCK:
        if key in _LOADED:
            return _LOADED[key]
        digest = _source_hash(law_file, plant)
        name = f"loop_{law.name}_{plant}{int(n)}_{digest}"
        mod = _import_generated(name, _text(law, plant, n), f"loop_{law.name}_{plant}{int(n)}_")
        if not _is_cached(mod.run_rows):
            if _tell():
                where = {"cf": "the closed form", "chain": "the serial-chain plant"}.get(plant, "Pinocchio's ABA")
                print(f"compiling {what} on {where} (first use)...", file=sys.stderr, flush=True)
            if _FIRST[0] is not None:
                for fn, sig in _halves(plant, n)[_FIRST[0] % 2]:
                    fn.compile(sig)
        _LOADED[key] = mod
        return mod


def compile_first(half: int | None) -> None:
    """Which half of an uncached run loop's callees this process compiles first (0 or 1; None: the
    loop compiles them as it meets them). Two processes that start the same uncached loop at once
    (the first tasks of a study on two Dask workers) then each compile one half into numba's cache
    and load the other's when the loop reaches it, instead of both compiling everything (about 2 s
    less each, BSMC on the closed form). Correct whatever the timing: a half not yet in the cache is
    compiled where it is needed, as without this."""
    _FIRST[0] = None if half is None else int(half)


def _halves(plant: str, n: int):
    """The run loop's callees that compile on their own, as two lists of (dispatcher, argument
    types the loop calls it with, toolkit/batch/_loop.py) of about equal compile time (1.8 s each,
    fresh, BSMC on the closed form): the plant's step; its scratch, the metrics, the reference and
    funnel, the plant's inverse model. Called under _LOCK."""
    import importlib

    from numba import types as t

    from .. import metric_defs as m
    from .. import physics

    a1, a2, i8, f8, b1 = t.float64[::1], t.float64[:, ::1], t.int64, t.float64, t.boolean
    step = _step_module(plant, n)
    pl = importlib.import_module(f"toolkit.batch.{PLANTS[plant]}")
    return (
        [(step.plant_step, (a1, b1, f8, i8, i8, f8, f8))],
        [
            (step.plant_scratch, (a1, a2)), (m.acc_new, (i8, i8)), (m.acc_sample, (a1, i8, i8, f8, f8, f8, a1, a1)),
            (m.acc_step, (a1, i8, i8, i8, b1, a1, f8)), (m.acc_finish, (a1, i8, i8, i8, a1)),
            (physics.funnel, (f8,) * 4), (physics.sine, (f8,) * 4),
            (pl.workspace, (a1,)), (pl.gravity, (a1,) * 4), (pl.inverse, (a1,) * 6),
        ],
    )  # fmt: skip


def _prune(folder: Path, prefix: str, keep: str) -> None:
    """Remove the older generations of a loop (other hashes of the same law and plant) and their
    cache files: a changed source leaves its old module behind otherwise."""
    for old in folder.glob(f"{prefix}*.py"):
        if old.stem != keep:
            for f in [old, *(folder / "__pycache__").glob(f"{old.stem}.*")]:
                try:
                    f.unlink()
                except OSError:
                    pass


def _tell() -> bool:
    """Whether to say that a loop compiles: to a terminal (stderr is one), or when
    ``SCORBOT_COMPILE_NOTICE=1`` asks for it (a script's stderr stays its own otherwise)."""
    if os.environ.get("SCORBOT_COMPILE_NOTICE") == "1":
        return True
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def _is_cached(dispatcher) -> bool:
    """Whether numba's cache index of ``dispatcher`` exists (its first call loads, not compiles)."""
    try:
        return os.path.exists(dispatcher._cache._cache_file._index_path)
    except AttributeError:  # another numba's internals: say nothing rather than guess
        return True


@contextmanager
def catching_signals():
    """While a compiled run loop runs, Ctrl-C and SIGTERM only set a flag that the loop polls
    (toolkit/batch/_loop.py, ``poll``), so that it stops at a step boundary and keeps what it
    computed; the previous handlers are restored after. Outside the main thread: a no-op."""
    from .. import physics as _loop

    if threading.current_thread() is not threading.main_thread():
        yield _loop.INTERRUPT
        return
    caught = []

    def handler(signum, frame):
        caught.append(signum)
        _loop.INTERRUPT[0] = 1

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    _loop.INTERRUPT[0] = 0
    try:
        yield caught
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        _loop.INTERRUPT[0] = 0
