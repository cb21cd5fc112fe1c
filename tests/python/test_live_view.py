"""The live view (`mission sitl --view`) in a real headless browser: Debian's Chromium,
driven by Playwright (``executable_path`` = the system browser; Playwright downloads
nothing).

The stack flies case1 at real time (airborne: the autopilot flies the scenario's profile
itself). The page must load with no console error and no page error, connect its
WebSocket, draw the vehicle and the payload and advance its plots; a payload kick
(``tools/perturb_payload.py``, the simulator's MAV_CMD_USER_1) must show in the page's swing
angle and move the drawn payload; the canvas pixels change. A screenshot is saved as
``out/test-artefacts/live_view.png``.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import conftest

from playwright.sync_api import sync_playwright  # tools/requirements.txt

#: The view's port for this test: SLUNG_VIEW_TEST_PORT, else 18900 moved as the suite's other
#: ports (SLUNG_E2E_PORT_OFFSET and the pytest-xdist worker's share, conftest.PORT_OFFSET).
VIEW_PORT = int(os.environ.get("SLUNG_VIEW_TEST_PORT", str(18900 + conftest.PORT_OFFSET)))
URL = f"http://127.0.0.1:{VIEW_PORT}/"
ARTEFACTS = conftest.REPO / "out" / "test-artefacts"
#: The flags that work for Chromium on these machines (root, no GPU, no network).
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--disable-dev-shm-usage"]


def chromium_path() -> str:
    path = os.environ.get("SLUNG_CHROMIUM") or shutil.which("chromium") \
        or shutil.which("chromium-browser")
    if not path:
        pytest.fail("Chromium not found: tools/test.sh installs Debian's `chromium` "
                    "(apt-get install chromium), or set SLUNG_CHROMIUM")
    return path


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    """`mission sitl --scenario case1 --view` at real time."""
    saved = {k: os.environ.get(k) for k in ("SLUNG_STACK", "SLUNG_SITL_ARGS")}
    os.environ["SLUNG_STACK"] = "mission"
    os.environ["SLUNG_SITL_ARGS"] = (f"--scenario case1 --view --view-port {VIEW_PORT} "
                                     "--no-ulog")
    st = conftest.Stack(tmp_path_factory.mktemp("sitl-view"))
    try:
        st.start()
        conftest._current_stack = st
        st.wait_ready()
    except BaseException:
        st.stop()
        raise
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    yield st
    st.stop()
    conftest._current_stack = None


@pytest.fixture(scope="module")
def browser_page(stack):
    errors: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium_path(), headless=True,
                                    args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.on("console", lambda m: errors.append(f"console.{m.type}: {m.text}")
                    if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
            page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url}"))
            page.goto(URL, wait_until="load", timeout=30_000)
            yield page, errors
        finally:
            browser.close()


def probe(page) -> dict:
    return json.loads(page.evaluate("JSON.stringify(window.slungView)"))


def canvas_hash(page, canvas_id: str) -> str:
    data = page.evaluate(f"document.getElementById('{canvas_id}').toDataURL('image/png')")
    return hashlib.sha256(base64.b64decode(data.split(",", 1)[1])).hexdigest()


def watch(page, seconds: float) -> list[dict]:
    out = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        out.append(probe(page))
        time.sleep(0.1)
    return out


def test_page_loads_connects_and_draws(browser_page):
    page, errors = browser_page
    page.wait_for_function("window.slungView && window.slungView.connected "
                           "&& window.slungView.samples > 25 && window.slungView.draws > 5",
                           timeout=30_000)
    p = probe(page)
    assert p["payloadPx"]["side"] and p["payloadPx"]["top"], p
    assert p["status"]["mode"], "mode shown"
    assert p["lastT"] > 0
    assert not errors, errors


def test_plots_advance(browser_page):
    page, errors = browser_page
    a = probe(page)
    side_a = canvas_hash(page, "plot-swing")
    time.sleep(2.0)
    b = probe(page)
    # Real time: about 2 s of simulated time later, ~60 more frames at 30 Hz
    assert b["plotEndT"] > a["plotEndT"] + 1.0, (a["plotEndT"], b["plotEndT"])
    assert b["frames"] > a["frames"] + 20, (a["frames"], b["frames"])
    assert canvas_hash(page, "plot-swing") != side_a, "the swing plot did not redraw"
    assert not errors, errors


def test_the_drawing_follows_a_payload_kick(browser_page, stack):
    page, errors = browser_page
    # Let case1's initial swing (30° release) die down first
    deadline = time.monotonic() + 40.0
    while time.monotonic() < deadline:
        if max(x["swingDeg"] or 0.0 for x in watch(page, 1.0)) < 3.0:
            break
    before = watch(page, 1.0)
    quiet_deg = max(x["swingDeg"] or 0.0 for x in before)
    quiet_px = [x["payloadPx"]["side"][0] for x in before]
    side_before = canvas_hash(page, "side")
    kick = subprocess.Popen(
        [sys.executable, str(conftest.TOOLS / "perturb_payload.py"), "--connect",
         conftest.GCS_URL, "--phi-rate", "1.2", "--observe", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=conftest.REPO)
    # Watch while the tool connects, kicks and watches, and 2 s more
    after = []
    deadline = time.monotonic() + 90.0
    while kick.poll() is None and time.monotonic() < deadline:
        after += watch(page, 0.5)
    after += watch(page, 2.0)
    out, _ = kick.communicate(timeout=10)
    assert kick.returncode == 0, out
    kicked_deg = max(x["swingDeg"] or 0.0 for x in after)
    kicked_px = [x["payloadPx"]["side"][0] for x in after]
    assert kicked_deg > quiet_deg + 5.0, f"swing {quiet_deg:.1f}° -> {kicked_deg:.1f}°"
    # The payload is drawn swinging: its horizontal pixel position sweeps far wider
    assert max(kicked_px) - min(kicked_px) > 3 * (max(quiet_px) - min(quiet_px)) + 10, \
        (quiet_px, kicked_px)
    assert canvas_hash(page, "side") != side_before
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    shot = ARTEFACTS / "live_view.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 20_000
    assert not errors, errors
