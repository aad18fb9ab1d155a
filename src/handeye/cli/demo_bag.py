"""``handeye demo``'s second example: its simulated capture recorded as a ROS 2 bag, then
calibrated from the bag as ``handeye calibrate BAG`` would.

The robot moves through the capture's flange poses in a stop-and-go motion
(:func:`handeye.simulation.streams.stop_and_go`: :data:`DWELL_S` still at each view,
:data:`MOVE_S` between them), published on ``/tf`` at :data:`TF_HZ` as ``base_link -> link6``
(the reported poses, with the capture's robot noise) and ``link6 -> tool0`` on ``/tf_static``.
The camera publishes PNG-compressed images at :data:`CAMERA_HZ`: two frames at each stop (the
stop's rendered image of the native data set, one render shared by both) and one frame while
the robot moves, rendered at its true pose then; with camera_info. The bag's reader keeps one
still frame per stop.
"""

from __future__ import annotations

import dataclasses
import shlex
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from numpy.typing import NDArray

from handeye.setup import Setup

if TYPE_CHECKING:
    from handeye.cli.calibrate import CalibrateOptions

#: Seconds still at each view, and moving between neighbours.
DWELL_S = 0.5
MOVE_S = 0.25
#: Rates of the robot's tf and of the camera, Hz.
TF_HZ = 50.0
CAMERA_HZ = 4.0
#: The flange's last link, a fixed 0.1 m above the flange (a static tf link).
T_LINK6_TOOL0 = np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.1], [0, 0, 0, 1]])


def write_demo_bag(
    path: Path,
    setup: Setup,
    F_true: NDArray[np.float64],
    F_meas: NDArray[np.float64],
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    still_images: list[NDArray[np.uint8]],
    measure: Any,
    rng: np.random.Generator,
) -> Path:
    """Write the ROS 2 bag of the module docstring to ``path`` (a new folder)."""
    from handeye.geometry.se3 import invert
    from handeye.io.bag_write import BagContent, write_bag
    from handeye.simulation.render import render_view
    from handeye.simulation.streams import stop_and_go

    truth = stop_and_go(F_true, DWELL_S, MOVE_S)
    reported = stop_and_go(F_meas, DWELL_S, MOVE_S)
    t_tf = np.arange(0.0, truth.duration_s, 1.0 / TF_HZ)
    link6 = reported.pose_at(t_tf) @ invert(T_LINK6_TOOL0)
    content = BagContent(
        tf=[(float(t), "base_link", "link6", T) for t, T in zip(t_tf, link6, strict=True)],
        tf_static=[("link6", "tool0", T_LINK6_TOOL0)],
        camera={
            "K": measure.camera.K,
            "dist": measure.camera.dist_coeffs,
            "image_size": measure.camera.image_size,
        },
        compressed=True,
    )
    cycle = DWELL_S + MOVE_S
    period = 1.0 / CAMERA_HZ
    for t in np.arange(0.5 * period, truth.duration_s, period):
        i = int(t // cycle)
        if truth.is_still(np.array([t]))[0]:
            img = still_images[min(i, len(still_images) - 1)]
        else:
            H = setup.hand_poses(truth.pose_at(np.array([t])))[0]
            T_cam_target = invert(X) @ invert(H) @ Y
            img = render_view(
                measure.board,
                measure.camera,
                T_cam_target,
                rng,
                blur=measure.blur_px,
                noise_sigma=measure.image_noise,
            )
        content.images.append((float(t), img))
    return write_bag(path, content)


def calibrate_bag(
    bag: Path, target: dict[str, Any], setup: Setup, options: CalibrateOptions, folder: Path
) -> tuple[int, Path]:
    """``handeye calibrate BAG`` into ``folder / "from_bag"`` (printed as ``options.out``'s),
    without the held-out loop and the report to keep the demo quick. Returns the exit code
    and the written result.json."""
    from handeye.cli.calibrate import calibrate_and_write
    from handeye.io.bag import load_bag

    out = options.out
    sub = folder / "from_bag"
    inline = yaml.safe_dump(target, default_flow_style=True, width=10**6).strip()
    print(
        f"\n{setup}: the same capture as a ROS 2 bag ({_describe()}): {out / bag.name}\n"
        f"handeye calibrate {out / bag.name} --image-topic /camera/image_raw/compressed "
        f"--camera-info-topic /camera/camera_info --target {shlex.quote(inline)} "
        f"--flange-frame tool0 --setup {setup} --no-heldout --no-html --out "
        f"{out / 'from_bag'}\n"
    )
    dataset = load_bag(
        bag,
        base_frame="base_link",
        flange_frame="tool0",
        image_topic="/camera/image_raw/compressed",
        camera_info_topic="/camera/camera_info",
        target=target,
        setup=setup,
        image_dir=sub / "bag_images",
    )
    dataset = dataclasses.replace(dataset, source=out / bag.name)
    bag_options = dataclasses.replace(options, out=out / "from_bag", heldout=False, html=False)
    code = calibrate_and_write(dataset, bag_options, sub)
    return code, sub / "result.json"


def _describe() -> str:
    return (
        f"{DWELL_S} s still at each view, {MOVE_S} s between, tf at {TF_HZ:g} Hz, camera at "
        f"{CAMERA_HZ:g} Hz"
    )
