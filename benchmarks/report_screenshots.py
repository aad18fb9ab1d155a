"""Screenshots of the HTML report behind docs/report.md, taken in headless Chromium.

Runs ``handeye demo`` and ``handeye calibrate`` on the shared ``ric_charuco`` set, renders each
report in headless Chromium (the Debian package), fails on any console message, and crops:

- docs/figures/report_demo.png: the demo report's top (verdict, X, notes, views that disagree);
- docs/figures/report_ric_charuco.png: the real set's top, down to its per-view residuals;
- docs/figures/report_scene3d.png: the real set's interactive 3-D view as it first draws.

Run from the repository root:  .venv/bin/python benchmarks/report_screenshots.py
Each PNG is reduced to a 256-colour palette to stay small (< 300 kB).
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from handeye.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
WIDTH = 1150

#: Writes each section's top (page pixels) into the page, for the crops.
_POSITIONS = """<script>
document.body.setAttribute("data-top", Array.from(document.querySelectorAll("h2")).map(
  function (h) { return h.textContent + "=" + Math.round(h.getBoundingClientRect().top); }
).join("|"));
</script>"""


def chromium(url: str, *flags: str) -> str:
    """Chromium's stdout for ``url``; raises if it fails or logs a console message."""
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        raise SystemExit("chromium is not installed (Debian package 'chromium')")
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run(
            [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--no-first-run", "--hide-scrollbars",
             f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0", *flags, url],
            capture_output=True, text=True, timeout=120, check=True,
        )  # fmt: skip
    console = [line for line in proc.stderr.splitlines() if "CONSOLE" in line]
    if console:
        raise SystemExit(f"{url}: console messages: {console}")
    return proc.stdout


def section_tops(report: Path) -> dict[str, int]:
    """The page position (CSS px) of each h2 of ``report`` at the screenshot width."""
    probe = report.with_name("probe.html")
    probe.write_text(report.read_text("utf-8").replace("</body>", _POSITIONS + "</body>"), "utf-8")
    dom = chromium(probe.as_uri(), f"--window-size={WIDTH},1000", "--dump-dom")
    pairs = re.search(r'data-top="([^"]*)"', dom).group(1).split("|")
    return {k: int(v) for k, v in (p.rsplit("=", 1) for p in pairs)}


def shoot(report: Path, out: Path, top: int, bottom: int, scale: float) -> None:
    """Crop page rows [top, bottom) of a screenshot of ``report`` into a palette PNG ``out``."""
    from PIL import Image

    full = report.with_suffix(".png")
    chromium(report.as_uri(), f"--window-size={WIDTH},{bottom}", f"--screenshot={full}")
    img = Image.open(full).convert("RGB").crop((0, top, WIDTH, bottom))
    img = img.resize((round(WIDTH * scale), round((bottom - top) * scale)), Image.LANCZOS)
    img.quantize(256).save(out, optimize=True)
    print(f"{out.relative_to(ROOT)}: {img.size[0]} x {img.size[1]} px, {out.stat().st_size} B")


def start_of(tops: dict[str, int], prefix: str) -> int:
    """The top of the first section whose title starts with ``prefix``."""
    return next(v for k, v in tops.items() if k.startswith(prefix))


def run(work: Path, dataset: Path) -> None:
    """The three screenshots, the reports written under ``work``."""
    demo, real = work / "demo", work / "ric_charuco"
    assert main(["demo", "--out", str(demo), "--quiet"]) == 0
    assert main(["calibrate", str(dataset), "--out", str(real), "--quiet"]) in (0, 3)
    tops = section_tops(demo / "report.html")
    shoot(demo / "report.html", FIGURES / "report_demo.png", 0, start_of(tops, "Per-view"), 0.8)
    tops = section_tops(real / "report.html")
    end = start_of(tops, "Frames in 3-D")
    shoot(real / "report.html", FIGURES / "report_ric_charuco.png", 0, end, 0.7)
    shoot(real / "report.html", FIGURES / "report_scene3d.png", end, start_of(tops, "Spread"), 0.8)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", type=Path, default=ROOT.parent / "shared/datasets/ric_charuco")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run(Path(tmp), args.dataset)
