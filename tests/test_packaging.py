"""The installed package finds the bundled URDF from any working directory: from the source
tree (editable install) and from a built wheel (regular install)."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_editable_install_finds_urdf_from_elsewhere(tmp_path):
    res = subprocess.run(
        [sys.executable, "-c", "import toolkit; print(toolkit.bundled_urdf())"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    assert Path(res.stdout.strip()) == ROOT / "urdf" / "scorbot_er2_2dof.urdf"


def test_wheel_carries_urdf_and_finds_it(tmp_path):
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    wheel = next(tmp_path.glob("*.whl"))
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        assert "toolkit/_urdf/scorbot_er2_2dof.urdf" in names, f"URDF not in the wheel: {names}"
        z.extractall(tmp_path / "site")
    env = dict(os.environ, PYTHONPATH=str(tmp_path / "site"))
    res = subprocess.run(
        [sys.executable, "-c", "import toolkit; print(toolkit.bundled_urdf())"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    found = Path(res.stdout.strip())
    assert found == tmp_path / "site" / "toolkit" / "_urdf" / "scorbot_er2_2dof.urdf", found
    assert found.read_bytes() == (ROOT / "urdf" / "scorbot_er2_2dof.urdf").read_bytes()
