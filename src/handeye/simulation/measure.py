"""Measurement models of a simulated capture: what the robot reports and what PnP recovers.

A noise model for :func:`handeye.simulation.simulate_capture` has two methods, called in this
order with the same generator:

* ``measure_robot(T_base_flange, rng) -> T_base_flange_measured`` (N, 4, 4);
* ``measure_camera(T_cam_target, rng) -> CameraMeasurement`` (poses, visibility, RMSE).

:class:`handeye.simulation.NoiseModel` (Gaussian noise on both poses) is one; :class:`PnPNoise`
is the realistic one:

* robot: :class:`FlangeNoise` (a Gaussian twist on the flange pose, in the flange frame) or
  :class:`JointNoise` (joint angles through forward kinematics of a robot model: per-capture
  joint zero offsets, i.e. a miscalibrated kinematic model, plus per-view encoder noise; the
  errors of nearby poses are then correlated, as on a real arm);
* camera: a :class:`~handeye.simulation.camera.CameraModel` with distortion and image size, a
  :class:`~handeye.simulation.camera.SimBoard` chessboard whose corners are projected; a view is
  rejected (``visible`` False) when any corner or the printed outline leaves the image (with a
  margin) or lies behind the camera, or when the camera sees the back of the board; the kept
  corners get i.i.d. Gaussian pixel noise and the pose is recovered by
  :func:`handeye.vision.pnp.estimate_pose` (IPPE + Levenberg-Marquardt), so its error has the
  structure of a real one (depth and tilt dominated, correlated). With ``images=True`` each view
  is rendered instead (:func:`~handeye.simulation.render.render_view`: warped, distorted,
  blurred, noisy) and the corners are found by OpenCV's detector
  (:func:`handeye.vision.detect`); a failed detection rejects the view.

The intrinsics used by PnP are the true ones (a perfectly calibrated camera) unless
``K_error_px`` is set.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from handeye.errors import HandEyeError
from handeye.geometry.se3 import exp_se3
from handeye.kinematics import forward_kinematics, solve_ik
from handeye.simulation.camera import CameraModel, SimBoard

__all__ = ["CameraMeasurement", "FlangeNoise", "JointNoise", "PnPNoise", "perturb_pose"]


class CameraMeasurement(NamedTuple):
    """What the camera side of a capture yields.

    Attributes
    ----------
    T_cam_target : ndarray, shape (N, 4, 4)
        Recovered target poses in the camera, metres (NaN where not visible).
    visible : ndarray of bool, shape (N,)
        Whether the view was kept.
    reproj_rmse_px : ndarray, shape (N,)
        PnP reprojection RMSE per view, pixels (NaN where not available).
    """

    T_cam_target: NDArray[np.float64]
    visible: NDArray[np.bool_]
    reproj_rmse_px: NDArray[np.float64]


def perturb_pose(T: NDArray, rot_deg: float, trans_mm: float, rng) -> NDArray[np.float64]:
    """T (N, 4, 4) right-multiplied by exp of a Gaussian twist [omega, v] with per-axis standard
    deviations ``rot_deg`` (degrees) and ``trans_mm`` (millimetres): noise in T's own frame."""
    n = T.shape[0]
    xi = np.concatenate(
        [rng.normal(0, np.radians(rot_deg), (n, 3)), rng.normal(0, trans_mm * 1e-3, (n, 3))],
        axis=1,
    )
    return T @ exp_se3(xi)


@dataclass(frozen=True)
class FlangeNoise:
    """Gaussian flange-pose noise: per-axis standard deviations in the flange frame.

    Parameters
    ----------
    rot_deg : float
        Rotation noise, degrees per axis.
    trans_mm : float
        Translation noise, millimetres per axis.
    """

    rot_deg: float = 0.01
    trans_mm: float = 0.1

    def measure(self, T_base_flange: NDArray, rng: np.random.Generator) -> NDArray[np.float64]:
        """Reported flange poses (N, 4, 4), metres."""
        return perturb_pose(T_base_flange, self.rot_deg, self.trans_mm, rng)

    def scaled(self, factor: float) -> FlangeNoise:
        """The same model with every standard deviation times ``factor``."""
        return FlangeNoise(self.rot_deg * factor, self.trans_mm * factor)


@dataclass(frozen=True)
class JointNoise:
    """Robot noise in joint space, through the forward kinematics of a robot model.

    The true joint angles of each view are the inverse kinematics of the true flange pose (the
    solution nearest the previous view's, starting from ``q_seed``); the robot reports
    ``forward_kinematics(q + offset + e_i)`` with ``offset`` drawn once per capture (joint
    zero-offset error of the kinematic model, ``offset_deg`` per joint) and ``e_i`` drawn per
    view (encoder noise and backlash, ``encoder_deg`` per joint).

    Parameters
    ----------
    robot : str
        Registry name of the robot model (:func:`handeye.planning.get_robot`).
    encoder_deg : float
        Standard deviation of the per-view joint error, degrees.
    offset_deg : float
        Standard deviation of the per-capture joint offset, degrees.
    q_seed : tuple of float, optional
        Joint angles (radians) the first view's IK solution should be nearest.
    """

    robot: str = "ur5e"
    encoder_deg: float = 0.005
    offset_deg: float = 0.02
    q_seed: tuple[float, ...] | None = (0.0, -1.9, 1.9, -1.57, -1.57, 0.0)

    def joint_angles(self, T_base_flange: NDArray) -> NDArray[np.float64]:
        """True joint angles (N, n) of the flange poses, radians.

        Raises
        ------
        HandEyeError
            A pose the robot cannot reach (the message names the view).
        """
        q_prev = None if self.q_seed is None else np.asarray(self.q_seed, dtype=float)
        out = []
        for i, T in enumerate(T_base_flange):
            res = solve_ik(self.robot, T, q_seed=q_prev)
            if not res.reachable:
                raise HandEyeError(
                    f"JointNoise: view {i} is not reachable by {self.robot} ({res.reason}); "
                    "place the board (Y) within reach"
                )
            out.append(res.q)
            q_prev = res.q
        return np.array(out)

    def measure(self, T_base_flange: NDArray, rng: np.random.Generator) -> NDArray[np.float64]:
        """Reported flange poses (N, 4, 4), metres; see the class docstring."""
        q = self.joint_angles(T_base_flange)
        n, dof = q.shape
        offset = rng.normal(0.0, np.radians(self.offset_deg), dof)
        enc = rng.normal(0.0, np.radians(self.encoder_deg), (n, dof))
        return forward_kinematics(self.robot, q + offset + enc)

    def scaled(self, factor: float) -> JointNoise:
        """The same model with every standard deviation times ``factor``."""
        return JointNoise(
            self.robot, self.encoder_deg * factor, self.offset_deg * factor, self.q_seed
        )


@dataclass(frozen=True)
class PnPNoise:
    """Realistic capture noise: pixel noise on projected corners, pose by PnP; robot noise.

    Parameters
    ----------
    pixel_sigma_px : float
        Standard deviation of the corner position noise per image axis, pixels (0.1-0.3 px is
        typical of sub-pixel chessboard corners).
    camera : CameraModel
        True intrinsics, distortion and image size.
    board : SimBoard
        The chessboard.
    robot : FlangeNoise or JointNoise
        The robot's measurement model.
    margin_px : float
        Corners and the printed outline must lie this far inside the image.
    K_error_px : float
        If > 0, PnP uses intrinsics whose focal lengths and principal point are off by this
        much (a fixed, stated miscalibration: fx, fy +K_error_px, cx, cy -K_error_px / 2).
    images : bool
        Render each view and detect its corners with OpenCV instead of adding pixel noise.
    blur_px, image_noise : float
        Blur (pixels) and grey-level noise (0..255) of the rendered images.
    """

    pixel_sigma_px: float = 0.2
    camera: CameraModel = field(default_factory=CameraModel)
    board: SimBoard = field(default_factory=SimBoard)
    robot: FlangeNoise | JointNoise = field(default_factory=FlangeNoise)
    margin_px: float = 10.0
    K_error_px: float = 0.0
    images: bool = False
    blur_px: float = 0.8
    image_noise: float = 1.0

    def scaled(self, factor: float) -> PnPNoise:
        """The same model with the pixel and robot noise times ``factor`` (images unchanged)."""
        return PnPNoise(
            self.pixel_sigma_px * factor,
            self.camera,
            self.board,
            self.robot.scaled(factor),
            self.margin_px,
            self.K_error_px,
            self.images,
            self.blur_px,
            self.image_noise,
        )

    def describe(self) -> str:
        """One line stating the model."""
        r = self.robot
        robot = (
            f"flange {r.rot_deg:g} deg / {r.trans_mm:g} mm"
            if isinstance(r, FlangeNoise)
            else f"{r.robot} joints: offset {r.offset_deg:g} deg, encoder {r.encoder_deg:g} deg"
        )
        cam = self.camera
        cam_txt = (
            f"{cam.width_px}x{cam.height_px} px, f {cam.fx_px:g} px, k1 {cam.dist[0]:g}; "
            f"{self.board.rows}x{self.board.cols} corners of {1e3 * self.board.square_m:g} mm"
        )
        pix = (
            f"rendered images (blur {self.blur_px:g} px, grey noise {self.image_noise:g})"
            if self.images
            else f"pixel noise {self.pixel_sigma_px:g} px"
        )
        return f"PnP ({pix}; {cam_txt}); robot {robot}"

    def measure_robot(self, T_base_flange: NDArray, rng: np.random.Generator) -> NDArray:
        """Reported flange poses (N, 4, 4), metres."""
        return self.robot.measure(T_base_flange, rng)

    def project(self, T_cam_target: NDArray) -> tuple[NDArray, NDArray[np.bool_]]:
        """Ideal corners uv (N, M, 2), pixels, and whether each view sees the whole board (N,)."""
        P = self.board.target_points()
        O = self.board.outline_target()
        R, t = T_cam_target[:, :3, :3], T_cam_target[:, None, :3, 3]
        p = P @ np.swapaxes(R, 1, 2) + t
        o = O @ np.swapaxes(R, 1, 2) + t
        uv = self.camera.project(p)
        uv_o = self.camera.project(o)
        ok = np.all(p[..., 2] > 1e-3, axis=1) & np.all(o[..., 2] > 1e-3, axis=1)
        # The printed side faces the camera: the camera is on the target's +z side.
        ok &= np.einsum("ni,ni->n", R[:, :, 2], T_cam_target[:, :3, 3]) < 0
        ok &= np.all(self.camera.in_image(uv, self.margin_px), axis=1)
        ok &= np.all(self.camera.in_image(uv_o, self.margin_px), axis=1)
        return uv, ok

    def _pnp_K(self) -> NDArray:
        K = self.camera.K
        if self.K_error_px:
            K[0, 0] += self.K_error_px
            K[1, 1] += self.K_error_px
            K[0, 2] -= self.K_error_px / 2
            K[1, 2] -= self.K_error_px / 2
        return K

    def measure_camera(self, T_cam_target: NDArray, rng: np.random.Generator) -> CameraMeasurement:
        """PnP poses of the board (see the class docstring)."""
        from handeye.errors import DetectionError
        from handeye.vision.detect import Detection, detect
        from handeye.vision.pnp import estimate_pose

        n = T_cam_target.shape[0]
        uv, ok = self.project(T_cam_target)
        P = self.board.target_points()
        K, dist = self._pnp_K(), self.camera.dist_coeffs
        out = np.full((n, 4, 4), np.nan)
        rmse = np.full(n, np.nan)
        visible = ok.copy()
        chess = self.board.chessboard() if self.images else None
        ids = np.arange(P.shape[0])
        for i in np.flatnonzero(ok):
            if chess is not None:  # with images
                from handeye.simulation.render import render_view

                img = render_view(
                    self.board,
                    self.camera,
                    T_cam_target[i],
                    rng,
                    blur=self.blur_px,
                    noise_sigma=self.image_noise,
                )
                det = detect(img, chess, name=f"view {i}")
                if not det.success:
                    visible[i] = False
                    continue
                # The detector's ids index the board's corners; PnP in the target frame.
                det = Detection(
                    name=det.name,
                    success=True,
                    ids=det.ids,
                    uv=det.uv,
                    object_points=P[det.ids],
                    image_size=det.image_size,
                )
            else:
                noisy = uv[i] + rng.normal(0.0, self.pixel_sigma_px, uv[i].shape)
                det = Detection(
                    name=f"view {i}",
                    success=True,
                    ids=ids,
                    uv=noisy,
                    object_points=P,
                    image_size=self.camera.image_size,
                )
            try:
                est = estimate_pose(det, K, dist)
            except DetectionError:
                visible[i] = False
                continue
            out[i] = est.T_cam_target
            rmse[i] = est.reproj_rmse_px
        return CameraMeasurement(out, visible, rmse)
