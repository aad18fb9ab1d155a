"""The capture page in headless Chromium, on the simulated robot and camera: views captured by
clicking (and one by the space key) at the page's own suggestions, the predicted bounds falling
after each view, "calibrate", and the data set and result checked against the truth (skipped
without Chromium)."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from cdp import Browser

from handeye.capture import CaptureSession, SimulatedCell, Truth, open_store
from handeye.capture.server import CaptureServer
from handeye.geometry.se3 import pose_distance
from handeye.io import load_native
from handeye.io.result_file import load_result

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
#: Views captured through the page.
VIEWS = 6
#: X against the truth after calibrating: the default goal (1 mm / 0.1 deg at 95 %).
X_TOL_MM, X_TOL_DEG = 1.0, 0.1
#: Where to save the screenshot for docs/capture.md (unset: the test's folder).
SCREENSHOT = os.environ.get("HANDEYE_CAPTURE_SCREENSHOT")


def _click_until_captured(b: Browser, n: int, key: bool = False) -> None:
    """Press capture (the button, or the space key) until the data set holds ``n`` views (a
    frame taken while the arm still moves is refused: the user presses again)."""
    press = (
        "document.dispatchEvent(new KeyboardEvent('keydown', {key: ' '}))"
        if key
        else "document.getElementById('capture').click()"
    )
    end = time.monotonic() + 120
    views = "document.body.dataset.views"
    while b.evaluate(views) != str(n):
        assert time.monotonic() < end, b.evaluate("document.getElementById('message').textContent")
        b.wait_for("!document.getElementById('capture').disabled", 60)
        if b.evaluate(views) != str(n):  # the last press may have been answered meanwhile
            b.evaluate(press)
        time.sleep(0.8)
    b.wait_for("!document.getElementById('capture').disabled", 60)


def _move_to_first_suggestion(b: Browser) -> None:
    """Click the first suggestion's "move there" and wait for the server to say it moves."""
    b.wait_for("document.querySelector('button.move:not([disabled])') !== null", 60)
    b.evaluate("document.querySelector('button.move').click()")
    b.wait_for("document.getElementById('message').textContent === 'moving to suggestion 1'", 30)


def _bounds(b: Browser) -> tuple[str, str]:
    return tuple(
        b.evaluate(f"document.getElementById('{i}').textContent")
        for i in ("bound-rot", "bound-trans")
    )


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (Debian package 'chromium')")
def test_capture_page_guides_a_simulated_calibration(tmp_path):
    """Through the page alone: capture, move to the first suggestion, capture, ... 6 views;
    the 95 % bounds shown fall after every view from the 3rd; calibrate shows the verdict and
    X; the data set on disk holds the 6 views with the poses the session read; result.json's X
    is within the goal of the truth; the page raised no script error; without the token the
    page is refused."""
    cell = SimulatedCell(rng=np.random.default_rng(3))
    store = open_store(tmp_path / "cap", cell.setup, cell.camera_dict(), cell.target_dict())
    truth = Truth(cell.X, cell.Y_chessboard)
    session = CaptureSession(store, cell, cell.image_source(), mover=cell, truth=truth)
    server = CaptureServer(session).start()
    b = Browser(CHROMIUM)
    try:
        b.goto(f"http://127.0.0.1:{server.port}/")
        assert "forbidden" in b.evaluate("document.body.textContent")
        b.goto(server.url)
        b.wait_for("document.getElementById('status').className === 'ok'", 60)
        seen = []
        for n in range(1, VIEWS + 1):
            if n > 1:
                _move_to_first_suggestion(b)
            _click_until_captured(b, n, key=(n == 2))
            b.wait_for(
                f"document.getElementById('views-count').textContent.startsWith('{n} ')", 30
            )
            seen.append(_bounds(b))
        b.evaluate("document.getElementById('calibrate').click()")
        b.wait_for("document.body.dataset.calibrated === '1'", 300, period_s=1.0)
        verdict = b.evaluate("document.getElementById('verdict').textContent")
        truth_line = b.evaluate("document.getElementById('truth').textContent")
        links = b.evaluate("[...document.querySelectorAll('#files a')].map(a => a.textContent)")
        message = b.evaluate("document.getElementById('message').textContent")
        _move_to_first_suggestion(b)  # on to the next view, for the screenshot
        b.wait_for("document.getElementById('status').className === 'ok'", 60)
        shot = b.screenshot(Path(SCREENSHOT) if SCREENSHOT else tmp_path / "capture.png", 0.6)
        assert b.exceptions == [], b.exceptions
    finally:
        b.close()
        server.stop()
    assert [s == ("\u2014", "\u2014") for s in seen[:2]] == [True, True], seen
    rot, trans = np.array([[float(v) for v in s] for s in seen[2:]]).T
    assert np.all(np.diff(rot) < 0) and np.all(np.diff(trans) < 0), seen
    assert verdict.startswith("verdict: good"), verdict
    assert message.startswith("calibrated in ") and message.endswith(": good"), message
    assert truth_line.startswith("error against the simulation's truth: X "), truth_line
    assert "calibration/result.json" in links and "calibration/report.html" in links
    ds = load_native(store.folder)
    assert len(ds.image_paths) == VIEWS
    np.testing.assert_allclose(ds.T_base_flange, store.T_base_flange, atol=1e-9)
    result = load_result(store.folder / "calibration" / "result.json")
    ang, dist = pose_distance(result.X, cell.X)
    assert 1e3 * dist < X_TOL_MM and np.degrees(ang) < X_TOL_DEG
    summary = session.calibration
    assert summary is not None and json.loads(json.dumps(summary))["views_used"] == VIEWS
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000
    print("bounds after each view (deg, mm):", seen, "error:", summary["error"])
