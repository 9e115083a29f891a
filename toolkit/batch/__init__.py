"""The batch engine: compiled (numba) kernels that advance many runs of one 2-DoF
planar robot at once, with numbers equal to the toolkit's single-run path
(``simulate(Plant(robot, LuGre), law)``, to 1e-12 rad in the tests).

    from toolkit.batch import batch_structure, simulate_batch
    st = batch_structure()                                  # the bundled Scorbot, closed form checked
    res = simulate_batch(st, {"m2": np.linspace(2, 5, 1000), "varsigma": 10.0}, "bsmc", "printed")
    res.metrics["max_abs_xi"]                               # (1000, 2)

Parameters: :mod:`toolkit.batch.params` (names, shapes, units). Threads: numba's threading layer,
``NUMBA_NUM_THREADS`` respected; :func:`set_threads` (``set_threads(1)`` in a Dask worker process,
or ``simulate_batch(..., threads=1)``, which runs without the threading layer). Compiled code is
cached on disk (``cache=True``); where the package folder is read-only and ``NUMBA_CACHE_DIR`` is
unset, the cache goes to ``$XDG_CACHE_HOME/scorbot-toolkit/numba`` (default ``~/.cache/...``).
"""

from __future__ import annotations

import os
from pathlib import Path


def _cache_dir() -> None:
    """Set NUMBA_CACHE_DIR when the package folder is not writable (before numba is imported)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    here = Path(__file__).resolve().parent
    if os.access(here, os.W_OK):
        return
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    target = base / "scorbot-toolkit" / "numba"
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError:
        import tempfile

        target = Path(tempfile.gettempdir()) / f"scorbot-toolkit-numba-{os.getuid()}"
        target.mkdir(parents=True, exist_ok=True)
    os.environ["NUMBA_CACHE_DIR"] = str(target)
    import sys

    if "numba" in sys.modules:  # already imported: its config was read; set it there too
        sys.modules["numba"].config.CACHE_DIR = str(target)


_cache_dir()

from .engine import (  # noqa: E402
    CHECK_RTOL,
    STOP_REASONS,
    BatchResult,
    BatchStructure,
    BatchTraces,
    batch_structure,
    check_closed_form,
    get_threads,
    law_of,
    resolve_params,
    set_threads,
    simulate_batch,
)
from .params import PARAMS  # noqa: E402

__all__ = [
    "BatchResult",
    "BatchStructure",
    "BatchTraces",
    "CHECK_RTOL",
    "PARAMS",
    "STOP_REASONS",
    "law_of",
    "batch_structure",
    "check_closed_form",
    "get_threads",
    "resolve_params",
    "set_threads",
    "simulate_batch",
]
