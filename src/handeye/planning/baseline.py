"""The paper's baseline ("scheme one"): random capture poses from which the board is visible.

The poses come from the project's one seeded viewpoint generator,
:func:`handeye.simulation.random_camera_poses`; this module centres its distance range on the
scheme's |Pc| and adds a visibility test through a pinhole camera: a pose is kept only if the
whole board (its four corners) projects inside the image, with a margin, in front of the camera.

Distribution of :func:`random_baseline` (board frame: origin at the board centre, z towards the
camera): the viewing direction uniform in solid angle over the cap of half-angle
``max_tilt_deg`` about the board normal, the distance uniform in
``[(1 - distance_spread) |Pc|, (1 + distance_spread) |Pc|]``, the aim point uniform in a square of
half-width ``aim_jitter_m`` about the board centre, the roll about the optical axis uniform in
``+-max_roll_deg``; then conditioned on board visibility by rejection (draws in batches from the
same generator, so a seed fixes the result).

The paper does not describe its random poses, so :data:`RANDOM_BASELINES` names three
distributions by their tilt and roll limits, passed to :func:`random_baseline` as
``**RANDOM_BASELINES[name]``: ``"wide"`` (tilt <= 35 deg, any roll: the function's defaults),
``"narrow"`` (tilt <= 15 deg, no roll: every optical axis near the board normal and the same
image orientation, as near-overhead views taken by hand) and ``"narrow-roll"`` (tilt <= 15 deg,
roll +-15 deg).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import HandEyeError, InvalidArgumentError
from handeye.geometry.checks import check_transforms
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import invert, transform_points
from handeye.simulation import random_camera_poses

__all__ = ["RANDOM_BASELINES", "PinholeCamera", "board_in_view", "random_baseline"]

#: Named random-pose distributions (module docstring): keyword arguments of random_baseline.
RANDOM_BASELINES: dict[str, dict[str, float]] = {
    "wide": {"max_tilt_deg": 35.0, "max_roll_deg": 180.0},
    "narrow": {"max_tilt_deg": 15.0, "max_roll_deg": 0.0},
    "narrow-roll": {"max_tilt_deg": 15.0, "max_roll_deg": 15.0},
}


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole camera for visibility tests (pixels).

    Defaults: a 1280 x 1024 sensor with f = 1100 px (about 60 x 50 deg field of view) and the
    principal point at the image centre.
    """

    width_px: int = 1280
    height_px: int = 1024
    fx_px: float = 1100.0
    fy_px: float = 1100.0
    cx_px: float | None = None
    cy_px: float | None = None

    def project(self, p_cam: NDArray) -> NDArray[np.float64]:
        """Image points uv (..., 2) of camera-frame points p_cam (..., 3), metres."""
        return project_pinhole(p_cam, self.K)

    @property
    def K(self) -> NDArray[np.float64]:
        """Camera matrix (3, 3), pixels; the principal point defaults to the image centre."""
        cx = self.width_px / 2.0 if self.cx_px is None else self.cx_px
        cy = self.height_px / 2.0 if self.cy_px is None else self.cy_px
        return np.array([[self.fx_px, 0.0, cx], [0.0, self.fy_px, cy], [0.0, 0.0, 1.0]])


def board_in_view(
    T_target_cam: ArrayLike,
    board_size_m: tuple[float, float] = (0.2, 0.15),
    camera: PinholeCamera | None = None,
    margin_px: float = 20.0,
) -> NDArray[np.bool_]:
    """Whether the whole board is in the image for each camera pose.

    Parameters
    ----------
    T_target_cam : array_like, shape (N, 4, 4)
        Camera poses in the board frame, metres.
    board_size_m : (float, float)
        Board width (along board x) and height (along board y) in metres, centred on the origin.
    camera : PinholeCamera, optional
        Default ``PinholeCamera()``.
    margin_px : float
        The corners must lie at least this far inside the image border, pixels.

    Returns
    -------
    ndarray of bool, shape (N,)
        True where the four board corners are in front of the camera and inside the image.
    """
    camera = camera or PinholeCamera()
    T = check_transforms(T_target_cam, "T_target_cam")
    w, h = board_size_m
    corners = np.array([[-w, -h, 0], [w, -h, 0], [w, h, 0], [-w, h, 0]], dtype=float) / 2.0
    p = transform_points(invert(T), corners)
    front = np.all(p[..., 2] > 1e-6, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = camera.project(p)
    inside = (
        (uv[..., 0] >= margin_px)
        & (uv[..., 0] <= camera.width_px - margin_px)
        & (uv[..., 1] >= margin_px)
        & (uv[..., 1] <= camera.height_px - margin_px)
    )
    return front & np.all(inside, axis=1)


def random_baseline(
    n: int,
    rng: np.random.Generator,
    distance: float = 0.38,
    *,
    distance_spread: float = 0.2,
    max_tilt_deg: float = 35.0,
    max_roll_deg: float = 180.0,
    aim_jitter_m: float = 0.02,
    board_size_m: tuple[float, float] = (0.2, 0.15),
    camera: PinholeCamera | None = None,
    margin_px: float = 20.0,
    max_draws: int = 100_000,
) -> NDArray[np.float64]:
    """Random camera poses T_target_cam (n, 4, 4) that see the whole board (the paper's
    scheme one); distribution in the module docstring.

    Parameters
    ----------
    n : int
        Number of views, >= 1.
    rng : numpy.random.Generator
        The only source of randomness.
    distance : float
        Centre of the camera-to-aim-point distance range, metres (the scheme's |Pc|).
    distance_spread : float
        Relative half-width of the distance range, in [0, 1).
    max_tilt_deg, max_roll_deg, aim_jitter_m
        As in :func:`handeye.simulation.random_camera_poses` (degrees, degrees, metres).
    board_size_m, camera, margin_px
        The visibility test, :func:`board_in_view`.
    max_draws : int
        Give up after drawing this many candidate poses.

    Raises
    ------
    HandEyeError
        Invalid parameters, or fewer than ``n`` visible poses in ``max_draws`` draws (the
        board does not fit in the image at that distance).
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise InvalidArgumentError(f"n: expected a positive integer, got {n!r}")
    if not (np.isfinite(distance) and distance > 0):
        raise InvalidArgumentError(
            f"distance: expected a positive number in metres, got {distance!r}"
        )
    if not (0 <= distance_spread < 1):
        raise InvalidArgumentError(
            f"distance_spread: expected a value in [0, 1), got {distance_spread!r}"
        )
    lo, hi = (1 - distance_spread) * distance, (1 + distance_spread) * distance
    kept: list[NDArray] = []
    count = drawn = 0
    batch = max(4 * int(n), 16)
    while count < n:
        if drawn >= max_draws:
            raise HandEyeError(
                f"random_baseline: only {count} of {n} poses see the whole "
                f"{board_size_m[0]:g} x {board_size_m[1]:g} m board after {drawn} draws at "
                f"{lo:.3f}..{hi:.3f} m; increase the distance or use a smaller board"
            )
        T = random_camera_poses(
            batch,
            rng,
            distance_m=(lo, hi),
            max_tilt_deg=max_tilt_deg,
            max_roll_deg=max_roll_deg,
            aim_jitter_m=aim_jitter_m,
        )
        drawn += batch
        ok = T[board_in_view(T, board_size_m, camera, margin_px)]
        kept.append(ok)
        count += ok.shape[0]
    return np.concatenate(kept, axis=0)[:n]
