"""toolkit/PAPER.md §14 lists every equation of the paper (1-41), where it is implemented and the
tests that check it: every equation appears once, every module and name it lists exists, every test
it lists is a test function of that file (so the table cannot silently rot)."""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SECTION = "## 14. Coverage: every equation, where it is implemented, what checks it"


def _rows() -> list[list[str]]:
    text = (ROOT / "toolkit" / "PAPER.md").read_text(encoding="utf-8")
    assert SECTION in text, f"PAPER.md has no section {SECTION!r}"
    sec = text[text.index(SECTION) :]
    nxt = sec.find("\n## ", 1)
    sec = sec if nxt < 0 else sec[:nxt]
    rows = [ln for ln in sec.splitlines() if re.match(r"\| \d+ \|", ln)]
    return [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in rows]


ROWS = _rows()


def _tests_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {n.name for n in tree.body if isinstance(n, ast.FunctionDef) and n.name.startswith("test")}


def test_every_equation_has_one_row_with_code_a_test_and_a_reference():
    eqs = [int(r[0]) for r in ROWS]
    assert sorted(eqs) == list(range(1, 42)), f"equations listed: {sorted(eqs)}"
    for r in ROWS:
        assert len(r) == 5, (
            f"eq. {r[0]}: {len(r)} columns, expected 5 (eq., what, implemented in, checked by, reference)"
        )
        assert re.findall(r"`toolkit/[^`]+\.py:[^`]+`", r[2]), f"eq. {r[0]}: no implementation listed"
        assert re.findall(r"`tests/[^`]+\.py::[^`]+`", r[3]), f"eq. {r[0]}: no test listed"
        assert r[4], f"eq. {r[0]}: no reference stated"


@pytest.mark.parametrize("row", ROWS, ids=[f"eq{r[0]}" for r in ROWS])
def test_listed_code_and_tests_exist(row):
    for ref in re.findall(r"`(toolkit/[^`]+\.py):([^`]+)`", row[2]):
        path, name = ref
        assert (ROOT / path).is_file(), f"eq. {row[0]}: {path} does not exist"
        mod = importlib.import_module(path[:-3].replace("/", "."))
        obj = mod
        for part in name.split("."):
            assert hasattr(obj, part), f"eq. {row[0]}: {path} has no {name}"
            obj = getattr(obj, part)
    for path, name in re.findall(r"`(tests/[^`]+\.py)::([^`]+)`", row[3]):
        assert (ROOT / path).is_file(), f"eq. {row[0]}: {path} does not exist"
        assert name in _tests_of(ROOT / path), f"eq. {row[0]}: {path} has no test {name}"
