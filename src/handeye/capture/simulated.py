"""A simulated cell for the guided capture: a robot model (the built-in kinematics) that moves
in joint space at a set speed, a camera on its flange (eye-in-hand) or fixed in its base
(eye-to-hand), and the simulator's chessboard rendered as the camera sees it
(:func:`handeye.simulation.render.render_view`), so the whole capture loop runs without
hardware, with the true X and Y known.

Frames and units: ``X`` is ``T_flange_cam`` (eye-in-hand) or ``T_base_cam`` (eye-to-hand);
``Y`` is ``T_base_target`` or ``T_flange_target`` with the target in the planner's board frame
(origin at the board centre, z towards the camera; :class:`handeye.simulation.camera.SimBoard`'s
target frame); :attr:`SimulatedCell.Y_chessboard` is the same pose of the chessboard's own frame
(that of :class:`handeye.vision.targets.Chessboard`, what a calibration of the written data set
reports). Metres, radians; times in seconds.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.capture.sources import Frame, PoseSample
from handeye.errors import HandEyeError
from handeye.geometry.se3 import invert
from handeye.kinematics import forward_kinematics, get_robot
from handeye.planning.candidates import PoseRange, home_configuration
from handeye.planning.star_plan import default_plan_ground_truth
from handeye.setup import Setup
from handeye.simulation.camera import CameraModel, SimBoard
from handeye.simulation.measure import FlangeNoise

__all__ = ["SimulatedCell"]


class SimulatedCell:
    """A simulated robot and camera: a pose source, an image source and a :class:`Mover`.

    Parameters
    ----------
    setup : Setup or str
    robot : str or Robot
        Built-in model name (``"ur5e"``, ``"panda"``) or a robot model.
    rng : numpy.random.Generator
        Source of the robot's reported-pose noise (one draw per stop) and of the seed of the
        images' sensor noise (a stream per move, so that the data do not depend on timing).
    X, Y : array_like, shape (4, 4), optional
        The true hand-eye transform and board pose (module docstring), metres; default
        :func:`handeye.planning.default_plan_ground_truth`.
    speed_rad_s : float
        Joint speed of a move (every joint arrives together), radians per second; ``inf``
        moves at once.
    robot_noise : FlangeNoise, optional
        Noise of the reported flange pose, drawn once per stop (a robot reports the same pose
        while it stands); default 0.01 deg / 0.1 mm per axis.
    blur_px, image_noise : float
        Blur (pixels) and grey-level noise (0..255) of the rendered images.
    clock : callable
        Seconds, ``time.monotonic`` by default.
    """

    def __init__(
        self,
        setup: Setup | str = Setup.EYE_IN_HAND,
        robot="ur5e",
        *,
        rng: np.random.Generator,
        X: ArrayLike | None = None,
        Y: ArrayLike | None = None,
        speed_rad_s: float = 3.0,
        robot_noise: FlangeNoise | None = None,
        blur_px: float = 0.8,
        image_noise: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not speed_rad_s > 0:
            raise HandEyeError(f"speed_rad_s: expected a speed > 0, got {speed_rad_s}")
        self.setup = Setup.parse(setup)
        self.robot = get_robot(robot)
        X0, Y0 = default_plan_ground_truth(self.setup)
        self.X = np.asarray(X0 if X is None else X, float)
        self.Y = np.asarray(Y0 if Y is None else Y, float)
        self.camera = CameraModel()
        self.board = SimBoard()
        self.rng = rng
        self.speed = float(speed_rad_s)
        self.noise = robot_noise or FlangeNoise()
        self.blur_px, self.image_noise = float(blur_px), float(image_noise)
        self.clock = clock
        q0 = home_configuration(self.robot, self.X, self.Y, self.setup, PoseRange())
        if q0 is None:
            raise HandEyeError(f"simulation: {self.robot.name} cannot reach the overhead view")
        self._from = self._to = np.asarray(q0, float)
        self._t0 = self._t1 = clock()
        self._stop_noise: NDArray[np.float64] | None = None
        # The images' noise from a stream of their own, one per move: a run's data do not
        # depend on how many frames were rendered while the arm moved (the poll timing).
        self._image_seed = int(rng.integers(2**62))
        self._moves = 0
        self._image_key: tuple | None = None
        self._image: NDArray[np.uint8] | None = None

    @property
    def Y_chessboard(self) -> NDArray[np.float64]:
        """The true Y with the chessboard's own frame as the target frame (4, 4), metres."""
        return self.Y @ self.board.T_target_board  # the chessboard frame in the board frame

    def camera_dict(self) -> dict:
        """The simulated camera as a data set's camera mapping (``K``, ``dist``, ``image_size``;
        pixels)."""
        c = self.camera
        return {
            "K": c.K.tolist(),
            "dist": c.dist_coeffs.tolist(),
            "image_size": list(c.image_size),
        }

    def target_dict(self) -> dict:
        """The simulated chessboard as a data set's target mapping (metres)."""
        return self.board.chessboard().to_dict()

    def move_to(self, q: ArrayLike) -> None:
        """Start a joint move from where the arm is now to ``q`` (radians)."""
        q = np.asarray(q, float).reshape(self.robot.n_joints)
        now = self.clock()
        here = self.joints(now)
        self._from, self._to = here, q
        travel = float(np.max(np.abs(q - here))) if q.size else 0.0
        self._t0, self._t1 = now, now + (travel / self.speed if np.isfinite(self.speed) else 0.0)
        self._stop_noise = None
        self._moves += 1

    def joints(self, now: float | None = None) -> NDArray[np.float64]:
        """The arm's joint angles at ``now`` (default the clock's time), radians."""
        now = self.clock() if now is None else now
        if now >= self._t1:
            return self._to.copy()
        s = (now - self._t0) / (self._t1 - self._t0)
        return self._from + s * (self._to - self._from)

    def moving(self, now: float | None = None) -> bool:
        """Whether a move is under way."""
        return (self.clock() if now is None else now) < self._t1

    def true_flange(self, now: float | None = None) -> NDArray[np.float64]:
        """The true flange pose in the base (4, 4), metres."""
        return forward_kinematics(self.robot, self.joints(now))

    def T_cam_target(self, now: float | None = None) -> NDArray[np.float64]:
        """The true board pose in the camera (planner's board frame), metres."""
        F = self.true_flange(now)
        if self.setup == Setup.EYE_IN_HAND:
            return invert(F @ self.X) @ self.Y
        return invert(self.X) @ F @ self.Y

    def read(self) -> PoseSample:
        """The reported flange pose: the true one, with a noise drawn once per stop."""
        now = self.clock()
        F = self.true_flange(now)
        if self.moving(now):
            return PoseSample(F, self.joints(now), now)
        if self._stop_noise is None:
            self._stop_noise = self.noise.measure(F[None], self.rng)[0] @ invert(F)
        return PoseSample(self._stop_noise @ F, self.joints(now), now)

    def read_image(self) -> Frame:
        """The camera's image now: the board rendered at the true pose (one image per pose)."""
        from handeye.simulation.render import render_view

        now = self.clock()
        q = self.joints(now)
        key = tuple(np.round(q, 9))
        if key != self._image_key or self._image is None:
            rng = np.random.default_rng([self._image_seed, self._moves])
            self._image = render_view(
                self.board, self.camera, self.T_cam_target(now), rng,
                blur=self.blur_px, noise_sigma=self.image_noise,
            )  # fmt: skip
            self._image_key = key
        return Frame(self._image, now)

    def describe(self) -> str:
        return (
            f"simulated {self.robot.name}, {self.setup}, joint speed {self.speed:g} rad/s, "
            f"robot noise {self.noise.rot_deg:g} deg / {self.noise.trans_mm:g} mm"
        )

    def close(self) -> None:
        return None

    def image_source(self) -> SimulatedCamera:
        """This cell's camera as an image source."""
        return SimulatedCamera(self)


class SimulatedCamera:
    """The image source of a :class:`SimulatedCell` (``read()`` renders the current view)."""

    def __init__(self, cell: SimulatedCell) -> None:
        self.cell = cell

    def read(self) -> Frame:
        return self.cell.read_image()

    def describe(self) -> str:
        return f"simulated camera {self.cell.camera.width_px}x{self.cell.camera.height_px} px"

    def close(self) -> None:
        return None
