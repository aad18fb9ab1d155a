"""Kalibr's AprilGrid as Kalibr defines it: the print of ``kalibr_create_target_pdf`` (tag ids,
spacing, the two border bits, the corner squares), the target points of Kalibr's
``GridCalibrationTargetAprilgrid`` (ids and positions), and detection of a rendered print."""

from __future__ import annotations

import cv2
import numpy as np
from render import centred_pose

from handeye.simulation.render import PX_PER_M, render_target, target_texture
from handeye.vision import detect, estimate_pose, project_points, target_from_dict

KALIBR = target_from_dict(
    {"type": "aprilgrid", "rows": 3, "cols": 4, "tag_m": 0.03, "spacing": 0.3}
)


def _kalibr_point(grid_index: int, cols: int, size: float, spacing: float) -> np.ndarray:
    """Kalibr's target point ``grid_index`` (createGridPoints: a 2 rows x 2 cols grid of corners
    per tag, row 0 at the bottom), metres, in Kalibr's frame."""
    r, c = divmod(grid_index, 2 * cols)
    x = (c // 2) * (1 + spacing) * size + (c % 2) * size
    y = (r // 2) * (1 + spacing) * size + (r % 2) * size
    return np.array([x, y, 0.0])


def test_points_are_kalibrs_target_points():
    """Each detected corner (tag id, OpenCV corner) lands on the Kalibr target point that
    Kalibr's computeObservation assigns to it, once mapped to Kalibr's frame."""
    cols, size, spacing = KALIBR.cols, 0.03, 0.3
    P = KALIBR.object_points()
    T = KALIBR.T_kalibr_target()
    for tag in range(KALIBR.rows * KALIBR.cols):
        base = (tag // cols) * cols * 4 + (tag % cols) * 2
        # Kalibr's corners bottom-left, bottom-right, top-right, top-left are base, base + 1,
        # base + 2 cols + 1, base + 2 cols; OpenCV reads Kalibr's (half-turned) tag starting
        # at the print's bottom-right corner, then bottom-left, top-left, top-right.
        kalibr = [base + 1, base, base + 2 * cols, base + 2 * cols + 1]
        for corner, index in enumerate(kalibr):
            p = T[:3, :3] @ P[4 * tag + corner] + T[:3, 3]
            np.testing.assert_allclose(p, _kalibr_point(index, cols, size, spacing), atol=1e-12)


def _kalibr_print(px_per_m: float) -> np.ndarray:
    """The print as kalibr_create_target_pdf draws it, page coordinates y up (tag id
    ``cols * y + x`` at ``(x, y) * (1 + spacing) * size``), rasterised with one gap of margin;
    drawn here independently of the renderer."""
    size, gap = 0.03, 0.009
    m, g = round(size * px_per_m), round(gap * px_per_m)
    margin = round(max(gap, 0.25 * size) * px_per_m)
    W = KALIBR.cols * m + (KALIBR.cols - 1) * g + 2 * margin
    H = KALIBR.rows * m + (KALIBR.rows - 1) * g + 2 * margin
    page = np.full((H, W), 255, np.uint8)
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)

    for y in range(KALIBR.rows):
        for x in range(KALIBR.cols):
            x0, y0 = margin + x * (m + g), margin + y * (m + g)
            for cx, cy in ((x0 - g, y0 - g), (x0 + m, y0 - g), (x0 + m, y0 + m), (x0 - g, y0 + m)):
                page[H - cy - g : H - cy, cx : cx + g] = 0
            tag = cv2.aruco.generateImageMarker(d, KALIBR.cols * y + x, m, borderBits=2)
            page[H - y0 - m : H - y0, x0 : x0 + m] = np.rot90(tag, 2)
    return page


def test_renderer_draws_the_print_as_kalibr_does():
    """The simulator's texture of the Kalibr layout equals the print drawn from Kalibr's
    generator rules, pixel for pixel."""
    tex, _ = target_texture(KALIBR, PX_PER_M)
    np.testing.assert_array_equal(tex, _kalibr_print(PX_PER_M))


def test_rendered_print_gives_every_tag_at_its_kalibr_position(K_synth):
    """A rendered Kalibr print is detected with every tag id, each corner near its true
    projection, and PnP recovers the pose."""
    T = centred_pose(KALIBR, 20, -10, 15, 0.5)
    d = detect(render_target(KALIBR, T, K_synth, (800, 600), 0.7), KALIBR)
    assert d.success, d.reason
    assert sorted(d.ids) == list(range(KALIBR.n_points))
    err = np.linalg.norm(d.uv - project_points(T, d.object_points, K_synth), axis=1)
    assert np.median(err) < 0.3 and err.max() < 1.0
    pose = estimate_pose(d, K_synth).T_cam_target
    assert np.linalg.norm(pose[:3, 3] - T[:3, 3]) < 2e-3
