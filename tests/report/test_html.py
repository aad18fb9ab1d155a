"""The HTML report as a whole: one self-contained file drawn without matplotlib, every view
named by its view name."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys

import pytest

from handeye.report.html import render_html, write_html

# Every test reads the pipeline's result (tests/report/conftest.py): an end-to-end run.
pytestmark = pytest.mark.slow

#: Writes a pose-only report and prints whether matplotlib was imported for it.
_NO_MATPLOTLIB = """
import sys
from pathlib import Path
import numpy as np
from handeye.io.dataset import Dataset
from handeye.pipeline import run_pipeline
from handeye.report.html import write_html
from handeye.simulation import random_camera_poses, simulate_capture
rng = np.random.default_rng(3)
cap = simulate_capture(random_camera_poses(8, rng), rng)
ds = Dataset(name="sim", setup=cap.setup, T_base_flange=cap.T_base_flange,
             T_cam_target=cap.T_cam_target, image_paths=None,
             view_names=[f"v{i}" for i in range(8)], camera=None, target=None, source=Path("sim"))
text = write_html(run_pipeline(ds, heldout=False, robust="none"), sys.argv[1]).read_text()
print(text.count("<svg "), "matplotlib" in sys.modules)
"""


def test_report_draws_its_figures_without_matplotlib(tmp_path):
    """Writing a report draws its figures as inline SVG and imports no matplotlib (its import
    alone cost more than the report's share of a run may, issue 23)."""
    out = subprocess.run(
        [sys.executable, "-c", _NO_MATPLOTLIB, str(tmp_path / "report.html")],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert int(out[0]) >= 2 and out[1] == "False"


def test_written_report_embeds_its_figures(tmp_path, bad_view_result):
    """The written file holds the residual and spread figures inline, as SVG."""
    text = write_html(bad_view_result, tmp_path / "report.html").read_text(encoding="utf-8")
    labels = re.findall(r'<svg [^>]*aria-label="([^"]*)"', text)
    assert labels[:2] == ["per-view residuals", "spread"]


def _stub_figs():
    return {"residuals": "<svg></svg>", "spread": "<svg></svg>", "convergence": None}


def test_report_loads_nothing_from_outside(bad_view_result):
    """Every src and href is inline data or a link inside the page; no http(s) address, no
    stylesheet link, no script file: the report works offline (its figures drawn)."""
    text = render_html(bad_view_result, views_html="")
    refs = re.findall(r"""\b(?:src|href)\s*=\s*["']?([^"'\s>]*)""", text, flags=re.I)
    assert refs and all(r.startswith(("data:", "#")) for r in refs), refs
    assert not re.search(r"https?://|<link\b|url\(|@import|\bfetch\(|XMLHttpRequest", text)
    assert len(re.findall(r"<script\b[^>]*\bsrc=", text)) == 0
    blob = re.search(r'<script type="application/json" id="scene3d-data">(.*?)</script>', text)
    assert json.loads(blob.group(1))["views"][0]["name"] == "v0"


def test_views_are_named_by_name_not_path(bad_view_result):
    """With image files under an absolute folder (suspects recorded by path, skipped views by
    file name), the report shows view names only: no path appears, the suspect is named."""
    r = bad_view_result
    folder = "/abs/capture/images"
    views = [dataclasses.replace(v, file=f"{folder}/{v.name}.png") for v in r.views]
    ds = dataclasses.replace(r.dataset, view_names=[f"{n}.png" for n in r.dataset.view_names])
    views = [dataclasses.replace(v, name=f"{v.name}.png") for v in views]
    r = dataclasses.replace(
        r,
        dataset=ds,
        views=views,
        suspects=[(v.file, v.suspect) for v in views if v.suspect],
        skipped=[("v12.png", "detection failed: no board")],
    )
    text = render_html(r, _stub_figs(), views_html="")
    assert folder not in text
    assert '<a href="#view-v4.png">v4.png</a>' in text
    assert "<td class=l>v12.png</td><td class=l>detection failed: no board</td>" in text
