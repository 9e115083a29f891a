"""The exported replay in headless Chromium: no page errors, a non-blank WebGL canvas, the
animation lasting as long as the runs, and the arm moving between two scrubbed times."""

import sys
from pathlib import Path

import numpy as np
import pytest

from toolkit.controllers import BSMC, PDGravity
from toolkit.friction import LuGre
from toolkit.plant import Plant
from toolkit.replay import replay_html
from toolkit.scenario import PAPER_BSMC
from toolkit.simulate import simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "analyses"))
import _browser  # noqa: E402

BROWSER = _browser.find_browser()
pytestmark = pytest.mark.skipif(
    BROWSER is None, reason="no browser: Debian's chromium + chromium-driver could not be installed (see Makefile)"
)


@pytest.fixture(scope="module")
def driver():
    drv = _browser.start(*BROWSER)
    yield drv
    drv.quit()


@pytest.fixture(scope="module")
def runs(scorbot):
    pd = simulate(Plant(scorbot, LuGre()), PDGravity(scorbot), duration=2.0)
    import dataclasses

    from toolkit.params import Param

    thin = dataclasses.replace(PAPER_BSMC, varsigma=(Param(1.0, "1/s", "test"),) * 2)
    stopped = simulate(Plant(scorbot, LuGre()), BSMC(scorbot, thin), duration=3.0)  # stops at ~1.6 s
    assert not stopped.complete
    return {"pd": pd, "bsmc_thin": stopped}


def test_exported_replay_in_chromium(driver, runs, tmp_path):
    page, info = replay_html(runs, fps=30)
    path = tmp_path / "replay.html"
    path.write_text(page, encoding="utf-8")
    _browser.load_replay(driver, path)
    errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, f"page errors: {errors}"
    duration = driver.execute_script("return viewer.animator.duration")
    assert abs(duration - 2.0) < 1e-9, f"animation lasts {duration} s, the longest run 2.0 s"
    assert driver.execute_script("return document.querySelector('canvas') !== null")
    a = _browser.screenshot_at(driver, 0.05)
    b = _browser.screenshot_at(driver, 1.5)
    canvas = a[150:, :]  # below the legend
    assert len(np.unique(canvas.reshape(-1, 3), axis=0)) > 50, "WebGL canvas looks blank"
    changed = (np.abs(a - b).sum(axis=2) > 30).sum()
    assert changed > 200, f"only {changed} pixels changed between t = 0.05 s and 1.5 s: the arm did not move"
    legend = driver.execute_script("return document.getElementById('legend').innerText")
    assert "INCOMPLETE" in legend and "reached 1" in legend, legend


def test_replay_of_three_paper_runs_is_small(scorbot):
    """Three 10 s runs at 30 fps: <= 3 MB (issue 6)."""
    recs = {n: simulate(Plant(scorbot, None), PDGravity(scorbot), duration=10.0) for n in ("a", "b", "c")}
    page, info = replay_html(recs)
    size = len(page.encode("utf-8"))
    assert size <= 3e6, f"replay is {size / 1e6:.2f} MB"
    assert info.duration == 10.0
