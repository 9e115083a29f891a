"""Atomic file output: a file is either the old one or the complete new one.

How a save works (:func:`atomic_write`), and why:

- **What may be replaced.** The target is checked with ``lstat``: only a new path or an existing
  *regular* file is written. A FIFO, a device node, a socket, a folder or a symbolic link (even one
  pointing at a regular file) is refused with :class:`OutputError`, never replaced or followed.
- **Modes.** A new file gets ``0666 & ~umask`` (the umask is followed, as ``open()`` does); an
  existing file keeps its permission bits.
- **Where the data goes first.** Into a hidden file of the target's folder,
  ``.<name>.<pid>.<random>.scorbot-tmp``, which is fsync'ed and renamed over the target (the
  folder is then fsync'ed). A failed save deletes it. A process killed outright (SIGKILL, power
  loss) cannot: every later save into the same folder deletes the hidden files whose process is
  gone (the pid is in the name), so none accumulates. (Unnamed ``O_TMPFILE`` files + ``linkat``
  would avoid even that, but linking them through ``/proc/self/fd`` fails with EXDEV on the
  sandboxed kernels this project runs on, so the portable scheme is used everywhere.)
- **Signals.** SIGINT and SIGTERM arriving during a save (in the main thread) are held until the
  file is in place, then delivered: a second Ctrl-C cannot destroy a record being saved.
- **Errors.** Any OS error (read-only or full file system, missing permission, a path through a
  file, a name that is too long, ...) becomes one :class:`OutputError` naming the path and the
  reason; the old file, if any, is untouched and no temporary file is left.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import re
import secrets
import signal
import stat
import threading
from collections.abc import Callable
from pathlib import Path

from .errors import ToolkitError

__all__ = ["OutputError", "atomic_write", "check_writable", "write_text", "write_json", "write_csv", "TEMP_SUFFIX"]

TEMP_SUFFIX = ".scorbot-tmp"
_DEFERRED_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class OutputError(ToolkitError, OSError):
    """An output file cannot be written (what is at the path, or the operating system refuses).
    Also an :class:`OSError`, so that code catching OS errors around a save keeps working."""


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _show(path, limit: int = 160) -> str:
    """``path`` for a one-line message (a path longer than ``limit`` characters is elided)."""
    s = str(path)
    return s if len(s) <= limit else f"{s[: limit // 2]}...{s[-limit // 2 :]} ({len(s)} characters)"


@contextlib.contextmanager
def _signals_deferred():
    """Hold SIGINT/SIGTERM until the block ends, then deliver them (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    old = {}
    try:
        for sig in _DEFERRED_SIGNALS:
            old[sig] = signal.signal(sig, lambda s, _f: pending.append(s))
    except (ValueError, OSError):  # pragma: no cover - not the main interpreter
        for sig, h in old.items():
            signal.signal(sig, h)
        yield
        return
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
        first = None
        for sig in dict.fromkeys(pending):  # each to its restored handler (KeyboardInterrupt for SIGINT)
            try:
                signal.raise_signal(sig)
            except BaseException as exc:  # re-raised below, once every handler ran
                first = first or exc
        if first is not None:
            raise first


def _clean_stale(folder: Path) -> None:
    """Delete the hidden temporaries left in ``folder`` by saves whose process no longer exists."""
    pattern = re.compile(rf"^\..+\.(\d+)\.[0-9a-f]{{8}}{re.escape(TEMP_SUFFIX)}$")
    try:
        entries = os.listdir(folder)
    except OSError:
        return
    for entry in entries:
        m = pattern.match(entry)
        if not m:
            continue
        pid = int(m.group(1))
        if pid == os.getpid():
            continue
        try:
            os.kill(pid, 0)
            continue  # that process is alive: its file may be in use
        except ProcessLookupError:
            pass  # gone: the file is an orphan
        except OSError:
            continue  # alive, owned by someone else
        with contextlib.suppress(OSError):
            os.unlink(folder / entry)


def _temp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}{TEMP_SUFFIX}")


def _check_target(path: Path) -> os.stat_result | None:
    """The target's lstat if it is an existing regular file, None if new; OutputError otherwise."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise OutputError(f"cannot write {_show(path)}: {_reason(exc)}") from None
    if stat.S_ISREG(st.st_mode):
        return st
    kind = (
        "a symbolic link"
        if stat.S_ISLNK(st.st_mode)
        else "a folder"
        if stat.S_ISDIR(st.st_mode)
        else "a FIFO"
        if stat.S_ISFIFO(st.st_mode)
        else "a device"
        if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
        else "a socket"
        if stat.S_ISSOCK(st.st_mode)
        else "not a regular file"
    )
    raise OutputError(f"cannot write {_show(path)}: it is {kind}; only a regular file or a new path is replaced")


def _open_temp(path: Path, mode: int) -> tuple[int, Path]:
    """(fd, hidden temporary path) in the target's folder, created exclusively with ``mode``
    (the umask applies)."""
    tmp = _temp_name(path)
    return os.open(tmp, os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), mode), tmp


def check_writable(path: str | os.PathLike) -> Path:
    """Refuse (:class:`OutputError`, one line) an output path that :func:`atomic_write` would
    refuse or could not create, before any work is done: what is at the path (only a regular file
    or nothing), the name's length (with the hidden temporary's decoration), and whether the nearest
    existing folder above it is a writable folder. Creates nothing. A later save can still fail (a
    full disk): it reports that itself."""
    path = Path(path)
    _check_target(path)
    folder = path.parent
    try:
        while not folder.exists() and folder != folder.parent:
            folder = folder.parent
        if not folder.is_dir():
            raise OutputError(f"cannot write {_show(path)}: {_show(folder)} is not a folder")
        too_long = len(os.fsencode(path.name)) + 32 > os.pathconf(folder, "PC_NAME_MAX")
    except OSError as exc:
        raise OutputError(f"cannot write {_show(path)}: {_reason(exc)}") from None
    if too_long:
        raise OutputError(f"cannot write {_show(path)}: File name too long")
    if not os.access(folder, os.W_OK | os.X_OK):
        try:
            read_only = bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
        except OSError:
            read_only = False
        reason = "Read-only file system" if read_only else "Permission denied"
        if folder != path.parent:
            raise OutputError(f"cannot write {_show(path)}: cannot create its folder {_show(path.parent)}: {reason}")
        raise OutputError(f"cannot write {_show(path)}: {reason} (folder {_show(folder)})")
    return path


def atomic_write(path: str | os.PathLike, writer: Callable[[str], None]) -> Path:
    """Call ``writer(tmp)`` to fill a temporary file in ``path``'s folder, then put it at ``path``.

    ``tmp`` is a path that the writer opens and overwrites (``open(tmp, "wb")``, ``savefig(tmp,
    format=...)``; its suffix is not the target's). The rename is atomic on POSIX: ``path`` is either the
    old file or the complete new one. See the module docstring for modes, signals and cleanup.
    Raises :class:`OutputError` (one line: path and reason) on any OS error.
    """
    path = Path(path)
    with _signals_deferred():
        st = _check_target(path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot write {_show(path)}: cannot create its folder: {_reason(exc)}") from None
        _clean_stale(path.parent)
        tmp: Path | None = None
        fd = -1
        try:
            fd, tmp = _open_temp(path, 0o666)
            if st is not None:
                os.fchmod(fd, stat.S_IMODE(st.st_mode))  # keep the existing file's mode
            writer(str(tmp))
            os.fsync(fd)
            os.replace(tmp, path)
            tmp = None
            with contextlib.suppress(OSError):
                dfd = os.open(path.parent, os.O_RDONLY)
                try:
                    os.fsync(dfd)
                finally:
                    os.close(dfd)
        except OSError as exc:
            raise OutputError(f"cannot write {_show(path)}: {_reason(exc)}") from None
        finally:
            if fd >= 0:
                os.close(fd)
            if tmp is not None:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)
    return path


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    data = text.encode("utf-8")

    def writer(tmp):
        with open(tmp, "wb") as f:
            f.write(data)

    return atomic_write(path, writer)


def write_json(path: str | os.PathLike, obj) -> Path:
    """Write ``obj`` as indented JSON to ``path`` atomically."""
    return write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def write_csv(path: str | os.PathLike, header: list[str], rows: list[list]) -> Path:
    """Write a CSV table (header + rows; floats with 17 significant digits; fields quoted where
    needed) atomically."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([f"{x:.17g}" if isinstance(x, float) else x for x in row])
    return write_text(path, buf.getvalue())
