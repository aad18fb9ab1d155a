"""The selection rule: ML when it ran, else the closing-spread score; the user's choice."""

import numpy as np

from handeye.pipeline.records import MethodResult
from handeye.pipeline.selection import choose


def _m(name, mm, deg, **info):
    return MethodResult(name, np.eye(4), np.eye(4), mm, deg, info=info)


def test_ml_is_chosen_when_it_ran_with_its_noise_in_the_reason():
    """With an ml(...) method the rule picks it, whatever the spreads, and says why."""
    res = {
        "park": _m("park", 1.0, 0.1),
        "lsq-pose(park)": _m("lsq-pose(park)", 0.5, 0.05),
        "ml(park)": _m("ml(park)", 2.0, 0.2, noise="pixel 0.2 px", noise_converged=True),
    }
    name, reason = choose(res, "auto", with_px=True, heldout=False)
    assert name == "ml(park)" and "pixel 0.2 px" in reason and "maximum likelihood" in reason


def test_spread_rule_without_ml_and_the_user_choice():
    """Without ml the lowest spread score wins; a named method is taken as asked."""
    res = {"park": _m("park", 1.0, 0.1), "tsai": _m("tsai", 0.9, 0.2)}
    name, reason = choose(res, "auto", with_px=False, heldout=False)
    assert name == "park" and "lowest closing spread" in reason
    assert choose(res, "tsai", with_px=False, heldout=False) == (
        "tsai",
        "tsai: chosen by the user",
    )
