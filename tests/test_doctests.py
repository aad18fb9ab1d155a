"""The Examples sections of the main entry points run and print what their docstrings show."""

from __future__ import annotations

import doctest
import io
import warnings

import pytest

import handeye
import handeye.io
from handeye.errors import HandEyeWarning
from handeye.refine import run_refiner
from handeye.setup import Setup

#: The documented entry points, by the name users call them with.
ENTRY_POINTS = {
    "handeye.calibrate": handeye.calibrate,
    "handeye.calibrate_all": handeye.calibrate_all,
    "handeye.closing_spread": handeye.closing_spread,
    "handeye.calibrate_hand_eye": handeye.calibrate_hand_eye,
    "handeye.calibrate_robot_world_hand_eye": handeye.calibrate_robot_world_hand_eye,
    "handeye.refine_x": handeye.refine_x,
    "handeye.refine.run_refiner": run_refiner,
    "handeye.plan_star": handeye.plan_star,
    "handeye.io.load_dataset": handeye.io.load_dataset,
    "handeye.setup.Setup": Setup,
}


@pytest.mark.parametrize("name", ENTRY_POINTS)
def test_examples_run_as_shown(name):
    """The docstring has examples, each prints what it shows, and none raises a soft warning."""
    obj = ENTRY_POINTS[name]
    # Empty globals: every example imports what it uses, as a reader's session would.
    (test,) = doctest.DocTestFinder(recurse=False).find(obj, name, globs={})
    assert test.examples, f"{name}: no examples in its docstring"
    report = io.StringIO()
    runner = doctest.DocTestRunner(optionflags=doctest.REPORT_NDIFF)
    with warnings.catch_warnings():
        warnings.simplefilter("error", HandEyeWarning)
        result = runner.run(test, out=report.write)
    assert result.failed == 0, report.getvalue()
