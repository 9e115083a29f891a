"""Headless Chromium for the replay's browser test and benchmark (Selenium + Debian's chromium and
chromium-driver; the flags of a sandboxed headless Chromium). Not part of the toolkit: test and benchmark tooling."""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--window-size=1280,800",
]


def find_browser() -> tuple[str, str] | None:
    """(chromium, chromedriver) paths, or None when either is missing."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    return (chromium, driver) if chromium and driver else None


def start(chromium: str, driver: str):
    """A Selenium Chrome driver on a fresh profile, browser console logs enabled."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    for flag in [*CHROMIUM_FLAGS, f"--user-data-dir={tempfile.mkdtemp(prefix='scorbot-chromium-')}"]:
        opts.add_argument(flag)
    opts.binary_location = chromium
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(driver), options=opts)
    # the page's viewport exactly 1280 x 800 (--window-size includes the window's frame)
    drv.execute_cdp_cmd(
        "Emulation.setDeviceMetricsOverride", {"width": 1280, "height": 800, "deviceScaleFactor": 1, "mobile": False}
    )
    return drv


def load_replay(drv, path: Path, timeout: float = 60.0) -> float:
    """Open an exported replay from disk; wait until its commands have run; return the load time [s]."""
    t0 = time.perf_counter()
    drv.get(Path(path).resolve().as_uri())
    while not drv.execute_script("return window.REPLAY_READY === true"):
        if time.perf_counter() - t0 > timeout:
            raise TimeoutError(f"replay not ready after {timeout} s")
        time.sleep(0.02)
    drv.execute_script("return new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    return time.perf_counter() - t0


def screenshot_at(drv, t: float):
    """Pause the animation, scrub to t [s], render, and return the screenshot as an RGB array."""
    import io

    import numpy as np
    from PIL import Image

    drv.execute_script("viewer.animator.pause(); viewer.animator.seek(arguments[0]); viewer.render();", t)
    drv.execute_script("return new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    return np.asarray(Image.open(io.BytesIO(drv.get_screenshot_as_png())).convert("RGB")).astype(int)
