"""The package's layers (pyproject.toml, [tool.importlinter]): nothing imports a layer above its own
and no two sibling modules import each other in a cycle, checked by import-linter's own command."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_layers_contract_and_no_cycles_hold():
    exe = Path(sys.executable).with_name("lint-imports")
    res = subprocess.run([str(exe)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]
    assert "Contracts: 2 kept, 0 broken." in res.stdout, res.stdout[-2000:]
