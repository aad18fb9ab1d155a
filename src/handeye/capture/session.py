"""A guided capture session: live frames checked, views captured into the data set at once,
the prediction and suggestions after each view, and the calibration when the goal is met.

Every action of the web page is a method here, for scripts: :meth:`CaptureSession.poll` (read
the sources once, check the frame), :meth:`CaptureSession.capture`,
:meth:`CaptureSession.move_to_suggestion` (a source that can move the robot: the simulated
cell), :meth:`CaptureSession.calibrate` and :meth:`CaptureSession.state` (everything the page
shows, as plain JSON-ready values). The methods hold one lock, so the page's threads and a
script may call them at once.

Frames and units: flange poses ``T_base_flange`` in the robot base, board poses
``T_cam_target`` in the camera (target description's frame), metres, radians; the state's
numbers in millimetres and degrees as their names say.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from handeye.capture.calibrate import Truth
from handeye.capture.guidance import Goal, Guidance, PlanOptions, guidance
from handeye.capture.quality import FrameCheck, FrameLimits, Stillness, check_frame
from handeye.capture.sources import Frame, ImageSource, PoseSample, PoseSource
from handeye.capture.store import CaptureStore
from handeye.errors import HandEyeError

__all__ = ["CaptureRefused", "CaptureSession", "LiveFrame", "Truth"]

#: A view closer than this to one already captured (mm, deg) is refused as a duplicate.
DUPLICATE_MM, DUPLICATE_DEG = 2.0, 1.0


class CaptureRefused(HandEyeError):
    """The frame cannot be captured now; the message says why."""


@dataclass(frozen=True, eq=False)
class LiveFrame:
    """One poll of the sources: the pose sample, the frame, its check, and the view name when
    the poll captured it (``auto_capture``)."""

    pose: PoseSample
    frame: Frame
    check: FrameCheck
    added: str | None = None


@dataclass
class _History:
    """The prediction after each view (for the page's chart and the tests)."""

    n_views: list[int] = field(default_factory=list)
    rot_deg_95: list[float] = field(default_factory=list)
    trans_mm_95: list[float] = field(default_factory=list)
    sigma_rot_deg: list[list[float]] = field(default_factory=list)
    sigma_trans_mm: list[list[float]] = field(default_factory=list)


class CaptureSession:
    """The capture loop's state and actions (module docstring).

    Parameters
    ----------
    store : CaptureStore
        Where views are written (:func:`handeye.capture.open_store`).
    poses : PoseSource
    images : ImageSource
    limits : FrameLimits, optional
    goal : Goal, optional
    plan : PlanOptions, optional
    mover : Mover, optional
        A robot the session may command (the simulated cell).
    truth : Truth, optional
        The true X and Y (simulation): the calibration is compared with it.
    auto_capture : bool
        Capture by itself when a usable frame stands still at a new pose.
    seed : int
        Seed of the calibration's stochastic steps.
    """

    def __init__(
        self,
        store: CaptureStore,
        poses: PoseSource,
        images: ImageSource,
        *,
        limits: FrameLimits | None = None,
        goal: Goal | None = None,
        plan: PlanOptions | None = None,
        mover=None,
        truth: Truth | None = None,
        auto_capture: bool = False,
        seed: int = 0,
    ) -> None:
        from handeye.pipeline.detection import target_from_dataset
        from handeye.planning.next_view import camera_model_from_dict

        self.store, self.poses, self.images = store, poses, images
        self.limits = limits or FrameLimits()
        self.goal = goal or Goal()
        self.plan = plan or PlanOptions()
        self.mover, self.truth = mover, truth
        self.auto_capture, self.seed = auto_capture, seed
        self.target = target_from_dataset(store.target)
        self.camera = camera_model_from_dict(store.camera)
        self.K = self.camera.K
        self.dist = self.camera.dist_coeffs
        self._lock = threading.RLock()
        self._still = Stillness(self.limits)
        self._last: LiveFrame | None = None
        self._previous_uv: NDArray | None = None
        self.T_cam_target: list[NDArray[np.float64]] = []
        self.history = _History()
        self.guidance: Guidance | None = None
        self.calibration: dict | None = None
        self.calibrating = False
        self.message = ""
        if len(store):
            self._redetect()

    # -- live frames ------------------------------------------------------------------------

    def poll(self) -> LiveFrame:
        """Read the pose and the image once and check the frame (and capture it when
        ``auto_capture`` and it is usable at a new pose)."""
        with self._lock:
            sample = self.poses.read()
            frame = self.images.read()
            still = self._still.update(sample.T_base_flange, sample.stamp)
            check = check_frame(
                frame.image, self.target, self.K, self.dist, self.limits,
                still_for_s=still, previous_uv=self._previous_uv,
            )  # fmt: skip
            check = self._size_checked(check)
            self._previous_uv = check.uv if len(check.uv) else None
            self._last = LiveFrame(sample, frame, check)
            if self.auto_capture and check.usable and self._duplicate(sample) is None:
                self._last = LiveFrame(sample, frame, check, self._add(self._last))
            return self._last

    def _size_checked(self, check: FrameCheck) -> FrameCheck:
        """The check, unusable when the image is not the size the intrinsics are for."""
        import dataclasses

        size = self.camera.image_size
        if tuple(check.image_size) == tuple(size):
            return check
        why = (f"image is {check.image_size[0]}x{check.image_size[1]} px, the camera's "
               f"intrinsics are for {size[0]}x{size[1]} px")  # fmt: skip
        return dataclasses.replace(check, usable=False, reasons=[why, *check.reasons])

    def latest(self) -> LiveFrame | None:
        """The last poll's frame (None before the first)."""
        return self._last

    def duplicate_of(self, sample: PoseSample) -> str | None:
        """The view taken where the robot stands in ``sample`` (within
        :data:`DUPLICATE_MM` and :data:`DUPLICATE_DEG`), or None."""
        with self._lock:
            return self._duplicate(sample)

    def _duplicate(self, sample: PoseSample) -> str | None:
        from handeye.geometry.se3 import pose_distance

        for name, F in zip(self.store.names, self.store.T_base_flange, strict=True):
            ang, d = pose_distance(F, sample.T_base_flange)
            if 1e3 * d < DUPLICATE_MM and np.degrees(ang) < DUPLICATE_DEG:
                return name
        return None

    # -- actions ----------------------------------------------------------------------------

    def capture(self, force: bool = False) -> str:
        """Poll, then write the frame as the next view; returns its image file name.

        Raises
        ------
        CaptureRefused
            The frame is not usable (its reasons), or ``force`` is False and the robot stands
            where a view was already taken. With ``force`` a frame whose target was found is
            taken whatever the other checks say.
        """
        with self._lock:
            live = self.poll()
            if live.added is not None:
                return live.added
            if live.check.T_cam_target is None or not (force or live.check.usable):
                raise CaptureRefused("not captured: " + "; ".join(live.check.reasons))
            dup = self._duplicate(live.pose)
            if dup is not None and not force:
                raise CaptureRefused(f"not captured: the robot stands where {dup} was taken")
            return self._add(live)

    def _add(self, live: LiveFrame) -> str:
        assert live.check.T_cam_target is not None  # only frames whose target was found
        name = self.store.add(live.frame.image, live.pose.T_base_flange, live.pose.q)
        self.T_cam_target.append(live.check.T_cam_target)
        self._update_guidance()
        self.message = f"captured {name}"
        return name

    def _update_guidance(self) -> None:
        """The prediction and suggestions after the views so far."""
        q_now = None if self._last is None else self._last.pose.q
        starter = None if self.guidance is None else self.guidance.starter
        g = guidance(
            self.store.T_base_flange, np.stack(self.T_cam_target), setup=self.store.setup,
            target=self.target, camera=self.camera, goal=self.goal, options=self.plan,
            q_now=q_now, starter=starter,
        )  # fmt: skip
        self.guidance = g
        h = self.history
        h.n_views.append(len(self.store))
        h.rot_deg_95.append(g.rot_deg_95)
        h.trans_mm_95.append(g.trans_mm_95)
        h.sigma_rot_deg.append(g.sigma_rot_deg.tolist())
        h.sigma_trans_mm.append(g.sigma_trans_mm.tolist())

    def _redetect(self) -> None:
        """The board poses of a resumed capture's views, detected again in their images."""
        from handeye.vision.detect import read_image

        for path in self.store.images:
            check = check_frame(read_image(path), self.target, self.K, self.dist, self.limits,
                                still_for_s=np.inf)  # fmt: skip
            if check.T_cam_target is None:
                raise HandEyeError(f"--resume: {path.name}: " + "; ".join(check.reasons))
            self.T_cam_target.append(check.T_cam_target)
        self._update_guidance()

    def move_to_suggestion(self, index: int = 0) -> NDArray[np.float64]:
        """Command the robot to suggestion ``index`` (0: the best); returns its joint angles,
        radians.

        Raises
        ------
        HandEyeError
            No robot the session may move, no suggestion yet, or no such index.
        """
        with self._lock:
            if self.mover is None:
                raise HandEyeError("move: this robot source cannot be commanded; move it yourself")
            g = self.guidance
            if g is None or not len(g.q):
                raise HandEyeError("move: no suggestion yet (capture a first view)")
            if not 0 <= index < len(g.q):
                raise HandEyeError(f"move: suggestion {index + 1} of {len(g.q)} does not exist")
            self.mover.move_to(g.q[index])
            self._still.reset()
            self.message = f"moving to suggestion {index + 1}"
            return g.q[index]

    def calibrate(self, progress=None) -> dict:
        """Calibrate the views so far as ``handeye calibrate`` does, into ``DIR/calibration``
        (replaced as a whole); returns the summary :meth:`state` shows.

        ``progress(step, i, n)`` reports the pipeline's steps.

        Raises
        ------
        HandEyeError
            Fewer than 3 views, or the pipeline's own refusal.
        """
        from handeye.capture.calibrate import calibrate_capture

        with self._lock:
            if len(self.store) < 3:
                raise HandEyeError(f"calibrate: need at least 3 views, have {len(self.store)}")
            if self.calibrating:
                raise HandEyeError("calibrate: a calibration is already running")
            self.calibrating = True
            self.message = f"calibrating {len(self.store)} views"
        try:
            # Outside the lock: the live frame and the page go on while the pipeline runs on
            # the views on disk when it started.
            summary = calibrate_capture(
                self.store, seed=self.seed, truth=self.truth, progress=progress
            )
        finally:
            self.calibrating = False
        with self._lock:
            self.calibration = summary
            self.message = f"calibrated: {summary['verdict']['level']}"
            return summary

    # -- state ------------------------------------------------------------------------------

    def state(self) -> dict:
        """Everything the page shows, JSON-ready (see ``docs/capture.md``)."""
        from handeye.capture.state import session_state

        with self._lock:
            return session_state(self)

    def wait_usable(self, timeout_s: float, period_s: float = 0.05) -> LiveFrame:
        """Poll until a frame is usable or ``timeout_s`` passes; returns the last frame."""
        end = time.monotonic() + timeout_s
        live = self.poll()
        while not live.check.usable and time.monotonic() < end:
            time.sleep(period_s)
            live = self.poll()
        return live

    @property
    def folder(self) -> Path:
        """The data set folder."""
        return self.store.folder
