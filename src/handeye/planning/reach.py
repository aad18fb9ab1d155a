"""Whether a robot can reach a capture plan, and adapting the star plan until it can.

Reachability is decided by :func:`handeye.kinematics.is_reachable` (the UR closed form or
the damped least-squares solver, with joint limits), pose by pose in visiting order with each
solution seeding the next, so consecutive configurations stay close.

:func:`reachable_star_plan` starts from the requested star and, while some view is unreachable,
tries the same star centred on other points of the board plane (the optical axes then meet at
that point instead of the board centre), then smaller radii. Shrinking r trades a smaller
rotation between views (larger predicted translation error, see :mod:`.predict`) for a smaller
workspace; moving the centre keeps the geometry and only needs the board to stay in view.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.checks import check_transform
from handeye.kinematics import ReachabilityReport, Robot, get_robot, is_reachable
from handeye.planning.flange import flange_poses_from_camera
from handeye.planning.star import default_step, plan_star
from handeye.setup import Setup

__all__ = ["ReachablePlan", "describe_unreachable", "reachable_star_plan", "shift_plan"]


def describe_unreachable(report: ReachabilityReport) -> list[str]:
    """One line per unreachable view: ``"view 3: <reason>"`` (empty when all are reachable)."""
    return [f"view {int(i)}: {report.reasons[int(i)]}" for i in report.unreachable_indices]


def shift_plan(T_target_cam: ArrayLike, centre_m: ArrayLike) -> NDArray[np.float64]:
    """The plan translated in the board plane so that its centre (the aim point) is at
    ``(cx, cy, 0)`` of the board frame; ``centre_m`` = (cx, cy) in metres."""
    T = np.array(T_target_cam, dtype=float)
    c = np.asarray(centre_m, dtype=float)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise InvalidArgumentError(
            f"centre_m: expected 2 finite numbers (metres), got {centre_m!r}"
        )
    T[..., 0, 3] += c[0]
    T[..., 1, 3] += c[1]
    return T


@dataclass(frozen=True, eq=False)
class ReachablePlan:
    """A star plan with its robot poses and reachability.

    Attributes
    ----------
    reachable : bool
        True if every view is reachable.
    T_target_cam : ndarray, shape (N, 4, 4)
        Camera poses in the board frame, metres.
    T_base_flange : ndarray, shape (N, 4, 4)
        Flange poses in the robot base, metres.
    q : ndarray, shape (N, n_joints)
        Joint angles in radians (NaN rows where unreachable).
    radius : float
        Star circumradius used, metres.
    step : int
        Star step used.
    centre_m : ndarray, shape (2,)
        Star centre (aim point) in the board plane, metres.
    report : ReachabilityReport
        Per-view verdicts of the returned plan.
    attempts : tuple of (float, (float, float), int)
        Every tried (radius, centre, number of unreachable views), in order.
    robot : str
        Robot model name.
    """

    reachable: bool
    T_target_cam: NDArray[np.float64]
    T_base_flange: NDArray[np.float64]
    q: NDArray[np.float64]
    radius: float
    step: int
    centre_m: NDArray[np.float64]
    report: ReachabilityReport
    attempts: tuple[tuple[float, tuple[float, float], int], ...]
    robot: str

    def describe(self) -> str:
        """A summary line, then one line per unreachable view."""
        head = (
            f"{self.robot}: {int(self.report.reachable.sum())} of {len(self.report.reachable)} "
            f"views reachable with r = {1e3 * self.radius:.1f} mm, step {self.step}, centre "
            f"({1e3 * self.centre_m[0]:.1f}, {1e3 * self.centre_m[1]:.1f}) mm after "
            f"{len(self.attempts)} attempt(s)"
        )
        return "\n".join([head, *describe_unreachable(self.report)])


def _centres(search_m: float, steps: int) -> list[tuple[float, float]]:
    out = [(0.0, 0.0)]
    if search_m <= 0 or steps < 1:
        return out
    g = np.linspace(-search_m, search_m, 2 * steps + 1)
    pts = [(float(x), float(y)) for x in g for y in g if (x, y) != (0.0, 0.0)]
    pts.sort(key=lambda p: (np.hypot(*p), np.arctan2(p[1], p[0])))
    return out + pts


def reachable_star_plan(
    robot: Robot | str,
    n: int,
    radius: float,
    distance: float,
    X: ArrayLike,
    Y: ArrayLike,
    *,
    step: int | None = None,
    setup: Setup | str = Setup.EYE_IN_HAND,
    adapt: bool = True,
    min_radius: float | None = None,
    shrink: float = 0.8,
    centre_search_m: float = 0.0,
    centre_steps: int = 2,
    q_seed: ArrayLike | None = None,
    rng: np.random.Generator | None = None,
) -> ReachablePlan:
    """The star plan as robot poses, adapted until the robot reaches every view.

    Parameters
    ----------
    robot : Robot or str
        ``"ur5e"``, ``"panda"`` or a robot model (a DH :class:`RobotModel` or a URDF arm).
    n, radius, distance, step
        As in :func:`plan_star` (metres); ``step=None`` picks the default step for each radius
        tried.
    X : array_like, shape (4, 4)
        Rough hand-eye transform: ``T_flange_cam`` (eye-in-hand) or ``T_base_cam``, metres.
    Y : array_like, shape (4, 4)
        ``T_base_target`` (eye-in-hand) or ``T_flange_target`` (eye-to-hand), metres.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    adapt : bool
        If False, check the requested plan only.
    min_radius : float, optional
        Smallest radius to try, metres (default ``radius / 4``).
    shrink : float
        Factor in (0, 1) between successive radii.
    centre_search_m : float
        Half-width of the square of star centres tried in the board plane, metres (0: keep
        the centre on the board centre).
    centre_steps : int
        Grid points per half-width of that square.
    q_seed : array_like, shape (n_joints,), optional
        Joint angles (radians) to stay close to at the first view.
    rng : numpy.random.Generator, optional
        Random IK starts for the numerical solver (deterministic without it).

    Returns
    -------
    ReachablePlan
        The first fully reachable plan in the order: requested radius at each centre (nearest
        first), then each smaller radius; if none is, the attempt with the fewest unreachable
        views, with ``reachable=False`` and the reason for each unreachable view.
    """
    robot = get_robot(robot)
    setup = Setup.parse(setup)
    X = check_transform(X, "X")
    Y = check_transform(Y, "Y")
    if not (0 < shrink < 1):
        raise InvalidArgumentError(f"shrink: expected a factor in (0, 1), got {shrink!r}")
    r_min = radius / 4.0 if min_radius is None else float(min_radius)
    if not (0 < r_min <= radius):
        raise InvalidArgumentError(
            f"min_radius: expected 0 < min_radius <= radius = {radius:g} m, got {min_radius!r}"
        )
    radii = [float(radius)]
    while adapt and radii[-1] * shrink >= r_min * (1 - 1e-12):
        radii.append(radii[-1] * shrink)
    centres = _centres(centre_search_m, centre_steps) if adapt else [(0.0, 0.0)]
    attempts: list[tuple[float, tuple[float, float], int]] = []
    best = None
    for r in radii:
        s = default_step(n, r, distance) if step is None else step
        base_plan = plan_star(n, r, distance, s)
        for c in centres:
            T = shift_plan(base_plan, c)
            F = flange_poses_from_camera(T, X, Y, setup)
            rep = is_reachable(robot, F, q_seed, rng)
            bad = int((~rep.reachable).sum())
            attempts.append((r, c, bad))
            if best is None or bad < best[0]:
                best = (bad, T, F, rep, r, s, c)
            if bad == 0:
                break
        # radii and centres are never empty, so the first attempt has set best.
        assert best is not None
        if best[0] == 0:
            break
    assert best is not None
    bad, T, F, rep, r, s, c = best
    return ReachablePlan(
        reachable=bad == 0,
        T_target_cam=T,
        T_base_flange=F,
        q=rep.q,
        radius=r,
        step=int(s),
        centre_m=np.array(c, dtype=float),
        report=rep,
        attempts=tuple(attempts),
        robot=robot.name,
    )
