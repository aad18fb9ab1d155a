"""The HTML report drawn as a library call: self-contained, and the caller's matplotlib backend
is left as it was."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

from handeye.io.dataset import Dataset
from handeye.pipeline import run_pipeline
from handeye.report.html import write_html
from handeye.simulation import random_camera_poses, simulate_capture


def _pose_only_result():
    rng = np.random.default_rng(3)
    cap = simulate_capture(random_camera_poses(8, rng), rng)
    ds = Dataset(
        name="sim",
        setup=cap.setup,
        T_base_flange=cap.T_base_flange,
        T_cam_target=cap.T_cam_target,
        image_paths=None,
        view_names=[f"v{i}" for i in range(8)],
        camera=None,
        target=None,
        source=Path("sim"),
    )
    return run_pipeline(ds, heldout=False)


def test_report_keeps_the_callers_backend(tmp_path):
    """Writing a report draws its figures without switching matplotlib's backend."""
    before = matplotlib.get_backend()
    matplotlib.use("svg")
    try:
        path = write_html(_pose_only_result(), tmp_path / "report.html")
        assert matplotlib.get_backend() == "svg"
    finally:
        matplotlib.use(before)
    text = path.read_text(encoding="utf-8")
    assert text.count("data:image/png;base64,") >= 2 and 'src="http' not in text


def test_headline_states_x_its_uncertainty_and_the_verdict():
    """The headline gives X in mm, rpy deg and quaternion, each axis with its sigma, the 95 %
    bounds and the verdict with its reason, all from the run's own figures."""
    from handeye.report.html import headline_html

    r = _pose_only_result()
    text = headline_html(r)
    x_mm = 1e3 * r.X[:3, 3]
    assert f"{x_mm[0]:.2f} &plusmn; {r.uncertainty.sigma_trans_mm[0]:.2f}" in text
    assert f"within {r.uncertainty.trans_mm_95:.2f} mm" in text
    assert "quaternion (w, x, y, z)" in text and "rpy" in text
    assert "Verdict: <b" in text and r.verdict.level in text
