"""The report's figures say what the text says: the views named as suspects are exactly those
plotted beyond a limit; every view's residuals and estimates are drawn, with their values; tick
labels carry no offset; refiners that did not move are not drawn. The figures are SVG: read
through the data each series carries (``data-value``, ``data-x``, ``data-y``)."""

from __future__ import annotations

import dataclasses
import re
import xml.etree.ElementTree as ET
from types import SimpleNamespace

import numpy as np
import pytest

from handeye.calibration import constant_transform_estimates
from handeye.geometry.averaging import mean_transform
from handeye.geometry.se3 import invert
from handeye.pipeline.records import MethodResult
from handeye.report.plots import (
    convergence_figure,
    convergence_runs,
    residuals_figure,
    spread_figure,
)
from handeye.report.suspects import residual_tests, suspects_html
from handeye.report.svg import tick_labels, ticks
from helpers import BAD_VIEW


def _panels(svg: str) -> list[ET.Element]:
    return [g for g in ET.fromstring(svg).iter("g") if g.get("class") == "panel"]


def _of(node: ET.Element, tag: str, cls: str) -> list[ET.Element]:
    return [e for e in node.iter(tag) if e.get("class") == cls]


def _floats(e: ET.Element, attr: str) -> np.ndarray:
    return np.array([float(v) for v in (e.get(attr) or "").split()])


def _named_in_section(result) -> set[str]:
    return set(re.findall(r'<a href="#view-[^"]*">([^<]+)</a>', suspects_html(result)))


@pytest.mark.slow  # reads the pipeline's result (tests/report/conftest.py)
def test_suspects_are_exactly_the_views_plotted_beyond_the_limits(bad_view_result):
    """Per panel, one bar per view with the view's residual, the red bars are the bars above
    their limit (one dashed line, or one mark per view), and the views they name (the labels
    under the last panel) are exactly the views the suspects section names."""
    r = bad_view_result
    svg = residuals_figure(r)
    names = [t.text for t in _of(ET.fromstring(svg), "text", "xtick")]
    assert names == [v.name for v in r.views]
    beyond: set[str] = set()
    tests = residual_tests(r)
    for panel, test in zip(_panels(svg), tests, strict=True):
        (limit,) = _of(panel, "line", "limit") or _of(panel, "path", "limit")
        assert test.limits is not None
        drawn = (
            _floats(limit, "data-value")
            if limit.tag.endswith("line")
            else _floats(limit, "data-y")
        )
        np.testing.assert_allclose(np.broadcast_to(drawn, test.limits.shape), test.limits)
        bars = _of(panel, "rect", "bar")
        heights = np.array([float(b.get("data-value")) for b in bars])
        np.testing.assert_array_equal(heights, test.values)
        red = np.array([b.get("fill") == "#d62728" for b in bars])
        assert np.array_equal(red, test.beyond()) and np.array_equal(red, heights > test.limits)
        beyond |= {n for n, b in zip(names, red, strict=True) if b}
    assert len(_panels(svg)) == len(tests)
    assert beyond == _named_in_section(r) == {BAD_VIEW}


@pytest.mark.slow  # reads the pipeline's result (tests/report/conftest.py)
def test_spread_draws_every_views_estimate(bad_view_result):
    """Each of the three panels draws every view's translation about the mean once (the
    suspect in the red series, labelled by its name), at the values the estimates give."""
    r = bad_view_result
    Yv = constant_transform_estimates(r.T_base_flange, r.T_cam_target, r.X, r.setup)
    t = 1e3 * (invert(mean_transform(Yv)) @ Yv)[:, :3, 3]
    bad = np.array([v.suspect is not None for v in r.views])
    panels = _panels(spread_figure(r))
    assert len(panels) == 3
    for panel, (a, b) in zip(panels, ((0, 1), (0, 2), (1, 2)), strict=True):
        (ok,), (red,) = _of(panel, "path", "views"), _of(panel, "path", "suspects")
        np.testing.assert_array_equal(_floats(ok, "data-x"), t[~bad, a])
        np.testing.assert_array_equal(_floats(red, "data-y"), t[bad, b])
        assert [e.text for e in _of(panel, "text", "name")] == [BAD_VIEW]


def _methods(histories) -> dict[str, MethodResult]:
    return {
        n: MethodResult(
            n, np.eye(4), np.eye(4), 0.0, 0.0, info={"objective": "cost", "history": h, "nfev": 9}
        )
        for n, h in histories.items()
    }


def _with_histories(result, histories):
    methods = {
        n: dataclasses.replace(m, X=result.X, Y=result.Y) for n, m in _methods(histories).items()
    }
    return dataclasses.replace(result, methods=methods)


def test_convergence_runs_separate_the_refiners_that_moved():
    """The quick loop's check of convergence_runs, on methods alone (no pipeline run): a
    refiner whose best objective changed by 1e-15 or 1e-6 relative is a sentence with its values
    and evaluation count, one that moved is drawn, in the methods' order."""
    flat = np.array([[1, 3.678590683e-3 + 1e-18], [8, 3.678590683e-3]])
    moved = np.array([[1, 2.0], [5, 1.0], [9, 0.5]])
    tiny = np.array([[1, 0.015030012], [15, 0.015029998]])
    result = SimpleNamespace(methods=_methods({"a": flat, "b": moved, "c": tiny, "d": None}))
    runs, still = convergence_runs(result)
    assert [n for n, _ in runs] == ["b"] and runs[0][1]["history"] is moved
    assert [s.split(":")[0] for s in still] == ["a", "c"]
    assert "(from 0.00367859 to 0.00367859) over 9 evaluations" in still[0]


@pytest.mark.slow  # reads the pipeline's result (tests/report/conftest.py)
def test_convergence_draws_only_refiners_that_moved(bad_view_result):
    """A refiner whose best objective changed by 1e-15 or 1e-6 relative is said in words (its
    values and evaluation count), not drawn; one that moved is drawn; none moving draws no
    figure."""
    flat = np.array([[1, 3.678590683e-3 + 1e-18], [8, 3.678590683e-3]])
    moved = np.array([[1, 2.0], [5, 1.0], [9, 0.5]])
    tiny = np.array([[1, 0.015030012], [15, 0.015029998]])
    r = _with_histories(bad_view_result, {"a": flat, "b": moved, "c": tiny})
    runs, still = convergence_runs(r)
    assert [n for n, _ in runs] == ["b"]
    assert [s.split(":")[0] for s in still] == ["a", "c"]
    assert "(from 0.00367859 to 0.00367859) over 9 evaluations" in still[0]
    (panel,) = _panels(convergence_figure(r))
    (points,) = _of(panel, "path", "points")
    np.testing.assert_array_equal(_floats(points, "data-x"), moved[:, 0])
    np.testing.assert_array_equal(_floats(points, "data-y"), moved[:, 1])
    assert convergence_figure(_with_histories(bad_view_result, {"a": flat})) is None


@pytest.mark.slow  # reads the pipeline's result (tests/report/conftest.py)
def test_tick_labels_have_no_offset(bad_view_result):
    """An objective moving from 1000.4 to 1000.1 is labelled in plain, distinct numbers on its
    axis, with no offset (+1e3) or multiplier beside it; so are the residual panels."""
    h = np.array([[1, 1000.4], [4, 1000.2], [9, 1000.1]])
    svg = convergence_figure(_with_histories(bad_view_result, {"b": h}))
    for figure in (svg, residuals_figure(bad_view_result)):
        root = ET.fromstring(figure)
        assert not _of(root, "text", "multiplier")
        for panel in _panels(figure):
            labels = [e.text or "" for e in _of(panel, "text", "ytick")]
            assert all(re.fullmatch(r"-?\d+(\.\d+)?", s) for s in labels), labels
            assert len(set(labels)) == len(labels) >= 3
    ys = [float(e.text or "") for e in _of(_panels(svg)[0], "text", "ytick")]
    assert 1000.0 <= min(ys) and max(ys) <= 1000.5


def test_tick_labels_keep_a_power_of_ten_only_beyond_1e_4_and_1e5():
    """Ticks of 2e-5 steps up to 8e-5 read as 0, 2, 4 ... times 1e-05; ticks of 0.25 steps get two
    decimals; ticks from 1e5 on are written with a multiplier, with the digits that tell
    them apart; each label is its value."""
    labels, power = tick_labels(ticks(0.0, 8e-5))
    assert power == "1e-05" and labels[:3] == ["0", "2", "4"]
    labels, power = tick_labels(ticks(0.0, 1.0))
    assert power == "" and labels == ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]
    labels, power = tick_labels(np.array([0.0, 0.25, 0.5]))
    assert power == "" and labels == ["0.00", "0.25", "0.50"]
    labels, power = tick_labels(ticks(0.0, 3e5))
    assert power == "1e+05" and [float(s) * 1e5 for s in labels] == list(ticks(0.0, 3e5))
    labels, power = tick_labels(np.array([-1206600.0, -1206575.0, -1206550.0]))
    assert power == "1e+06" and labels == ["-1.206600", "-1.206575", "-1.206550"]
