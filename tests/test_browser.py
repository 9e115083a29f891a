"""The report page and its replay in headless Chromium, driven as a person would: the findings come
first with a verdict per claim, every link resolves to a file that exists, dragging the replay's
time slider moves the arms and the plot's cursor, and play advances the time. The results tree is
made from short runs of the analyses (as in test_analyses_smoke.py), so the module takes < ~60 s."""

import copy
import io
import sys
import time
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "analyses"))
import _browser  # noqa: E402
import _report_claims  # noqa: E402

from toolkit.record import RunRecord, load_record  # noqa: E402
from toolkit.replay import replay_html  # noqa: E402

BROWSER = _browser.find_browser()
pytestmark = pytest.mark.skipif(
    BROWSER is None, reason="no browser: Debian's chromium + chromium-driver could not be installed (see Makefile)"
)
RUN_S = 1.0  # s: the reproduction's runs (the audit's variants run half of it)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    import audit
    import coupling
    import model_check
    import report
    import reproduce_paper

    r = tmp_path_factory.mktemp("results")
    assert model_check.main(["--states", "200", "--out", str(r / "model_check")]) == 0
    assert coupling.main(["--out", str(r / "coupling"), "--duration", "1", "--grid", "3"]) == 0
    assert reproduce_paper.main(["--out", str(r / "reproduction"), "--duration", str(RUN_S)]) == 0
    assert audit.main(["--reproduction", str(r / "reproduction"), "--out", str(r / "audit"), "--duration", "0.5"]) == 0
    study = r / "robustness" / "demo"  # a study folder the report has never heard of
    study.mkdir(parents=True)
    (study / "summary.json").write_text('{"title": "demo study", "runs": 3}')
    (study / "store").mkdir()
    (study / "store" / "study.json").write_text('{"store_version": 1, "name": "demo-store", "runs_total": 3}')
    assert report.main(["--results", str(r)]) == 0
    return r


@pytest.fixture(scope="module")
def driver():
    drv = _browser.start(*BROWSER)
    yield drv
    drv.quit()


def _severe(drv):
    return [e for e in drv.get_log("browser") if e["level"] == "SEVERE"]


def _shot(drv, element=None):
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(drv.get_screenshot_as_png())).convert("RGB")).astype(int)
    if element is None:
        return img
    r = element.rect
    return img[int(r["y"]) : int(r["y"] + r["height"]), int(r["x"]) : int(r["x"] + r["width"])]


def test_report_opens_on_the_findings_with_a_verdict_per_claim(driver, results):
    from selenium.webdriver.common.by import By

    driver.get((results / "index.html").as_uri())
    assert not _severe(driver), f"page errors: {_severe(driver)}"
    h2 = [e.text for e in driver.find_elements(By.TAG_NAME, "h2")]
    assert h2 and h2[0] == "Findings", f"the page must open on the findings, its sections are {h2}"
    summary = driver.find_element(By.ID, "summary").text
    assert "claims checked" in summary, summary[:300]
    rows = [
        r
        for r in driver.find_elements(By.CSS_SELECTOR, "#summary table.claims tr")
        if r.find_elements(By.TAG_NAME, "td")
    ]
    heads = [h.text for h in driver.find_elements(By.CSS_SELECTOR, "#summary table.claims th")]
    NUMBERS = next(i for i, h in enumerate(heads) if h.startswith("numbers"))
    assert len(rows) >= 8, f"only {len(rows)} claims on the page"
    first = driver.find_element(By.CSS_SELECTOR, "#summary h3").text
    assert first.startswith("The paper's claims"), f"the paper's own claims must come first, not {first!r}"
    for row in rows:
        verdicts = [v.text for v in row.find_elements(By.CSS_SELECTOR, ".verdict")]
        assert verdicts, f"claim without a verdict: {row.text[:120]!r}"
        for v in verdicts:
            assert v.startswith(_report_claims.VERDICTS), f"unknown verdict {v!r} in {row.text[:80]!r}"
        cells = row.find_elements(By.TAG_NAME, "td")
        number = cells[NUMBERS].text  # the column "numbers against the rule"
        assert number.strip(), f"nothing decides {row.text[:80]!r}"
        if "audit item" not in row.text:  # the paper's claims on its experiment: decided by numbers
            assert any(ch.isdigit() for ch in number), f"no deciding number for {row.text[:80]!r}"
        anchor = row.find_element(By.TAG_NAME, "a").get_attribute("href").split("#", 1)[1]
        assert driver.find_elements(By.ID, anchor), f"claim links to #{anchor}, which is not on the page"
    texts = " ".join(r.text for r in rows)
    assert "BSMC keeps every tracking error inside" in texts, texts[:500]
    classified = sum(
        _report_claims.verdict_class(v.text) != "stated"
        for v in driver.find_elements(By.CSS_SELECTOR, "#summary .verdict")
    )
    assert classified >= 8, f"only {classified} claims have a computed verdict"
    for section in ("reproduction", "replay", "audit", "parameters", "model-check", "coupling", "study-robustness"):
        assert driver.find_elements(By.ID, section), f"section #{section} missing"
    study = driver.find_element(By.ID, "study-robustness").text
    assert "demo study" in study and "demo-store" in study, f"a study folder the report did not know: {study[:300]}"
    footer = driver.find_element(By.TAG_NAME, "footer").text
    for word in ("git commit", "Python", "Pinocchio", "numpy", "meshcat", "report.py"):
        assert word in footer, f"{word!r} missing from the footer: {footer}"


def test_every_link_on_the_page_resolves(driver, results):
    driver.get((results / "index.html").as_uri())
    urls = driver.execute_script(
        "return [...document.querySelectorAll('a[href]')].map(a => a.href)"
        ".concat([...document.querySelectorAll('img[src], iframe[src]')].map(e => e.src))"
    )
    assert len(urls) > 40, f"only {len(urls)} links: tables should link their files"
    ids = set(driver.execute_script("return [...document.querySelectorAll('[id]')].map(e => e.id)"))
    bad = []
    for url in urls:
        u = urlparse(url)
        if u.scheme != "file":
            bad.append(f"{url} (not a local file)")
        elif not Path(unquote(u.path)).is_file():
            bad.append(f"{url} (no such file)")
        elif u.fragment and Path(unquote(u.path)) == results / "index.html" and u.fragment not in ids:
            bad.append(f"{url} (no such anchor)")
    assert not bad, "links that do not resolve:\n" + "\n".join(bad[:20])
    for rel in ("reproduction/metrics.json", "audit/audit.json", "replay/replay.html", "coupling/bounds.json"):
        assert any(url.endswith(rel) for url in urls), f"{rel} is not linked from the page"


def _drag(driver, slider, fraction):
    """Drag the slider's thumb from the left end to ``fraction`` of its width, as a mouse would."""
    from selenium.webdriver.common.action_chains import ActionChains

    w = slider.rect["width"]
    thumb = -w / 2 + 8 + float(slider.get_attribute("value")) / float(slider.get_attribute("max")) * (w - 16)
    target = -w / 2 + 8 + fraction * (w - 16)
    ActionChains(driver).move_to_element_with_offset(slider, int(thumb), 0).click_and_hold().move_by_offset(
        int(target - thumb), 0
    ).release().perform()
    driver.execute_script("return new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")


def test_replay_slider_scrubs_arms_and_cursor_and_play_advances(driver, results):
    from selenium.webdriver.common.by import By

    _browser.load_replay(driver, results / "replay" / "replay.html")  # (load time: the next test)
    assert not _severe(driver), f"page errors: {_severe(driver)}"
    duration = driver.execute_script("return viewer.animator.duration")
    assert abs(duration - RUN_S) < 1e-9, f"animation lasts {duration} s, the runs {RUN_S} s"
    slider = driver.find_element(By.ID, "time")
    pane = driver.find_element(By.ID, "meshcat-pane")
    cursor = driver.find_element(By.ID, "cursor-0")
    assert driver.find_element(By.ID, "play").is_displayed() and slider.is_displayed()
    states = []
    for fraction in (0.05, 0.9):
        _drag(driver, slider, fraction)
        t = driver.execute_script("return REPLAY.time()")
        assert abs(t - fraction * duration) < 0.1 * duration, f"dragged to {fraction:.0%}, the page shows t = {t} s"
        anim_t = driver.execute_script("return Math.max(...viewer.animator.actions.map(a => a.time))")
        assert abs(anim_t - t) < 1e-6, f"the arms show t = {anim_t} s, the slider {t} s"
        states.append((t, float(cursor.get_attribute("x1")), _shot(driver, pane)))
    (t1, x1, a), (t2, x2, b) = states
    assert len(np.unique(a.reshape(-1, 3), axis=0)) > 50, "the 3-D canvas looks blank"
    changed = int((np.abs(a - b).sum(axis=2) > 30).sum())
    assert changed > 200, f"only {changed} pixels of the 3-D view changed between t = {t1:.2f} and {t2:.2f} s"
    assert x2 > x1 + 50, f"the plot cursor did not follow the slider: x = {x1} then {x2}"
    driver.execute_script("REPLAY.seek(0)")
    driver.find_element(By.ID, "play").click()
    t0, t_play = time.perf_counter(), 0.0
    while t_play <= 0.1 and time.perf_counter() - t0 < 5.0:  # a loaded machine draws few frames
        time.sleep(0.1)
        t_play = driver.execute_script("return REPLAY.time()")
    wall = time.perf_counter() - t0
    assert 0.1 < t_play <= wall + 0.1, f"play: t = {t_play} s after {wall:.2f} s of wall time (speed 1x)"
    assert "Pause" in driver.find_element(By.ID, "play").text
    driver.find_element(By.ID, "play").click()
    t_stop = driver.execute_script("return REPLAY.time()")
    time.sleep(0.2)
    assert driver.execute_script("return REPLAY.time()") == t_stop, "pause did not stop the time"
    assert float(slider.get_attribute("value")) == pytest.approx(t_stop, abs=1.0 / 30), "slider does not show t"
    readout = driver.find_element(By.ID, "readout").text
    assert "ξ1" in readout and "bsmc" in readout, readout


def _long(rec: RunRecord, duration: float, name: str) -> RunRecord:
    """A synthetic record of ``duration`` s at 1 kHz with the short record's meta (replay size only)."""
    t = np.arange(0.0, duration + 5e-4, 1e-3)
    qd = 0.1 * np.sin(2.5132 * t)[:, None] * np.ones(2)
    q = qd + 0.01 * np.exp(-t)[:, None] * np.array([1.0, -1.0])
    z = np.zeros_like(q)
    u = np.zeros((len(t) - 1, 2))
    meta = copy.deepcopy(rec.meta) | {"duration": duration, "complete": True}
    meta["controller"] = dict(meta.get("controller", {}), name=name)
    return RunRecord(t, q, z, z, qd, z, z, u, u, {}, meta)


def test_replay_of_three_long_runs_is_small_and_fast_and_says_what_stopped(driver, results, tmp_path):
    bsmc = load_record(results / "reproduction" / "runs" / "bsmc.npz")
    recs = {n: _long(bsmc, 10.0, n) for n in ("a", "b", "c")}
    k = int(0.6 * len(bsmc.t))
    stopped = RunRecord(
        bsmc.t[:k],
        bsmc.q[:k],
        bsmc.dq[:k],
        bsmc.z[:k],
        bsmc.q_des[:k],
        bsmc.dq_des[:k],
        bsmc.ddq_des[:k],
        bsmc.u[: k - 1],
        bsmc.tau_dist[: k - 1],
        {},
        copy.deepcopy(bsmc.meta) | {"complete": False, "stop_reason": "|xi_1| reached 1"},
    )
    page, info = replay_html({**recs, "stopped": stopped})
    size = len(page.encode("utf-8"))
    assert size <= 3e6, f"replay of three 10 s runs (and a short one) is {size / 1e6:.2f} MB"
    assert info.duration == 10.0 and info.mode == "xi"
    path = tmp_path / "replay.html"
    path.write_text(page, encoding="utf-8")
    # best of two loads: the page's own cost (the machine is shared; the benchmark reports the median)
    load = min(_browser.load_replay(driver, path) for _ in range(2))
    assert load < 5.0, f"three 10 s runs took {load:.2f} s to open (best of two)"
    assert not _severe(driver), f"page errors: {_severe(driver)}"
    legend = driver.execute_script("return document.getElementById('legend').innerText")
    assert "INCOMPLETE" in legend and "reached 1" in legend, legend

    blind = copy.deepcopy(bsmc)  # a record that says nothing about a funnel: the plot falls back to e
    for key in ("funnel", "scenario"):
        blind.meta.pop(key, None)
    blind.meta.get("controller", {}).get("parameters", {}).pop("funnel", None)
    blind.signals.pop("rho", None)
    page, info = replay_html({"blind": blind})
    assert info.mode == "e" and "No funnel is known for blind" in page
