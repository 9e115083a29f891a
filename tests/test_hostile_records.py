"""Hostile run records: each is refused by the real ``scorbot inspect`` and ``scorbot replay`` with
exit status 2 and exactly one line on stderr naming the problem, in bounded time and memory,
and nothing is written. References: the record format of toolkit/record.py and the JSON Schema
toolkit/schemas/run_record.schema.json.

The zip bomb (a 4e9-byte member of zeros in a ~4 MB file) and the huge meta are built by hand as
raw deflate streams (a full flush between identical chunks makes every chunk's compressed bytes
the same), so building them takes well under a second.
"""

from __future__ import annotations

import json
import os
import resource
import struct
import subprocess
import sys
import time
import zipfile
import zlib

import numpy as np
import pytest
from inprocess import scorbot_here

from toolkit.record import MAX_META_BYTES, MAX_META_DEPTH, MAX_RECORD_STEPS, RecordError, load_record

ARRAYS = ("t", "q", "dq", "z", "q_des", "dq_des", "ddq_des", "u", "tau_dist")
MEMORY_LIMIT = {"inspect": 768 << 20, "replay": 1536 << 20}  # bytes of address space (a valid run needs ~0.5/0.8 GB)
TIME_LIMIT = 60.0  # s, generous: inflating the 4e9-byte member alone takes > 10 s and 4 GB


def scorbot(*args, cwd=None, limit_memory=None):
    """``scorbot ARGS``: in this process (tests/inprocess.py), or in a process of its own under a
    memory limit."""
    if not limit_memory:
        t0 = time.perf_counter()
        res = scorbot_here(args, cwd=cwd)
        res.wall = time.perf_counter() - t0
        return res

    def pre():
        if limit_memory:
            resource.setrlimit(resource.RLIMIT_AS, (limit_memory, limit_memory))

    t0 = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-m", "toolkit.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
        preexec_fn=pre,
    )
    res.wall = time.perf_counter() - t0
    return res


def assert_refused(res, *needles):
    assert res.returncode == 2, f"exit {res.returncode}, stderr: {res.stderr}"
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, f"expected exactly one error line, got: {res.stderr}"
    assert "Traceback" not in res.stderr and "out of memory" not in lines[0], lines[0]
    for needle in needles:
        assert needle in lines[0], f"'{needle}' not in: {lines[0]}"


# -- building records ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """A real 1000-step record (scorbot simulate, PD, 1 s at 1 kHz): arrays and meta."""
    d = tmp_path_factory.mktemp("base")
    path = d / "base.npz"
    res = scorbot("simulate", "--controller", "pd", "--duration", "1", "--out", str(path))
    assert res.returncode == 0, res.stderr
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if k != "meta"}
        meta = json.loads(str(z["meta"]))
    assert meta["steps"] == 1000 and arrays["u"].shape == (1000, 2)
    return path, arrays, meta


def _npy_header(dtype, shape) -> bytes:
    import io

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": np.lib.format.dtype_to_descr(np.dtype(dtype)),
                                               "fortran_order": False, "shape": tuple(shape)})  # fmt: skip
    return buf.getvalue()


def _npy(a) -> bytes:
    import io

    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asanyarray(a), allow_pickle=False)
    return buf.getvalue()


class _Zeros:
    """A member body: ``head`` then ``n`` zero bytes (never held in memory)."""

    def __init__(self, head: bytes, n: int):
        self.head, self.n = head, n


def write_zip(path, members):
    """A zip (no zip64; every size < 2**32) of deflated members [(name, bytes | _Zeros)], written by hand
    so that duplicate names and bodies of billions of zeros are possible."""
    chunk = 1 << 24
    with open(path, "wb") as f:
        central = []
        for name, body in members:
            c = zlib.compressobj(9, zlib.DEFLATED, -15)
            if isinstance(body, _Zeros):
                n_full, rest = divmod(body.n, chunk)
                zero = bytes(chunk)
                parts = [c.compress(body.head) + c.flush(zlib.Z_FULL_FLUSH)]
                block = c.compress(zero) + c.flush(zlib.Z_FULL_FLUSH)  # no history after a full flush:
                parts += [block] * n_full  # every chunk compresses to these same bytes
                parts.append(c.compress(bytes(rest)) + c.flush())
                crc = zlib.crc32(body.head)
                for _ in range(n_full):
                    crc = zlib.crc32(zero, crc)
                crc = zlib.crc32(bytes(rest), crc)
                size = len(body.head) + body.n
            else:
                parts = [c.compress(body) + c.flush()]
                crc, size = zlib.crc32(body), len(body)
            data_len = sum(len(p) for p in parts)
            assert size < 2**32 and data_len < 2**32
            offset = f.tell()
            fn = name.encode()
            f.write(struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, 8, 0, 0, crc, data_len, size, len(fn), 0) + fn)
            for p in parts:
                f.write(p)
            central.append(
                struct.pack(
                    "<IHHHHHHIIIHHHHHII",
                    0x02014B50,
                    20,
                    20,
                    0,
                    8,
                    0,
                    0,
                    crc,
                    data_len,
                    size,
                    len(fn),
                    0,
                    0,
                    0,
                    0,
                    0,
                    offset,
                )
                + fn  # fmt: skip
            )
        cd_offset = f.tell()
        for entry in central:
            f.write(entry)
        cd_len = f.tell() - cd_offset
        f.write(struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, len(central), len(central), cd_len, cd_offset, 0))
    return path


def record_file(path, arrays, meta, extra=()):
    """A record with ``arrays`` ({key: array}) and ``meta`` (dict, or str: the JSON text)."""
    text = meta if isinstance(meta, str) else json.dumps(meta)
    members = [(f"{k}.npy", _npy(v)) for k, v in arrays.items()]
    members.append(("meta.npy", _npy(np.array(text))))
    members.extend(extra)
    return write_zip(path, members)


def _deep(n):
    return "[" * n + "]" * n


def _cases(base_arrays, base_meta):
    """{case: (arrays, meta, extra members, needle in the error line)}."""
    a, m = base_arrays, base_meta
    K = m["steps"]

    def with_(**kw):
        return {**a, **kw}

    def meta_(**kw):
        out = dict(m)
        for k, v in kw.items():
            if v is _DROP:
                out.pop(k, None)
            else:
                out[k] = v
        return out

    q_nan = a["q"].copy()
    q_nan[5, 1] = np.nan
    t_nan = a["t"].copy()
    t_nan[3] = np.nan
    cut = {k: v[:10] if len(v) == K + 1 else v[:9] for k, v in a.items()}
    return {
        "nan in q": (with_(q=q_nan), m, (), "'q' holds non-finite values"),
        "nan in t": (with_(t=t_nan), m, (), "'t' holds non-finite values"),
        "string q": (with_(q=a["q"].astype(str)), m, (), "'q' has dtype"),
        "complex q": (with_(q=a["q"] + 1j), m, (), "'q' has dtype"),
        "three joints": (
            {k: np.concatenate([v, v[:, :1]], axis=1) if v.ndim == 2 and v.shape[1] == 2 else v for k, v in a.items()},
            m,
            (),
            "3 joints",
        ),
        "no controller": (a, meta_(controller=_DROP), (), "'controller' is a required property"),
        "controller without name": (a, meta_(controller={"parameters": {}}), (), "'name' is a required property"),
        "complete is a string": (a, meta_(complete="false"), (), "complete"),
        "schema_version true": (a, meta_(schema_version=True), (), "schema version True"),
        "steps negative": (a, meta_(steps=-1), (), "steps"),
        "sample_period zero": (a, meta_(sample_period=0), (), "sample_period"),
        "nan in meta": (a, json.dumps(m)[:-1] + ', "x": NaN}', (), "non-finite number NaN"),
        "meta not an object": (a, "[1, 2]", (), "not a JSON object"),
        "meta 100000 deep": (a, '{"schema_version": 1, "x": ' + _deep(100_000) + "}", (), f"limit of {MAX_META_DEPTH}"),
        "meta too large": (a, m, (), f"limit of {MAX_META_BYTES}"),  # replaced below by a 200e6-character meta
        "truncated, says complete": (cut, m, (), "'t' has shape (10,), expected (1001,)"),
        "truncated, steps edited, says complete": (cut, meta_(steps=9), (), "says complete but spans"),
        "steps above the cap": (a, meta_(steps=MAX_RECORD_STEPS + 1), (), f"limit of {MAX_RECORD_STEPS}"),
        "header claims 1e15 elements": (
            {k: v for k, v in a.items() if k != "u"},
            m,
            [("u.npy", _npy_header("<f8", (10**15, 2)))],
            "'u' has shape (1000000000000000, 2)",
        ),
        "duplicate member": (a, m, [("q.npy", _npy(np.zeros_like(a["q"])))], "duplicate members ['q.npy']"),
        "zip bomb (4e9 zero bytes in u)": (
            {k: v for k, v in a.items() if k != "u"},
            m,
            [("u.npy", _Zeros(_npy_header("<f8", (500_000_000,)), 4_000_000_000))],
            "'u' has shape (500000000,)",
        ),
        "zip bomb with a consistent header": (
            {k: v for k, v in a.items() if k != "u"},
            m,
            [("u.npy", _Zeros(_npy_header("<f8", (K, 2)), 4_000_000_000))],
            "declares 4000000128 bytes",
        ),
        "unknown extra member is never read": None,  # see test_unknown_member_ignored
    }


_DROP = object()


@pytest.fixture(scope="module")
def hostile(base, tmp_path_factory):
    _, arrays, meta = base
    d = tmp_path_factory.mktemp("hostile")
    files = {}
    for i, (name, case) in enumerate(_cases(arrays, meta).items()):
        if case is None:
            continue
        a, m, extra, needle = case
        path = d / f"case{i:02d}.npz"
        if name == "meta too large":
            members = [(f"{k}.npy", _npy(v)) for k, v in a.items()]
            members.append(("meta.npy", _Zeros(_npy_header("<U200000000", ()), 4 * 200_000_000)))
            write_zip(path, members)
        else:
            record_file(path, a, m, extra)
        files[name] = (path, needle)
    return files


CASES = [k for k, v in _cases({k: np.zeros((1001, 2)) for k in ARRAYS}, {"steps": 1000}).items() if v is not None]


def test_a_rewritten_base_record_loads(base, tmp_path):
    """The hand-written zip itself is valid: the base record rewritten by write_zip loads unchanged."""
    _, arrays, meta = base
    back = load_record(record_file(tmp_path / "same.npz", arrays, meta))
    np.testing.assert_array_equal(back.q, arrays["q"], err_msg="q after the hand-written zip")
    assert back.meta == meta and back.steps == 1000


def test_zip_bomb_is_real(hostile):
    """The bomb file is small and really inflates to zeros (first 64 MiB checked)."""
    path, _ = hostile["zip bomb (4e9 zero bytes in u)"]
    assert path.stat().st_size < 8e6, path.stat().st_size
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo("u.npy")
        assert info.file_size == 128 + 4_000_000_000
        with zf.open(info) as f:
            f.read(128)
            for _ in range(4):
                assert not any(f.read(1 << 24)), "the bomb is not zeros"


@pytest.mark.parametrize("command", ["inspect", "replay"])
@pytest.mark.parametrize("case", CASES)
def test_hostile_record_refused(hostile, tmp_path, command, case):
    path, needle = hostile[case]
    args = [str(path)] + (["--html", str(tmp_path / "r.html")] if command == "replay" else [])
    res = scorbot(command, *args, cwd=tmp_path, limit_memory=MEMORY_LIMIT[command])
    assert_refused(res, str(path), needle)
    assert res.wall < TIME_LIMIT, f"{case}: {res.wall:.1f} s"
    assert list(tmp_path.iterdir()) == [], f"something was written: {list(tmp_path.iterdir())}"


def test_flipped_byte(base, tmp_path):
    """One flipped byte in a member's compressed data: zlib or CRC error -> one line."""
    path, _, _ = base
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo("q.npy")
    name_len, extra_len = struct.unpack("<HH", data[info.header_offset + 26 : info.header_offset + 30])
    start = info.header_offset + 30 + name_len + extra_len
    data[start + info.compress_size // 2] ^= 0xFF
    bad = tmp_path / "flipped.npz"
    bad.write_bytes(bytes(data))
    for command in ("inspect", "replay"):
        extra = ["--html", str(tmp_path / "r.html")] if command == "replay" else []
        assert_refused(scorbot(command, str(bad), *extra, cwd=tmp_path), str(bad), "corrupt or truncated")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flipped.npz"]


def test_unreadable_and_special_files(base, tmp_path):
    """A folder, a FIFO and (as non-root) an unreadable file: one line each, never a hang."""
    fifo = tmp_path / "fifo.npz"
    os.mkfifo(fifo)
    assert_refused(scorbot("inspect", str(fifo)), "not a regular file")
    assert_refused(scorbot("inspect", str(tmp_path)), "not a regular file")
    locked = tmp_path / "locked.npz"
    locked.write_bytes(base[0].read_bytes())
    locked.chmod(0)
    res = subprocess.run(
        [*without_dac_override(), sys.executable, "-m", "toolkit.cli", "inspect", str(locked)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert_refused(res, str(locked), "Permission denied")


def without_dac_override() -> list[str]:
    """Command prefix under which file permissions apply (root: drop CAP_DAC_OVERRIDE/READ_SEARCH)."""
    if os.geteuid() != 0:
        return []
    import shutil

    if not shutil.which("setpriv"):
        pytest.skip("running as root without setpriv: permissions cannot be made to apply")
    return ["setpriv", "--bounding-set=-dac_override,-dac_read_search", "--"]


def test_unknown_member_ignored(base, tmp_path):
    """Members that are not part of the format are never read (not even a bomb)."""
    _, arrays, meta = base
    path = record_file(
        tmp_path / "extra.npz", arrays, meta, [("junk.npy", _Zeros(_npy_header("<f8", (500_000_000,)), 4_000_000_000))]
    )
    res = scorbot("inspect", str(path), "--json", limit_memory=MEMORY_LIMIT["inspect"])
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["steps"] == 1000


def test_record_spanning_1e7_s_replay_capped(base, tmp_path):
    """A valid record whose t spans 1e7 s: inspect accepts it, replay refuses before building frames."""
    _, arrays, meta = base
    K = meta["steps"]
    a = dict(arrays, t=np.linspace(0.0, 1e7, K + 1))
    m = dict(meta, duration=1e7, sample_period=1e7 / K)
    path = record_file(tmp_path / "long.npz", a, m)
    assert scorbot("inspect", str(path)).returncode == 0
    res = scorbot("replay", str(path), "--html", str(tmp_path / "r.html"), limit_memory=MEMORY_LIMIT["replay"])
    assert_refused(res, "limit of 20000 frames per replay")
    assert res.wall < TIME_LIMIT
    assert not (tmp_path / "r.html").exists()


def test_incomplete_record_is_accepted(base, tmp_path):
    """An honest incomplete record (cut at 9 steps, complete false, a reason) loads: refusals are not blanket."""
    _, arrays, meta = base
    cut = {k: v[:10] if len(v) == 1001 else v[:9] for k, v in arrays.items()}
    m = dict(meta, steps=9, complete=False, stop_reason="interrupted at t = 0.009 s", stop_time=0.009)
    rec = load_record(record_file(tmp_path / "cut.npz", cut, m))
    assert rec.steps == 9 and not rec.complete
    with pytest.raises(RecordError, match="says complete"):
        load_record(record_file(tmp_path / "liar.npz", cut, dict(m, complete=True, stop_reason=None)))
