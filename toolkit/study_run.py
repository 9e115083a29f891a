"""Running a study: its missing chunks, in the calling process (the default: the batch engine runs
a chunk's runs on numba threads without the GIL, so every core works with no cluster to start) or
on Dask (an existing scheduler, or a local cluster of worker processes when asked for), into its
store (:mod:`toolkit.store`).

Every task's Dask key carries the study's identity and a token of this invocation
(``NAME-IDENTITY16-TOKEN-chunk-C``), so two studies on one scheduler, even of one name, never share
a key. An address given with ``--scheduler`` is parsed first (:func:`parse_scheduler`) and
probed (:func:`probe_scheduler`: a refused connection fails at once, else a Dask ``identity``
handshake must answer as a scheduler within 10 s) before the store is touched.
"""

from __future__ import annotations

import dataclasses
import ipaddress
import logging
import math
import os
import re
import secrets
import time
from collections.abc import Callable

from .errors import InputError, ToolkitError
from .identity import study_identity
from .store import StudyStore

__all__ = ["run_study", "StudyResult", "parse_scheduler", "probe_scheduler", "chunk_size_for"]

CONNECT_TIMEOUT = 10.0  # s: a scheduler that does not answer its handshake in this time is refused
# s per step and run of the compiled kernels on one core (BSMC, measured by analyses/bench_study.py): it
# sets the chunk size only (part of a store's identity, so a constant, never a measurement of this machine)
KERNEL_STEP_COST = 5e-7
_HOST_RE = re.compile(r"^[A-Za-z0-9]([A-Za-z0-9.-]{0,252})$")


def parse_scheduler(address: str) -> str:
    """The scheduler address ``tcp://HOST:PORT`` or ``tls://HOST:PORT`` (HOST a name, an IPv4
    address or a bracketed IPv6 one; PORT 1-65535), or InputError (one line)."""
    what = f"--scheduler must be an address like tcp://HOST:PORT or tls://HOST:PORT, got {address!r}"
    if not isinstance(address, str) or any(ord(ch) < 33 or ord(ch) == 127 for ch in address) or len(address) > 300:
        raise InputError(what + " (spaces or control characters)" if isinstance(address, str) else what)
    scheme, sep, rest = address.partition("://")
    if not sep or scheme not in ("tcp", "tls"):
        raise InputError(what + (" (inproc:// is only inside one process)" if scheme == "inproc" else ""))
    m = re.fullmatch(r"(\[[^\]]*\]|[^:\[\]]*):([0-9]{1,5})", rest)
    if not m:
        raise InputError(what + " (HOST:PORT with a port)")
    host, port = m.group(1), int(m.group(2))
    if not 1 <= port <= 65535:
        raise InputError(what + f" (port {port} is outside 1-65535)")
    if host.startswith("["):
        try:
            ipaddress.IPv6Address(host[1:-1])
        except ValueError:
            raise InputError(what + f" ({host} is not an IPv6 address)") from None
    elif not _HOST_RE.match(host):
        raise InputError(what + f" ({host!r} is not a host name)")
    return f"{scheme}://{host}:{port}"


def probe_scheduler(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Refuse (ToolkitError, one line) an address where no Dask scheduler answers: at once when
    nothing listens (the connection refused) or the host does not resolve, else within ``timeout``
    [s] (a server of another protocol, a silent listener), and TLS without the client's settings.
    Ctrl-C and SIGTERM pass through (KeyboardInterrupt)."""
    import asyncio

    from distributed.comm import CommClosedError, connect
    from distributed.security import Security

    args = Security().get_connection_args("client")
    if address.startswith("tls://") and args.get("ssl_context") is None:
        raise ToolkitError(
            f"--scheduler {address}: tls:// needs the client's certificate in Dask's settings "
            "(DASK_DISTRIBUTED__COMM__TLS__CA_FILE, ...__CLIENT__CERT, ...__CLIENT__KEY; see the README)"
        )
    _tcp_reachable(address, timeout)

    async def ask():
        comm = await connect(address, timeout=timeout, deserialize=False, **args)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    async def bounded():
        return await asyncio.wait_for(ask(), timeout)

    try:
        reply = asyncio.run(bounded())
    except (TimeoutError, asyncio.TimeoutError):
        raise ToolkitError(f"no Dask scheduler answered at {address} within {timeout:g} s") from None
    except KeyboardInterrupt:
        raise
    except (OSError, CommClosedError) as exc:
        why = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise ToolkitError(f"cannot reach a Dask scheduler at {address}: {why}") from None
    except Exception as exc:  # noqa: BLE001 (whatever the other end sends, the user gets one line)
        why = " ".join(str(exc).split())[:160] or type(exc).__name__
        raise ToolkitError(f"{address} answered, but not in Dask's protocol ({type(exc).__name__}: {why})") from None
    if not (isinstance(reply, dict) and reply.get("type") == "Scheduler"):
        raise ToolkitError(f"{address} answered, but not as a Dask scheduler")


def _tcp_reachable(address: str, timeout: float) -> None:
    """Refuse at once an address whose host cannot be resolved or where every resolved address
    refuses the TCP connection (nothing listens on the port): Dask's connect retries those until
    its timeout. A listener that accepts, or a host that never answers (dropped packets, within
    ``timeout``), is left to the Dask handshake."""
    import socket

    host, _, port = address.partition("://")[2].rpartition(":")
    host = host.strip("[]")
    try:
        infos = socket.getaddrinfo(host, int(port), type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise ToolkitError(
            f"cannot reach a Dask scheduler at {address}: cannot resolve {host} ({exc.strerror})"
        ) from None
    deadline = time.monotonic() + timeout
    refused = 0
    for family, kind, proto, _, sockaddr in infos:
        with socket.socket(family, kind, proto) as s:
            s.settimeout(max(0.01, deadline - time.monotonic()))
            try:
                s.connect(sockaddr)
                return  # something listens: the handshake says whether it is a scheduler
            except ConnectionRefusedError:
                refused += 1
            except OSError:
                return  # unreachable or silent: the handshake's timeout decides (one line)
    if refused == len(infos):
        raise ToolkitError(f"cannot reach a Dask scheduler at {address}: connection refused (nothing listens there)")


@dataclasses.dataclass
class StudyResult:
    """What ``scorbot study run --json`` prints: counts [runs], times [s]. runs_failed: runs that
    could not be made (an error, with its reason in the store's ``error`` column); runs_left_funnel:
    runs that left the funnel (|xi| >= 1 or stopped early)."""

    out: str
    runs_total: int
    runs_new: int
    runs_done: int
    runs_failed: int
    runs_left_funnel: int
    sim_seconds: float
    wall_time: float
    engine: str
    scheduler: str
    workers: int
    interrupted: bool = False

    def as_dict(self) -> dict:
        return dataclasses.asdict(self) | {"units": {"sim_seconds": "s (simulated run-seconds)", "wall_time": "s"}}


def chunk_size_for(st) -> int:
    """Runs per task: about 2 s of kernel work (Dask's ~1 ms per task is then negligible), and at
    most 1/8 of the study, so that the chunks spread over the workers; between 1 and 10000."""
    sc = st.scenario(0, draws=False)
    per_run = float(sc.duration) / float(sc.period) * KERNEL_STEP_COST
    return int(min(10_000, max(1, min(round(2.0 / per_run), math.ceil(st.total / 8)))))


def _quiet_dask() -> None:
    """Dask's own warnings (a worker lost, "Couldn't gather keys" while a task is retried) are not
    the user's line: every named distributed logger to ERROR (distributed.client has its own level)."""
    for name in list(logging.root.manager.loggerDict):
        if name == "distributed" or name.startswith("distributed."):
            logging.getLogger(name).setLevel(logging.ERROR)
    for name in ("distributed.client", "distributed.scheduler"):  # "Couldn't gather keys" (a lost worker, retried)
        logging.getLogger(name).setLevel(logging.CRITICAL)


def run_study(
    st,
    out,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    chunk_size: int | None = None,
) -> StudyResult:
    """Run the missing chunks of the study into the store ``out``. scheduler: the address of an
    existing Dask scheduler (tcp://HOST:PORT); workers: a local Dask cluster of that many worker
    processes; neither: the calling process, one chunk after another, each on numba's threads
    (``NUMBA_NUM_THREADS``, one per core by default). A KeyboardInterrupt (Ctrl-C, SIGTERM through
    the CLI) while connecting passes through; once chunks run, it ends the study with
    ``interrupted`` (every finished chunk kept and counted; the chunk that was running is dropped,
    and run again by a resume)."""
    t0 = time.perf_counter()
    if scheduler is not None and workers is not None:
        raise InputError("--workers is for the local cluster; with --scheduler the scheduler's workers run the study")
    chunk_size = chunk_size or chunk_size_for(st)
    ident = study_identity(st, chunk_size)
    if scheduler is not None:
        scheduler = parse_scheduler(scheduler)
        probe_scheduler(scheduler)
    with StudyStore(out, st, chunk_size, ident) as store:
        chunks = store.chunks()
        todo = store.missing()
        done0 = store.totals.done
        engine = "toolkit.batch (numba kernels on the planar 2R closed form or the compiled serial chain)"
        # started: chunks are running (a signal during a chunk's save is held until it is saved and
        # counted: StudyStore.write_chunk)
        state = {"sched": "none", "workers": 1, "started": False}
        interrupted = False
        try:
            if todo and scheduler is None and workers is None:
                _run_in_process(st, store, todo, chunks, ident, progress, state)
            elif todo:
                _run_on_dask(st, store, todo, ident, scheduler, workers, progress, state)
        except KeyboardInterrupt:
            if not state["started"]:  # still connecting or starting the cluster: nothing ran
                raise
            interrupted = True
        tot = store.totals
    return StudyResult(
        out=str(out), runs_total=st.total, runs_new=tot.done - done0, runs_done=tot.done, runs_failed=tot.failed,
        runs_left_funnel=tot.left_funnel, sim_seconds=tot.sim_seconds, wall_time=time.perf_counter() - t0,
        engine=engine, scheduler=state["sched"], workers=state["workers"], interrupted=interrupted,
    )  # fmt: skip


def _save(store, c, rows, progress) -> None:
    store.write_chunk(c, rows)
    if progress:
        progress(store.totals.done, store.spec.total)


def _run_in_process(st, store, todo, chunks, ident, progress, state) -> None:
    """The chunks one after another in this process, each on numba's threads. A chunk runs in a
    helper thread while this one waits, so that Ctrl-C and SIGTERM reach the study at once (the
    dropped chunk's threads finish before the process exits: at most one chunk, about 1 s)."""
    from concurrent.futures import ThreadPoolExecutor

    from .batch import get_threads
    from .study_chunk import run_chunk

    state.update(sched=f"in-process ({get_threads()} numba threads)", workers=1, started=True)
    if progress:
        progress(store.totals.done, st.total)
    pool = ThreadPoolExecutor(1, thread_name_prefix="scorbot-study")
    try:
        for c in todo:
            fut = pool.submit(run_chunk, st.text, list(chunks[c]), threads=None, files=ident["files"], spec=st)
            _save(store, c, fut.result(), progress)
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _run_on_dask(st, store, todo, ident, scheduler, workers, progress, state) -> None:
    from distributed import Client, LocalCluster, as_completed

    from .study_chunk import run_chunk

    _quiet_dask()
    chunks = store.chunks()
    if scheduler is not None:
        client, cluster, nw = Client(scheduler, timeout=f"{CONNECT_TIMEOUT:g}s"), None, 1
        sched = scheduler
    else:
        nw = workers or os.cpu_count() or 1
        cluster = LocalCluster(
            n_workers=nw, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
            scheduler_port=0, silence_logs=logging.ERROR, env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
            # its HTTP server (health routes, no dashboard) on a free port of 127.0.0.1: never 8787 taken
            # by another cluster, which Dask reports with a warning on stderr
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
        )  # fmt: skip
        client = Client(cluster)
        sched = f"local Dask cluster {cluster.scheduler_address} ({nw} worker processes, 1 thread each)"
    _quiet_dask()
    try:
        nw = len(client.scheduler_info()["workers"]) or nw
        state.update(sched=sched, workers=nw, started=True)
        if progress:  # the first report once the cluster answers (no bar before an error)
            progress(store.totals.done, st.total)
        prefix = f"{st.name[:40]}-{ident['id'][:16]}-{secrets.token_hex(4)}"
        futs = {
            client.submit(run_chunk, st.text, list(chunks[c]), files=ident["files"], first=i % 2,
                          key=f"{prefix}-chunk-{c}", pure=False, retries=3): c
            for i, c in enumerate(todo)
        }  # fmt: skip
        for fut in as_completed(futs):
            c = futs[fut]
            _save(store, c, fut.result(), progress)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
