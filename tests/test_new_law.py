"""The README's example of a new law, copied as its one file into a copy of the package with no other
edit: it runs on both engines (the same record to 1e-12 rad), its parameters are scenario keys, and
a study grids one of them."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from toolkit.record import load_record

ROOT = Path(__file__).resolve().parents[1]


def _example() -> str:
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
    found = [b for b in blocks if b.startswith("# toolkit/controllers/satpd.py\n")]
    assert len(found) == 1, "the README holds one example law, a python block opening with its path"
    return found[0]


@pytest.fixture(scope="module")
def checkout(tmp_path_factory):
    """A copy of the package and its URDF with the README's law added (its kernels in the copy)."""
    dst = tmp_path_factory.mktemp("checkout")
    shutil.copytree(ROOT / "toolkit", dst / "toolkit", ignore=shutil.ignore_patterns("_generated", "__pycache__"))
    shutil.copytree(ROOT / "urdf", dst / "urdf")
    (dst / "toolkit" / "controllers" / "satpd.py").write_text(_example())
    return dst


def _scorbot(checkout, *args):
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    env.pop("SCORBOT_KERNEL_DIR", None)
    return subprocess.run(
        [sys.executable, "-m", "toolkit.cli", *args], cwd=checkout, env=env, capture_output=True, text=True, timeout=900
    )


def test_the_example_law_runs_on_both_engines(checkout):
    recs = []
    for engine in ("pinocchio", "kernels"):
        out = checkout / f"satpd-{engine}.npz"
        res = _scorbot(checkout, "simulate", "--controller", "satpd", "--duration", "1", "--engine", engine,
                       "--out", str(out))  # fmt: skip
        assert res.returncode in (0, 3), res.stderr
        recs.append(load_record(out))
    a, b = recs
    assert a.meta["controller"]["name"] == "satpd" and a.steps == b.steps, (a.meta["stop_reason"], b.steps)
    worst = float(np.abs(a.q - b.q).max())
    assert worst <= 1e-12, f"the two engines differ by {worst:.3g} rad"
    kp = a.meta["controller"]["parameters"]["kp"]
    assert kp["value"] == [300.0, 60.0] and kp["source"].startswith("choice"), kp


def test_the_example_law_has_scenario_keys_and_a_study(checkout):
    keys = _scorbot(checkout, "scenario", "--keys", "--controller", "satpd")
    assert keys.returncode == 0, keys.stderr
    assert "`controller.u_max` | N m | 2 values | [150.0, 40.0]" in keys.stdout, keys.stdout[-2000:]
    spec = checkout / "satpd.toml"
    spec.write_text(
        '[study]\nname = "satpd-kp"\nruns = 1\nseed = 1\n\n[base]\n"controller.name" = "satpd"\nduration = 0.5\n\n'
        '[grid]\n"controller.kp" = [[200.0, 40.0], [300.0, 60.0], [600.0, 120.0]]\n'
    )
    res = _scorbot(checkout, "study", "run", str(spec), "--out", str(checkout / "st"), "--json")
    assert res.returncode == 0, res.stderr
    import json

    out = json.loads(res.stdout)
    assert out["runs_done"] == 3 and out["runs_failed"] == 0, out
