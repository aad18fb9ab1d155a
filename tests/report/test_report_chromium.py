"""The HTML report renders in headless Chromium without console errors, and its 3-D view draws
and answers its controls (skipped without Chromium)."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from handeye.cli.main import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
#: Views of the demo capture whose report is rendered (few: each is detected twice, in the data
#: set and in the demo's bag).
VIEWS = 5

#: Appended to a copy of the report: works the 3-D view's controls as a user would (pick a view,
#: hide the per-view frames, drag, zoom) and writes what the viewer reported into the page.
_HARNESS = """<script>
(function () {
  var r = document.getElementById("scene3d"), out = [r.getAttribute("data-drawn")];
  var pick = r.querySelector("select[name=view]");
  pick.value = "1";
  pick.dispatchEvent(new Event("change"));
  out.push(r.getAttribute("data-highlight"));
  var frames = r.querySelector("input[name=frames]");
  frames.checked = false;
  frames.dispatchEvent(new Event("change"));
  out.push(r.getAttribute("data-drawn"));
  var c = r.querySelector("canvas");
  c.dispatchEvent(new PointerEvent("pointerdown", {clientX: 50, clientY: 50, pointerId: 7}));
  c.dispatchEvent(new PointerEvent("pointermove", {clientX: 140, clientY: 90, pointerId: 7}));
  c.dispatchEvent(new PointerEvent("pointerup", {pointerId: 7}));
  c.dispatchEvent(new WheelEvent("wheel", {deltaY: -200, cancelable: true}));
  r.querySelector("button[name=reset]").click();
  document.body.setAttribute("data-test", out.join(","));
})();
</script>"""


def _chromium(url: str, *flags: str) -> tuple[str, list[str]]:
    """Chromium's stdout and the console messages it logged, for ``url``."""
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run(
            [
                CHROMIUM,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
                f"--user-data-dir={profile}",
                "--enable-logging=stderr",
                "--v=0",
                *flags,
                url,
            ],
            capture_output=True,
            text=True,
            timeout=90,
        )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout, [line for line in proc.stderr.splitlines() if "CONSOLE" in line]


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (Debian package 'chromium')")
def test_report_renders_without_console_errors(tmp_path):
    """Headless Chromium screenshots the demo report with no console message; the 3-D view
    draws, highlights the view picked, draws fewer segments without the per-view frames, and
    takes a drag, a zoom and a reset without an error."""
    out = tmp_path / "demo"
    args = ["demo", "--out", str(out), "--quiet", "--setup", "eye_in_hand", "--views", str(VIEWS)]
    assert main(args) == 0
    report = out / "report.html"
    shot = tmp_path / "report.png"
    _, console = _chromium(
        report.resolve().as_uri(), "--window-size=1200,2000", f"--screenshot={shot}"
    )
    assert console == [], console
    assert shot.is_file() and shot.stat().st_size > 10_000
    assert Path(shot).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    probe = tmp_path / "probe.html"
    probe.write_text(
        report.read_text(encoding="utf-8").replace("</body>", _HARNESS + "</body>"),
        encoding="utf-8",
    )
    dom, console = _chromium(probe.resolve().as_uri(), "--window-size=1200,2000", "--dump-dom")
    assert console == [], console
    drawn, highlight, without_frames = re.search(r'data-test="([^"]*)"', dom).group(1).split(",")
    assert int(drawn) > VIEWS * 6 and highlight == "1" and 0 < int(without_frames) < int(drawn)
