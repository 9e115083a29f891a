"""Survey of every URDF example-robot-data ships: does the toolkit load it, and does
Pinocchio itself?

The question: a model that Pinocchio loads may be refused only when the toolkit cannot
honestly serve it (its moving joints are not one serial chain of 1 to 12 revolute joints:
a tree with branches, a floating base, a prismatic or mimic joint left moving, ...), and the
refusal must say so. For each URDF the table gives its size, links and joints; whether
``pin.buildModelFromUrdf`` loads it (in a child process, so that a crash of the C++ loader is
a row, not the end of the survey) with its nq and nv; whether the toolkit loads it as
``scorbot model/dynamics/coupling`` do (``load_model(chain=True)`` + ``require_serial_chain``)
and, if so, with how many joints n, which closed form applies and whether its meshes
resolve; else the one-line refusal; whether that refusal is structural (the honest kind for
a model Pinocchio loads); for the arms of :data:`toolkit.robots.ERD_ARMS` that need locks
(the Panda's fingers), the same with those locks, and for any other URDF refused for a
prismatic or mimic joint, the same with every prismatic and mimic joint locked; whether the simulation
(``scorbot simulate``, studies: the batch engine's structure, with those locks) takes it, and on
which compiled plant; and what the toolkit's checks say of the file without any structural
requirement (numbers, inertias, limits).

Writes ``results/erd_survey/survey.csv`` and ``survey.json``, and prints a markdown table.

    python analyses/erd_survey.py [--out DIR] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import importlib.metadata as md
import subprocess
import sys
from pathlib import Path

from lxml import etree

from toolkit import ToolkitError, load_model
from toolkit.consistency import closed_form_for
from toolkit.errors import ModelStructureError
from toolkit.io import write_csv, write_json
from toolkit.model import require_serial_chain
from toolkit.robots import ERD_ARMS, erd_relative

COLUMNS = [
    "urdf",
    "bytes",
    "links",
    "joints",
    "pinocchio_loads",
    "pinocchio_nq",
    "pinocchio_nv",
    "toolkit",
    "n",
    "closed_form",
    "meshes",
    "reason",
    "refusal_is_structural",
    "with_locks",
    "simulate",
    "checks_without_structure",
]

_PIN_PROBE = "import sys, pinocchio as pin\nm = pin.buildModelFromUrdf(sys.argv[1])\nprint(m.nq, m.nv)\n"


def erd_urdfs() -> list[Path]:
    """Every ``.urdf`` file of the installed example-robot-data, sorted by path."""
    files = md.distribution("example-robot-data").files or []
    return sorted(Path(f.locate()) for f in files if str(f).endswith(".urdf"))


def _short(path: Path) -> str:
    return erd_relative(path)


def pinocchio_loads(path: Path, timeout: float = 120.0) -> tuple[bool, int | None, int | None, str]:
    """(loads, nq, nv, note) from ``pin.buildModelFromUrdf`` in a child process."""
    try:
        res = subprocess.run(
            [sys.executable, "-c", _PIN_PROBE, str(path)], capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return False, None, None, f"timeout after {timeout:g} s"
    if res.returncode != 0:
        tail = (res.stderr.strip().splitlines() or [f"exit {res.returncode}"])[-1]
        return False, None, None, tail
    nq, nv = (int(x) for x in res.stdout.split()[-2:])
    return True, nq, nv, ""


def _chain(path: Path, lock=(), geometry=False):
    robot = load_model(path, geometry=geometry, lock=list(lock), chain=True)
    require_serial_chain(robot)
    return robot


def _prismatic_and_mimic(path: Path) -> tuple[str, ...]:
    """Names of the URDF's prismatic and mimic joints (locked at 0 clipped into their limits)."""
    root = etree.parse(str(path), etree.XMLParser(resolve_entities=False, no_network=True)).getroot()
    return tuple(
        j.get("name")
        for j in root.findall("joint")
        if j.get("type") != "fixed" and (j.get("type") == "prismatic" or j.find("mimic") is not None)
    )


def toolkit_row(path: Path) -> dict:
    """What the toolkit says of one URDF (see the module docstring)."""
    row = {k: "" for k in ("toolkit", "n", "closed_form", "meshes", "reason", "refusal_is_structural", "with_locks")}
    locks = {rel: lock for _, rel, lock in ERD_ARMS if lock}.get(_short(path), ())
    try:
        robot = _chain(path)
        kind, _ = closed_form_for(robot, required=False)
        row["toolkit"], row["n"], row["closed_form"] = "loaded", robot.n, kind
    except ToolkitError as exc:
        row["toolkit"], row["reason"] = "refused", str(exc)
        row["refusal_is_structural"] = isinstance(exc, ModelStructureError)
        if not locks and ("is prismatic" in str(exc) or "mimics" in str(exc)):
            locks = _prismatic_and_mimic(path)  # what is left once they are locked
    if row["toolkit"] == "loaded" or locks:
        try:
            geo = _chain(path, locks, geometry=True)
            row["meshes"] = f"{geo.visual_model.ngeoms} visual, {geo.collision_model.ngeoms} collision"
            if locks:
                row["with_locks"] = f"loaded, n = {geo.n} (--lock {' --lock '.join(locks)})"
        except ToolkitError as exc:
            row["meshes"] = f"refused: {exc}"
            if locks:
                row["with_locks"] = f"refused: {exc}"
    try:  # what a scenario's robot goes through: the chain loader, then the batch structure
        from toolkit.batch import batch_structure

        robot = load_model(path, geometry=False, lock=list(locks) or None, chain=True)
        require_serial_chain(robot)
        st = batch_structure(robot)
        plant = "the planar 2R closed form" if st.planar is not None else "the compiled serial chain"
        row["simulate"] = f"yes, n = {robot.n}" + (f" (--lock {' --lock '.join(locks)})" if locks else "")
        row["simulate"] += f"; kernels on {plant}"
    except ToolkitError as exc:
        row["simulate"] = f"no: {exc}"
    try:
        load_model(path, geometry=False)
        row["checks_without_structure"] = "pass"
    except ToolkitError as exc:
        row["checks_without_structure"] = str(exc)
    return row


def survey(paths: list[Path]) -> list[dict]:
    rows = []
    for path in paths:
        root = etree.parse(str(path), etree.XMLParser(resolve_entities=False, no_network=True)).getroot()
        loads, nq, nv, note = pinocchio_loads(path)
        row = {
            "urdf": _short(path),
            "bytes": path.stat().st_size,
            "links": len(root.findall("link")),
            "joints": len(root.findall("joint")),
            "pinocchio_loads": loads if loads else f"no: {note}",
            "pinocchio_nq": nq,
            "pinocchio_nv": nv,
        }
        row.update(toolkit_row(path))
        rows.append(row)
    return rows


def markdown(rows: list[dict]) -> str:
    head = "| URDF | Pinocchio loads (nq, nv) | toolkit | n | meshes / reason |"
    lines = [head, "| --- | --- | --- | --- | --- |"]
    for r in rows:
        pin_col = f"yes ({r['pinocchio_nq']}, {r['pinocchio_nv']})" if r["pinocchio_loads"] is True else "no"
        what = r["meshes"] if r["toolkit"] == "loaded" else r["reason"].split(": ", 1)[-1]
        if r["with_locks"]:
            what += f"; with locks: {r['with_locks']}"
        lines.append(f"| {r['urdf']} | {pin_col} | {r['toolkit']} | {r['n']} | {what.replace('|', '/')} |")
    return "\n".join(lines)


def _reason_kind(reason: str) -> str:
    """A short name for a refusal's reason (for the summary line)."""
    for needle, kind in (
        ("branches", "tree with branches"),
        ("floating base", "floating base"),
        ("planar joint", "planar joint"),
        ("is prismatic", "prismatic joint not locked"),
        ("mimics", "mimic joint not locked"),
        ("above the cap of 12", "more than 12 joints"),
        ("no moving joint", "no moving joint"),
    ):
        if needle in reason:
            return kind
    return "other: " + reason.split(": ", 1)[-1][:60]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", default="results/erd_survey", help="output folder (default results/erd_survey)")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="only these URDFs (file names without .urdf)")
    args = ap.parse_args(argv)
    try:
        paths = erd_urdfs()
    except md.PackageNotFoundError:
        print("erd_survey: error: example-robot-data is not installed", file=sys.stderr)
        return 2
    if args.only:
        paths = [p for p in paths if p.stem in set(args.only)]
    rows = survey(paths)
    out = Path(args.out)
    try:
        write_csv(out / "survey.csv", COLUMNS, [[r[c] for c in COLUMNS] for r in rows])
        write_json(out / "survey.json", {"columns": COLUMNS, "rows": rows})
    except ToolkitError as exc:
        print(f"erd_survey: error: {exc}", file=sys.stderr)
        return 2
    print(markdown(rows))
    n_pin = sum(r["pinocchio_loads"] is True for r in rows)
    n_ok = sum(r["toolkit"] == "loaded" for r in rows)
    n_lock = sum(r["with_locks"].startswith("loaded") for r in rows)
    n_sim = sum(r["simulate"].startswith("yes") for r in rows)
    dishonest = [r["urdf"] for r in rows if r["pinocchio_loads"] is True and r["refusal_is_structural"] is False]
    reasons = {}
    for r in rows:
        if r["toolkit"] == "refused":
            key = _reason_kind(r["reason"])
            reasons[key] = reasons.get(key, 0) + 1
    print(
        f"\n{len(rows)} URDFs: Pinocchio loads {n_pin}, the model commands load {n_ok} as serial chains (and "
        f"{n_lock} more with their stated locks), the simulation {n_sim} (with the same locks); refusals by reason: "
        f"{reasons}; refusals of a model Pinocchio loads that are not structural: {len(dishonest)} {dishonest}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
