"""The selection stage: which method the run reports, and why.

``select="auto"`` applies the same rule on every data set: the maximum-likelihood refiner
``ml(...)`` when it ran. It models both noise sources (robot and camera) with scales estimated
from the data, and in simulation against the truth (the accuracy benchmark: PnP-simulated
captures, robot noise 0 to 0.05 deg / 0.5 mm or joint errors through forward kinematics, 0.1 to
1 px, 8 to 30 views, both setups) its median error of X is the lowest, or within 10 % of the
lowest, in every regime, while the closing spread favours ``lsq-pose`` by construction and the
held-out pixel error favours ``lsq-reproj``, which is several times worse once the robot is
noisy.
Without ``ml`` the rule is the lowest closing-spread score ``spread_mm / best_mm + spread_deg /
best_deg`` (best = the lowest value of that column). The held-out errors are reported but take
no part in the choice, so they stay an out-of-sample check of the chosen method.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from handeye.errors import InvalidArgumentError
from handeye.pipeline.records import MethodResult

__all__ = ["check_select", "choose", "score_spread"]


def score_spread(methods: Mapping[str, Any]) -> dict[str, float]:
    """``spread_mm / best_mm + spread_deg / best_deg`` per method (anything with those fields)."""
    mm = min(m.spread_mm for m in methods.values())
    deg = min(m.spread_deg for m in methods.values())
    return {
        n: m.spread_mm / max(mm, 1e-12) + m.spread_deg / max(deg, 1e-12)
        for n, m in methods.items()
    }


def check_select(select: str, names: Sequence[str], refiners: Sequence[str]) -> None:
    """Validate the requested method before any work: a closed form or ``refiner(closed)``."""
    if select == "auto" or select in names:
        return
    for r in refiners:
        if (
            select.startswith(f"{r}(")
            and select.endswith(")")
            and select[len(r) + 1 : -1] in names
        ):
            return
    raise InvalidArgumentError(
        f"method: unknown {select!r}; choose 'auto', a closed form ({', '.join(names)}) or "
        f"'<refiner>(<closed form>)' with a refiner of this run ({', '.join(refiners)})"
    )


def choose(
    results: Mapping[str, MethodResult], select: str, with_px: bool, heldout: bool
) -> tuple[str, str]:
    """The chosen method's name and the reason, for ``select`` (``"auto"`` or a method name).

    ``with_px`` says whether the run had images and ``heldout`` whether it computed held-out
    errors; the reason mentions the held-out pixel errors when both hold.
    """
    if select != "auto":
        if select not in results:
            raise InvalidArgumentError(
                f"select: unknown method {select!r}; have {', '.join(results)}"
            )
        return select, f"{select}: chosen by the user"
    ml = [k for k in results if k.startswith("ml(")]
    if ml:
        m = results[ml[0]]
        noise = m.info.get("noise", "")
        settled = "" if m.info.get("noise_converged", True) else " (not fully settled)"
        return ml[0], (
            f"{ml[0]}: maximum likelihood with robot and camera noise, noise estimated from "
            f"the data as {noise}{settled}; in simulation its median error of X is the lowest "
            "or within 10 % of the lowest of all methods in every tested regime"
        )
    score = score_spread(results)
    chosen = min(score, key=score.__getitem__)
    m = results[chosen]
    reason = (
        f"{chosen}: lowest closing spread ({m.spread_mm:.2f} mm / {m.spread_deg:.3f} deg, "
        f"score spread_mm/best_mm + spread_deg/best_deg = {score[chosen]:.3f})"
    )
    if not with_px:
        return chosen, reason + "; no images, so no pixel error"
    if not heldout:
        return chosen, reason + "; held-out error not computed"
    # With images and held-out errors every method has a pixel figure.
    px = {k: r.heldout_px for k, r in results.items() if r.heldout_px is not None}
    px_best = min(px, key=px.__getitem__)
    return chosen, reason + (
        f"; held-out errors not used for the choice: {m.heldout_px:.3f} px "
        f"(lowest: {px_best} {results[px_best].heldout_px:.3f} px)"
    )
