"""Hostile cases of the study store: its identity (spec, chunk size, toolkit version, every file a
run reads), chunks checked against their runs, symlinks, refusals before the store exists, failed
rows, names and one-line errors. Each study case runs ``scorbot`` as a subprocess and asserts its
exit status, exactly one stderr line and what is in the store afterwards."""

import json
import os
import shutil
import signal
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import tomllib
from inprocess import needs_process, scorbot_here

from toolkit.errors import InputError
from toolkit.model import bundled_urdf
from toolkit.store import read_store
from toolkit.study import StudySpec
from toolkit.study_chunk import run_chunk
from toolkit.study_run import run_study

SPEC = """
[study]
name = "hostile"
runs = 2
seed = 7
[base]
"controller.name" = "bsmc"
duration = 0.2
[grid]
"controller.varsigma" = [3.0, 10.0]
[random]
"robot.link_mass.forearm" = { uniform = [1.795, 5.385] }
"""


def cli(*args, timeout=300, **kw):
    """``scorbot ARGS``: in this process (tests/inprocess.py) unless it starts a Dask cluster."""
    if not needs_process(args) and set(kw) <= {"cwd"}:
        return scorbot_here(args, **kw)
    return subprocess.run(
        [sys.executable, "-m", "toolkit.cli", *map(str, args)], capture_output=True, text=True, timeout=timeout, **kw
    )


def one_error(res, status, needle):
    """Exit status ``status`` and exactly one stderr line holding ``needle``, no traceback."""
    lines = res.stderr.strip().splitlines()
    assert res.returncode == status, f"exit {res.returncode}, stderr: {res.stderr}"
    assert len(lines) == 1 and needle in lines[0], f"expected one line with {needle!r}, got: {res.stderr}"
    assert "Traceback" not in res.stderr


def listing(store: Path) -> dict:
    """{relative path: bytes} of every file in a store (the store's state)."""
    return {str(p.relative_to(store)): p.read_bytes() for p in sorted(store.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A finished store of SPEC in chunks of 1 (4 chunks), made through the CLI."""
    d = tmp_path_factory.mktemp("hostile")
    (d / "s.toml").write_text(SPEC)
    res = cli("study", "run", d / "s.toml", "--out", d / "ref", "--chunk-size", "1", "--json")
    assert res.returncode == 0 and res.stderr == "", res.stderr
    assert json.loads(res.stdout)["runs_done"] == 4
    return d


@pytest.fixture
def store(made, tmp_path):
    shutil.copytree(made / "ref", tmp_path / "st")
    shutil.copy(made / "s.toml", tmp_path / "s.toml")
    return tmp_path


def resume(d):
    return cli("study", "run", d / "s.toml", "--out", d / "st", "--chunk-size", "1", "--json")


def chunk(d, c):
    return d / "st" / "chunks" / f"chunk-{c:06d}.parquet"


def _flip_a_double(f: Path) -> None:
    """Flip the lowest bit of one stored double of the chunk's rms_error_1 (found by its bytes)."""
    value = pq.read_table(f).column("rms_error_1")[0].as_py()
    data = bytearray(f.read_bytes())
    at = data.find(struct.pack("<d", value))
    assert at >= 0, "the double's 8 bytes are in the file (Parquet's PLAIN encoding, snappy literals)"
    data[at] ^= 1
    f.write_bytes(bytes(data))


def _foreign_schema(f: Path) -> None:
    pq.write_table(pa.table({"run": [0], "x": [1.0]}), f)


def _dropped_column(f: Path) -> None:
    t = pq.read_table(f)
    pq.write_table(t.drop_columns(["rms_error_1"]).replace_schema_metadata(t.schema.metadata), f)


def _relabelled_runs(f: Path) -> None:
    """Runs renumbered and the checksum made to match: only the run check can tell."""
    from toolkit.store import META_KEY, content_sha256

    t = pq.read_table(f)
    meta = json.loads(t.schema.metadata[META_KEY])
    t = t.set_column(0, "run", pa.array([7], pa.int64())).replace_schema_metadata(None)
    meta["sha256"] = content_sha256(t)
    pq.write_table(t.replace_schema_metadata({META_KEY: json.dumps(meta).encode()}), f)


CORRUPTIONS = {
    "chunk 1 copied over chunk 0": (
        lambda d: shutil.copy(chunk(d, 1), chunk(d, 0)),
        "holds chunk 1's runs under chunk 0",
    ),
    "an extra chunk-000099": (lambda d: shutil.copy(chunk(d, 1), chunk(d, 99)), "is not a chunk of this study"),
    "a Parquet of another schema": (lambda d: _foreign_schema(chunk(d, 0)), "no readable scorbot.chunk metadata"),
    "a column dropped, metadata kept": (lambda d: _dropped_column(chunk(d, 2)), "columns are not the store's"),
    "one bit of a double flipped": (lambda d: _flip_a_double(chunk(d, 3)), "chunk-000003.parquet"),
    "runs renumbered, checksum redone": (lambda d: _relabelled_runs(chunk(d, 2)), "its runs are not chunk 2's"),
    "a stray file in chunks/": (lambda d: (d / "st" / "chunks" / "notes.txt").write_text("x"), "is not a chunk of"),
    "a truncated chunk": (lambda d: chunk(d, 1).write_bytes(chunk(d, 1).read_bytes()[:100]), "not a readable chunk"),
}


@pytest.mark.parametrize("case", sorted(CORRUPTIONS))
def test_a_bad_chunk_is_refused_on_resume_and_on_show(store, case):
    make, needle = CORRUPTIONS[case]
    make(store)
    before = listing(store / "st")
    for res in (resume(store), cli("study", "show", store / "st"), cli("study", "show", store / "st", "--json")):
        one_error(res, 2, needle)
        assert res.stdout == "", f"{case}: nothing printed as if counted"
    assert listing(store / "st") == before, f"{case}: the store is left as it was"


def test_a_chunk_of_another_study_is_refused(store, tmp_path):
    other = tmp_path / "o.toml"
    other.write_text(SPEC.replace("seed = 7", "seed = 8"))
    res = cli("study", "run", other, "--out", tmp_path / "other", "--chunk-size", "1", "--json")
    assert res.returncode == 0, res.stderr
    shutil.copy(tmp_path / "other" / "chunks" / "chunk-000000.parquet", chunk(store, 0))
    one_error(resume(store), 2, "is a chunk of another study")
    one_error(cli("study", "show", store / "st"), 2, "is a chunk of another study")


def test_a_deleted_chunk_is_run_again_to_the_same_rows(store, made):
    os.unlink(chunk(store, 2))
    res = resume(store)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    out = json.loads(res.stdout)
    assert (out["runs_new"], out["runs_done"], out["runs_total"]) == (1, 4, 4), out
    assert read_store(store / "st")[2].equals(read_store(made / "ref")[2]), "the rerun chunk equals the original"


def _urdf_with_mesh(d: Path) -> tuple[Path, Path]:
    (d / "pkg" / "urdf").mkdir(parents=True)
    (d / "pkg" / "meshes").mkdir()
    text = bundled_urdf().read_text()
    mesh = '<visual><geometry><mesh filename="package://pkg/meshes/m.stl"/></geometry></visual>'
    text = text.replace('<link name="forearm">', f'<link name="forearm">{mesh}', 1)
    (d / "pkg" / "urdf" / "arm.urdf").write_text(text)
    (d / "pkg" / "meshes" / "m.stl").write_bytes(b"solid m\nendsolid m\n")
    return d / "pkg" / "urdf" / "arm.urdf", d / "pkg" / "meshes" / "m.stl"


@pytest.mark.parametrize("what", ["urdf", "mesh", "chunk size", "toolkit version", "spec"])
def test_a_resume_after_a_change_is_refused_naming_it(tmp_path, what):
    urdf, mesh = _urdf_with_mesh(tmp_path)
    text = SPEC.replace("duration = 0.2", f'duration = 0.2\n"robot.urdf" = "{urdf}"\n"plant.friction.model" = "lugre"')
    (tmp_path / "s.toml").write_text(text)
    args = ["study", "run", tmp_path / "s.toml", "--out", tmp_path / "st", "--json"]
    res = cli(*args, "--chunk-size", "1")
    assert res.returncode == 0, res.stderr
    os.unlink(tmp_path / "st" / "chunks" / "chunk-000003.parquet")
    size = "1"
    if what == "urdf":
        urdf.write_text(urdf.read_text().replace('<mass value="3.59"/>', '<mass value="4.59"/>'))
        needle = f"{urdf} changed (sha256"
    elif what == "mesh":
        mesh.write_bytes(b"solid m2\nendsolid m2\n")
        needle = f"{mesh} changed (sha256"
    elif what == "chunk size":
        size, needle = "2", "the chunk size changed (1 -> 2)"
    elif what == "toolkit version":
        info = json.loads((tmp_path / "st" / "study.json").read_text())
        info["identity"]["toolkit_version"] = "0.0.1"
        (tmp_path / "st" / "study.json").write_text(json.dumps(info))
        needle = "the toolkit's version changed (0.0.1 ->"
    else:
        (tmp_path / "s.toml").write_text(text.replace("seed = 7", "seed = 9"))
        needle = "the spec (with --runs and --set) is another"
    before = listing(tmp_path / "st")
    one_error(cli(*args, "--chunk-size", size), 2, needle)
    assert listing(tmp_path / "st") == before, "nothing written"
    assert sum(k.startswith("chunks/") for k in before) == 3, "the deleted chunk was not run from the changed study"


@pytest.mark.parametrize(
    "table,needle",
    [
        ("[grid]\nduration = [0.2, 0.0015]", "grid point 1 (duration=0.0015): duration 0.0015 s is not a whole number"),
        ("[grid]\nduration = [0.2, 1e9]", "grid point 1 (duration=1000000000.0): 1e+09 s at 0.001 s is more than"),
        ("[grid]\nperiod = [0.001, 1e-9]", "grid point 1 (period=1e-09): 0.2 s at 1e-09 s is more than the limit"),
        ('[random]\n"plant.friction.scale" = { uniform = [0.5, 1e7] }', "an end of its uniform range): the friction"),
        (
            '[random]\n"plant.friction.scale" = { normal = [1.0, 0.3] }',
            "random axis plant.friction.scale at -0.2 (mean - 4 sd of its normal; a normal axis is checked 4 sd",
        ),
        (
            '[random]\n"funnel.rho_ss" = { normal = [0.15, 0.015] }',
            "at 0.21 (mean + 4 sd of its normal; a normal axis is checked 4 sd either side): funnel needs rho_0 >=",
        ),
        (
            '[grid]\nperiod = [0.0005, 0.002]\n[random]\n"plant.friction.scale" = { uniform = [0.5, 5000.0] }',
            "grid point 1 (period=0.002), random axis plant.friction.scale at 5000 (an end of its uniform range)",
        ),
        ("[random]\nduration = { uniform = [0.1, 0.2] }", "a random axis on duration draws values that are not whole"),
        ("[random]\nperiod = { loguniform = [0.0005, 0.002] }", "a random axis on period draws values that are not"),
        ('[grid]\n"robot.urdf" = ["bundled", "/nonexistent.urdf"]', "URDF file not found: /nonexistent.urdf"),
        ('[grid]\n"robot.urdf" = ["bundled", "DOCTYPE"]', "declares a DOCTYPE or entities; refused"),
    ],
)
def test_a_run_that_cannot_be_made_is_refused_before_the_store_exists(tmp_path, table, needle):
    doctype = tmp_path / "d.urdf"
    doctype.write_text(
        '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY x "1">]>\n<robot name="r"><link name="a"/></robot>\n'
    )
    (tmp_path / "s.toml").write_text(
        '[study]\nname = "h"\nruns = 2\nseed = 1\n[base]\nduration = 0.2\n' + table.replace("DOCTYPE", str(doctype))
    )
    one_error(cli("study", "run", tmp_path / "s.toml", "--out", tmp_path / "st", "--json"), 2, needle)
    assert not (tmp_path / "st").exists(), "no store is created for a study that cannot run"


FAILING = """[study]
name = "failing"
runs = 6
seed = 569
[base]
duration = 0.2
[random]
"plant.friction.scale" = { normal = [1.0, 0.2499] }
"""  # mean - 4 sd = 0.0004 > 0 passes the check before the study; seed 569's draw 2 is 4.04 sd below


def test_a_run_refused_at_run_time_is_a_failed_row_and_the_study_goes_on(tmp_path):
    """Draw 2 of seed 569 is a negative friction scale (refused by the scenario; 4.04 sd below the
    mean, past the 4 sd checked before the study), the others positive: the study completes with
    one failed row holding the reason."""
    st = StudySpec.from_toml(FAILING)
    draws = [st.axis_values(k)["plant.friction.scale"] for k in range(6)]
    assert [k for k, x in enumerate(draws) if x <= 0] == [2], f"the test's premise: {draws}"
    (tmp_path / "s.toml").write_text(FAILING)
    res = cli("study", "run", tmp_path / "s.toml", "--out", tmp_path / "st", "--chunk-size", "2", "--json")
    assert res.returncode == 0 and res.stderr == "", res.stderr
    out = json.loads(res.stdout)
    assert (out["runs_done"], out["runs_failed"], out["complete"]) == (6, 1, True), out
    t = read_store(tmp_path / "st")[2]
    assert t.column("failed").to_pylist() == [False, False, True, False, False, False]
    errs = t.column("error").to_pylist()
    assert errs[2].startswith("plant.friction.scale must be positive") and errs[0] == "", errs
    text = cli("study", "run", tmp_path / "s.toml", "--out", tmp_path / "st", "--chunk-size", "2")
    assert "0 left the funnel, 1 failed (an error" in text.stdout, text.stdout
    show = json.loads(cli("study", "show", tmp_path / "st", "--json").stdout)
    assert (show["runs_failed"], show["left_funnel"]["n"]) == (1, 5), "failed runs are not counted in the fraction"


def test_a_batch_refusal_at_run_time_fails_only_its_runs():
    """A drawn friction scale past the 1000-substep cap (only the run finds it): the batch of the
    chunk is refused, so its runs are run one by one and only those past the cap fail."""
    text = FAILING.replace("normal = [1.0, 0.2499]", "loguniform = [0.5, 1e7]").replace("569", "154")
    st = StudySpec.from_toml(text, check=False)
    rows = run_chunk(st.text, list(range(6)))
    scale = [st.axis_values(k)["plant.friction.scale"] for k in range(6)]
    failed = [r["failed"] for r in rows]
    assert any(failed) and not all(failed), f"the premise: some draws past the cap, some not ({scale})"
    for r, x in zip(rows, scale, strict=True):
        if r["failed"]:
            assert "above the cap of 1000" in r["error"] and x > 1e3, (x, r["error"])
        else:
            assert r["completed"] and r["error"] == "", (x, r)


@pytest.mark.parametrize("where", ["out", "chunks", "lock", "study.json", "a chunk"])
def test_symlinks_at_or_in_the_store_are_refused(store, tmp_path, where):
    target = tmp_path / "elsewhere"
    st = store / "st"
    if where == "out":
        shutil.move(st, target)
        st.symlink_to(target)
        needle = "is a symbolic link; a study store is never followed"
    elif where == "chunks":
        shutil.move(st / "chunks", target)
        (st / "chunks").symlink_to(target)
        needle = "chunks is a symbolic link"
    elif where == "lock":
        os.unlink(st / ".lock")
        (st / ".lock").symlink_to(target)  # dangling
        needle = "it is a symbolic link, never followed"
    elif where == "study.json":
        shutil.move(st / "study.json", target)
        (st / "study.json").symlink_to(target)
        needle = "study.json is a symbolic link"
    else:
        shutil.move(chunk(store, 0), target)
        chunk(store, 0).symlink_to(target)
        needle = "is not a regular file"
    before = sorted(p.name for p in tmp_path.iterdir())
    one_error(resume(store), 2, needle)
    assert sorted(p.name for p in tmp_path.iterdir()) == before, "nothing created beside the store"
    if where == "lock":
        assert not target.exists(), "the dangling link's target is not created"


def test_set_of_an_axis_key_is_refused(tmp_path):
    (tmp_path / "s.toml").write_text(SPEC)
    for key, kind in (("controller.varsigma=5.0", "grid"), ("robot.link_mass.forearm=3.0", "random")):
        res = cli("study", "run", tmp_path / "s.toml", "--out", tmp_path / "st", "--set", key, "--json")
        one_error(res, 2, f"that key is a {kind} axis of the study")
        assert not (tmp_path / "st").exists()


def test_a_name_outside_the_basic_multilingual_plane_is_stored_as_valid_toml(tmp_path):
    (tmp_path / "s.toml").write_text(SPEC.replace('name = "hostile"', 'name = "😀 study \\u007f"'))
    res = cli("study", "run", tmp_path / "s.toml", "--out", tmp_path / "st", "--runs", "1", "--set", "duration=0.1",
              "--json")  # fmt: skip
    assert res.returncode == 0, res.stderr
    stored = tomllib.loads((tmp_path / "st" / "spec.toml").read_text(encoding="utf-8"))
    assert stored["study"]["name"] == "😀 study \x7f", stored["study"]
    show = cli("study", "show", tmp_path / "st", "--json")
    assert show.returncode == 0 and json.loads(show.stdout)["name"] == "😀 study \x7f", show.stderr


def test_runs_new_counts_a_chunk_saved_while_a_signal_arrives(tmp_path, monkeypatch):
    """A Ctrl-C right after a chunk's file lands (before it is counted): it is held until the chunk
    is counted, so runs_new = runs_done on an empty store."""
    import toolkit.io

    st = StudySpec.from_toml(SPEC)
    real, saves = toolkit.io.atomic_write, []

    def write_then_signal(path, writer):
        out = real(path, writer)
        if Path(path).name.startswith("chunk-"):
            saves.append(path)
        if len(saves) == 2 and Path(path).name.startswith("chunk-"):
            signal.raise_signal(signal.SIGINT)  # a Ctrl-C as the file lands: held until it is counted
        return out

    monkeypatch.setattr(toolkit.io, "atomic_write", write_then_signal)
    res = run_study(st, tmp_path / "st", chunk_size=1)
    files = sorted((tmp_path / "st" / "chunks").glob("chunk-*.parquet"))
    assert res.interrupted and len(files) == 2, (res, files)
    assert (res.runs_new, res.runs_done) == (2, 2), res


def test_show_per_grid_point_with_intervals(made):
    from toolkit.stats import fraction

    res = cli("study", "show", made / "ref", "--json", "--threshold", "0.9")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    t = read_store(made / "ref")[2]
    g, left = np.asarray(t.column("grid_point")), np.asarray(t.column("left_funnel"))
    assert [p["axes"] for p in out["grid_points"]] == [{"controller.varsigma": 3.0}, {"controller.varsigma": 10.0}]
    for p in out["grid_points"]:
        k, n = int(left[g == p["grid_point"]].sum()), int((g == p["grid_point"]).sum())
        want = fraction(k, n)
        assert (p["left_funnel"]["k"], p["left_funnel"]["n"]) == (k, n)
        assert p["left_funnel"]["ci"] == pytest.approx([want.lo, want.hi], abs=1e-15), "Wilson 95 % interval"
        assert p["decision"]["verdict"] in ("holds", "does not hold", "undecided")
    text = cli("study", "show", made / "ref").stdout
    assert "controller.varsigma=3.0: 2/2 done, 0 failed, 0/2 = 0 [0, 0.658]" in text, text


def _edit_info(d, change):
    info = json.loads((d / "st" / "study.json").read_text())
    change(info)
    (d / "st" / "study.json").write_text(json.dumps(info))


def _meta(d, c, change):
    from toolkit.store import META_KEY

    f = chunk(d, c)
    t = pq.read_table(f)
    meta = change(json.loads(t.schema.metadata[META_KEY]))
    pq.write_table(
        t.replace_schema_metadata({META_KEY: meta if isinstance(meta, bytes) else json.dumps(meta).encode()}), f
    )


MORE = {
    "study.json holding [1, 2]": (
        lambda d: (d / "st" / "study.json").write_text("[1, 2]"),
        "study.json must be an object {...}, got a list '[1, 2]'",
    ),
    "study.json with a duplicate key": (
        lambda d: (d / "st" / "study.json").write_text('{"store_version": 2, "store_version": 2}'),
        "duplicate key 'store_version'",
    ),
    "study.json of 5 MiB": (
        lambda d: (d / "st" / "study.json").write_text(" " * (5 * 2**20) + "{}"),
        "study.json is larger than 4194304 bytes",
    ),
    "study.json of store version 1": (lambda d: _edit_info(d, lambda i: i.update(store_version=1)), "store version 1"),
    "identity's files a list": (
        lambda d: _edit_info(d, lambda i: i["identity"].update(files=[1])),
        "study.json's identity is not one the toolkit writes",
    ),
    "spec.toml edited": (
        lambda d: (d / "st" / "spec.toml").write_text((d / "st" / "spec.toml").read_text().replace("7", "8")),
        "spec.toml is not the spec the store was made with",
    ),
    "spec.toml binary": (lambda d: (d / "st" / "spec.toml").write_bytes(b"\xe6\x00"), "is not a study store"),
    "chunks/ a file": (lambda d: shutil.rmtree(d / "st" / "chunks") or (d / "st" / "chunks").write_text("x"), "chunks"),
    "a chunk a folder": (lambda d: os.unlink(chunk(d, 0)) or chunk(d, 0).mkdir(), "is not a regular file"),
    "chunk 1 again with 7 digits": (
        lambda d: shutil.copy(chunk(d, 1), d / "st" / "chunks" / "chunk-0000001.parquet"),
        "are both chunk 1",
    ),
    "chunk number 999999999999": (
        lambda d: shutil.copy(chunk(d, 1), d / "st" / "chunks" / "chunk-999999999999.parquet"),
        "it has chunks 0..3",
    ),
    "metadata's chunk a string": (lambda d: _meta(d, 1, lambda m: m | {"chunk": "1"}), "holds chunk '1''s runs"),
    "metadata not JSON": (lambda d: _meta(d, 1, lambda m: b"{not json"), "no readable scorbot.chunk metadata"),
    "an empty chunk file": (lambda d: chunk(d, 2).write_bytes(b""), "is not a readable chunk"),
    ".lock a folder": (lambda d: os.unlink(d / "st" / ".lock") or (d / "st" / ".lock").mkdir(), "Is a directory"),
}


@pytest.mark.parametrize("case", sorted(MORE))
def test_more_hostile_stores_are_one_line(store, case):
    make, needle = MORE[case]
    make(store)
    before = listing(store / "st")
    one_error(resume(store), 2, needle)
    if case != ".lock a folder":  # show takes no lock
        one_error(cli("study", "show", store / "st", "--json"), 2, needle)
    assert listing(store / "st") == before, f"{case}: the store is left as it was"


@pytest.mark.parametrize("name", [".DS_Store", "._chunk-000001.parquet", ".git"])
def test_a_hidden_file_in_chunks_is_not_a_chunk(store, made, name):
    """A hidden file in chunks/ that is not the toolkit's (a Finder's .DS_Store, its ._ resource
    copy of a chunk, a folder): neither refused nor counted, by study run, study show and pyarrow."""
    hidden = store / "st" / "chunks" / name
    if name == ".git":
        hidden.mkdir()
    else:
        hidden.write_bytes(chunk(store, 1).read_bytes() if name.endswith(".parquet") else b"\x00\x05\x16\x07Bud1")
    res = resume(store)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    assert (json.loads(res.stdout)["runs_done"], json.loads(res.stdout)["runs_new"]) == (4, 0)
    show = cli("study", "show", store / "st", "--json")
    assert show.returncode == 0 and json.loads(show.stdout)["runs_done"] == 4, show.stderr
    assert pq.read_table(store / "st" / "chunks").num_rows == 4, "a Parquet reader of the folder skips it too"
    assert hidden.exists(), "the user's file is left where it is"


def test_a_stale_temporary_in_chunks_is_not_a_chunk(store, made):
    """A temporary left by a killed save (a dead pid) is neither refused nor counted."""
    shutil.copy(chunk(store, 1), store / "st" / "chunks" / ".chunk-000001.parquet.999999.deadbeef.scorbot-tmp")
    res = resume(store)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    assert (json.loads(res.stdout)["runs_done"], json.loads(res.stdout)["runs_new"]) == (4, 0)


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--run", "99"], "run index 99 is outside the study's 0..3"),
        (["--run", "-1"], "run index -1 is outside"),
        (["--threshold", "2"], "--threshold must be a probability in [0, 1], got 2.0"),
        (["--threshold", "nan"], "--threshold must be a probability in [0, 1], got nan"),
    ],
)
def test_show_bad_options_are_one_line(made, args, needle):
    one_error(cli("study", "show", made / "ref", *args), 2, needle)


def test_show_needs_only_the_store_and_a_resume_needs_the_files(tmp_path):
    """A store shows after its URDF is gone (its identity is in study.json); resuming it is refused."""
    urdf = tmp_path / "arm.urdf"
    shutil.copy(bundled_urdf(), urdf)
    (tmp_path / "s.toml").write_text(SPEC.replace("duration = 0.2", f'duration = 0.2\n"robot.urdf" = "{urdf}"'))
    args = ["study", "run", tmp_path / "s.toml", "--out", tmp_path / "st", "--json"]
    assert cli(*args).returncode == 0
    urdf.unlink()
    show = cli("study", "show", tmp_path / "st", "--json")
    assert show.returncode == 0 and json.loads(show.stdout)["runs_done"] == 4, show.stderr
    one_error(cli(*args), 2, f"grid point 0 (controller.varsigma=3.0): URDF file not found: {urdf}")


def test_a_urdf_changed_while_the_study_runs_stops_it(tmp_path):
    """The files are checked again as each chunk starts: the chunks saved before the change stay,
    the study stops with one error naming the file."""
    from toolkit import ToolkitError

    urdf = tmp_path / "arm.urdf"
    shutil.copy(bundled_urdf(), urdf)
    st = StudySpec.from_toml(SPEC.replace("duration = 0.2", f'duration = 0.2\n"robot.urdf" = "{urdf}"'))

    def progress(done, total):
        if done == 1:
            urdf.write_text(urdf.read_text().replace('<mass value="3.59"/>', '<mass value="4.59"/>'))

    with pytest.raises(ToolkitError, match=f"{urdf} changed while the study ran"):
        run_study(st, tmp_path / "st", chunk_size=1, progress=progress)
    assert len(list((tmp_path / "st" / "chunks").glob("chunk-*.parquet"))) == 1, "the chunk before the change stays"


def test_a_grid_point_whose_first_draw_is_refused_still_runs(tmp_path):
    """Seed 30501 draws a negative friction scale for run 6, grid point 1's first draw (4.3 sd below
    the mean): grid points are checked without their draws and the normal axis 4 sd either side,
    so the study runs and that draw is a failed row; show --run 6 --scenario says why it cannot be
    made, in one line."""
    text = FAILING.replace("[random]", '[grid]\n"controller.name" = ["bsmc", "zero"]\n[random]')
    text = text.replace("seed = 569", "seed = 30501")
    st = StudySpec.from_toml(text)
    draws = [st.axis_values(k)["plant.friction.scale"] for k in range(st.total)]
    negative = [k for k, x in enumerate(draws) if x <= 0]
    assert 6 in negative, f"the test's premise: {draws}"
    (tmp_path / "s.toml").write_text(text)
    res = cli("study", "run", tmp_path / "s.toml", "--out", tmp_path / "st", "--json")
    assert res.returncode == 0 and res.stderr == "", res.stderr
    assert json.loads(res.stdout)["runs_failed"] == len(negative)
    failed = read_store(tmp_path / "st")[2].column("failed").to_pylist()
    assert [k for k, f in enumerate(failed) if f] == negative
    one_error(cli("study", "show", tmp_path / "st", "--run", "6", "--scenario"), 2, "run 6 of the study cannot be made")
    text_show = cli("study", "show", tmp_path / "st", "--run", "6")
    assert text_show.returncode == 0 and text_show.stdout.startswith("run 6 of failing: failed: plant.friction.scale")


def test_the_bundled_urdf_is_named_by_its_name_not_its_path(made):
    """A store of the bundled arm resumes wherever the toolkit is installed: its identity names the
    file bundled:NAME, with the file's SHA-256."""
    from toolkit.identity import file_sha256

    files = json.loads((made / "ref" / "study.json").read_text())["identity"]["files"]
    assert files == {f"bundled:{bundled_urdf().name}": file_sha256(bundled_urdf())}, files


def test_a_lock_on_an_axis_needs_the_lock_in_the_base():
    """Locking a joint on an axis would put the runs on arms of other joint counts: refused with one
    line when the spec is read, unless the base locks that joint too (the axis then moves it)."""
    spec = """[study]
name = "lock-axis"
[base]
"controller.name" = "pd"
[grid]
"robot.lock.elbow" = [-0.5, 0.5]
"""
    with pytest.raises(InputError, match=r"robot.lock.elbow on an axis needs robot.lock.elbow in \[base\]"):
        StudySpec.from_toml(spec, check=False)
    locked = spec.replace('"controller.name" = "pd"', '"controller.name" = "pd"\n"robot.lock.elbow" = 0.0')
    st = StudySpec.from_toml(locked, check=False)
    assert tuple(dict(st.grid)["robot.lock.elbow"]) == (-0.5, 0.5), f"the locked base's grid: {st.grid}"
