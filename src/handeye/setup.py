"""The two hand-eye setups, their unknowns' frame names and the hand poses each one uses.

Eye-in-hand: the camera rides on the flange and the target is fixed; X = ``T_flange_cam``,
Y = ``T_base_target``, and every view satisfies ``T_base_flange[i] @ X @ T_cam_target[i] == Y``.
Eye-to-hand: the camera is fixed and the target rides on the flange; X = ``T_base_cam``,
Y = ``T_flange_target``, and ``inv(T_base_flange[i]) @ X @ T_cam_target[i] == Y``. In both,
``H_i @ X @ T_cam_target[i] == Y`` with the hand poses ``H_i`` of :meth:`Setup.hand_poses`.

:class:`Setup` is a string enum (``str`` and :class:`~enum.Enum`, with ``str()`` and ``format()``
giving the value, as :class:`enum.StrEnum` of Python 3.11 does): a member equals its string value
(``Setup.EYE_IN_HAND == "eye_in_hand"``), formats and serialises to JSON as that string, so
functions that take a setup accept either.
"""

from __future__ import annotations

from enum import Enum
from typing import TYPE_CHECKING

from handeye.errors import InvalidArgumentError

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

__all__ = ["SETUP_ALIASES", "Setup"]

#: Other tools' names of the setups, which the command line's ``--setup`` takes too
#: (:meth:`Setup.from_name`): easy_handeye's (ROS 1 and 2) ``eye_on_hand`` and ``eye_on_base``.
#: The API and the data-set files keep to the two values.
SETUP_ALIASES = {"eye_on_hand": "eye_in_hand", "eye_on_base": "eye_to_hand"}


class Setup(str, Enum):
    """Where the camera is mounted: on the flange (eye-in-hand) or fixed (eye-to-hand).

    Examples
    --------
    >>> import numpy as np
    >>> from handeye.geometry import make_transform, matrix_from_rotvec
    >>> from handeye.setup import Setup
    >>> setup = Setup.parse("eye_to_hand")
    >>> setup is Setup.EYE_TO_HAND, setup == "eye_to_hand"
    (True, True)
    >>> setup.frames  # the frame names of the unknowns X and Y
    ('T_base_cam', 'T_flange_target')
    >>> print(setup.other, setup.other.frames)
    eye_in_hand ('T_flange_cam', 'T_base_target')

    Eye-to-hand chains use the inverse flange poses ``T_flange_base`` (metres):

    >>> T_base_flange = make_transform(matrix_from_rotvec([0, 0, 0.5]), [0.4, 0, 0.3])
    >>> np.allclose(setup.hand_poses(T_base_flange) @ T_base_flange, np.eye(4))
    True
    >>> Setup.parse("eye_on_hand")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    handeye.errors.InvalidArgumentError: setup: expected one of (...), got 'eye_on_hand'
    """

    EYE_IN_HAND = "eye_in_hand"
    EYE_TO_HAND = "eye_to_hand"

    # The value, not "Setup.EYE_IN_HAND", on every Python (3.12 changed Enum.__format__).
    def __str__(self) -> str:
        return str.__str__(self)

    def __format__(self, format_spec: str) -> str:
        return str.__format__(self, format_spec)

    @classmethod
    def parse(cls, value: Setup | str, name: str = "setup") -> Setup:
        """The setup named by ``value`` (a member or its string value).

        Raises
        ------
        InvalidArgumentError
            ``value`` names no setup; the message names the argument ``name`` and the allowed
            values.
        """
        if isinstance(value, cls):
            return value
        try:
            return cls(value)
        except ValueError:
            allowed = tuple(s.value for s in cls)
            raise InvalidArgumentError(
                f"{name}: expected one of {allowed}, got {value!r}"
            ) from None

    @classmethod
    def from_name(cls, value: str, name: str = "--setup") -> Setup:
        """The setup named by ``value`` or by an alias of :data:`SETUP_ALIASES` (what a user
        types after ``--setup``; easy_handeye users type ``eye_on_base``).

        >>> print(Setup.from_name("eye_on_base"), Setup.from_name("eye_in_hand"))
        eye_to_hand eye_in_hand
        """
        try:
            return cls.parse(SETUP_ALIASES.get(value, value), name)
        except InvalidArgumentError:
            allowed = (*(s.value for s in cls), *SETUP_ALIASES)
            raise InvalidArgumentError(
                f"{name}: expected one of {allowed}, got {value!r}"
            ) from None

    @property
    def x_frame(self) -> str:
        """Frame name of the hand-eye transform X: ``"T_flange_cam"`` or ``"T_base_cam"``."""
        return "T_flange_cam" if self is Setup.EYE_IN_HAND else "T_base_cam"

    @property
    def y_frame(self) -> str:
        """Frame name of the constant transform Y: ``"T_base_target"`` or ``"T_flange_target"``."""
        return "T_base_target" if self is Setup.EYE_IN_HAND else "T_flange_target"

    @property
    def frames(self) -> tuple[str, str]:
        """The frame names of (X, Y)."""
        return self.x_frame, self.y_frame

    @property
    def other(self) -> Setup:
        """The other setup (the commonest mix-up when data do not fit)."""
        return Setup.EYE_TO_HAND if self is Setup.EYE_IN_HAND else Setup.EYE_IN_HAND

    def hand_poses(self, T_base_flange: NDArray[np.float64]) -> NDArray[np.float64]:
        """The hand poses H_i of the chain ``H_i @ X @ T_cam_target[i] == Y``.

        Parameters
        ----------
        T_base_flange : ndarray, shape (..., 4, 4)
            Pose of the flange in the robot base, one per view (metres).

        Returns
        -------
        ndarray, shape (..., 4, 4)
            ``T_base_flange`` itself (eye-in-hand) or its inverses ``T_flange_base``
            (eye-to-hand).
        """
        # Imported here so that naming a setup (CLI parsers, --help) does not load numpy.
        from handeye.geometry.se3 import invert

        return T_base_flange if self is Setup.EYE_IN_HAND else invert(T_base_flange)
