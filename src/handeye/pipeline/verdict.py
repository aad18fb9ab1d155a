"""The verdict: good / usable / do not use, from X's 95 % bounds and the run's checks.

A tolerance is what the application needs, not a property of the data: the defaults (good:
X within 2 mm and 0.2 deg at 95 %; usable: within 10 mm and 1 deg) are those of typical
pick-and-place and inspection cells, and the pipeline takes others. The verdict is only as right
as the bounds: their coverage of the true error is measured in simulation (the accuracy
benchmark), so "good" means that the true error is within the good tolerance with about 95 %
probability under the stated noise model.
"""

from __future__ import annotations

from dataclasses import dataclass

from handeye.calibration.uncertainty import Uncertainty

__all__ = ["TOLERANCES", "Verdict", "bound_text", "judge"]

#: (translation mm, rotation deg) of the 95 % bounds for "good" and for "usable".
TOLERANCES = {"good": (2.0, 0.2), "usable": (10.0, 1.0)}

_ADVICE = "add views with larger rotations about different axes"


@dataclass(frozen=True)
class Verdict:
    """``level`` is ``"good"``, ``"usable"`` or ``"do not use"``; ``reason`` one line why."""

    level: str
    reason: str

    @property
    def good(self) -> bool:
        """Whether the level is ``"good"``."""
        return self.level == "good"


def bound_text(x: float, decimals: int) -> str:
    """A bound with ``decimals`` decimals, or two significant digits where those would print
    it as zero (a bound is never "+-0.00")."""
    if x >= 0.5 * 10.0**-decimals or not x > 0:
        return f"{x:.{decimals}f}"
    return f"{x:.2g}"


def judge(
    u: Uncertainty | None,
    n_suspects: int = 0,
    tolerances: dict[str, tuple[float, float]] | None = None,
    model_error: str | None = None,
    wrong_setup: str | None = None,
) -> Verdict:
    """The verdict for X's uncertainty ``u`` (None: not known) and the number of suspect views.

    Parameters
    ----------
    u : Uncertainty or None
        The chosen method's uncertainty of X.
    n_suspects : int
        Kept views that disagree with the others: they cap the verdict at "usable".
    tolerances : dict, optional
        ``{"good": (mm, deg), "usable": (mm, deg)}`` for the 95 % bounds (default
        :data:`TOLERANCES`).
    model_error : str, optional
        A systematic error the run found that no bound holds (a board size or unit off): the
        verdict is "do not use" with this reason.
    wrong_setup : str, optional
        The setup check's note (the poses fit the other setup far better): "do not use", and
        the advice is to check the setup, not to add views.
    """
    tol = tolerances or TOLERANCES
    if u is None:
        return Verdict("do not use", "X's uncertainty is unknown (fewer than 4 views): add views")
    mm, deg = u.trans_mm_95, u.rot_deg_95
    known = f"X is known to +-{bound_text(mm, 2)} mm and +-{bound_text(deg, 3)} deg (95 %)"
    if model_error:
        return Verdict(
            "do not use", f"{known} only if the data hold no scale error, but {model_error}"
        )
    if wrong_setup:
        fit = wrong_setup.split(":", 1)[1].split(";")[0].strip()
        return Verdict("do not use", f"{known} for the setup given, but {fit}: check --setup")
    g_mm, g_deg = tol["good"]
    u_mm, u_deg = tol["usable"]
    if mm > u_mm or deg > u_deg:
        worst = "translation" if mm / u_mm >= deg / u_deg else "rotation"
        return Verdict(
            "do not use",
            f"{known}: its {worst} is beyond the usable {u_mm:g} mm / {u_deg:g} deg; {_ADVICE}",
        )
    if mm > g_mm or deg > g_deg:
        return Verdict(
            "usable",
            f"{known}: within {u_mm:g} mm / {u_deg:g} deg but not {g_mm:g} mm / "
            f"{g_deg:g} deg; {_ADVICE}",
        )
    if n_suspects:
        return Verdict(
            "usable", f"{known}, but {n_suspects} view(s) disagree with the others: check them"
        )
    return Verdict("good", f"{known}, within {g_mm:g} mm / {g_deg:g} deg")
