"""Headless Chromium for the tests that look at pages (flags: see the env notes)."""

from __future__ import annotations

import base64
import io
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

CHROME_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run",
                "--enable-unsafe-swiftshader", "--window-size=900,650")


def _chrome():
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    binary = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if (binary is None or driver is None) and os.environ.get("MOTIONBASE_SKIP_BROWSER"):
        pytest.skip("no chromium / chromedriver and MOTIONBASE_SKIP_BROWSER is set")
    assert binary and driver, "chromium and chromium-driver are needed (apt-get install them)"
    opts = Options()
    for flag in CHROME_FLAGS:
        opts.add_argument(flag)
    profile = tempfile.mkdtemp(prefix="mb-chrome-")
    opts.add_argument(f"--user-data-dir={profile}")
    opts.binary_location = binary
    browser = webdriver.Chrome(options=opts, service=Service(driver))
    quit_browser = browser.quit

    def quit_and_clean() -> None:  # the profile directory goes with the browser (not left in /tmp)
        try:
            quit_browser()
        finally:
            shutil.rmtree(profile, ignore_errors=True)

    browser.quit = quit_and_clean
    return browser


def _frame(browser, t: float) -> np.ndarray:
    """The WebGL canvas as RGB pixels with the animation paused at time ``t``."""
    browser.execute_script(f"viewer.animator.pause(); viewer.animator.seek({t});")
    return _frame_now(browser)


def _frame_now(browser) -> np.ndarray:
    import matplotlib.image as mpimg

    url = browser.execute_script("return viewer.capture_image();")
    return mpimg.imread(io.BytesIO(base64.b64decode(url.split(",", 1)[1])), format="png")[..., :3]


def _open_animation(browser, page: Path) -> None:
    browser.get(page.as_uri())
    for _ in range(100):  # wait until the animation is loaded
        if browser.execute_script("return viewer.animator.actions.length") > 0:
            return
        time.sleep(0.1)
