"""Experiment runners: a few trials of every experiment; structure and sanity of the outputs."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from handeye.errors import InvalidArgumentError
from handeye.experiments.common import (
    METHODS,
    evaluate,
    make_noise,
    random_plan,
    read_csv,
    scheme_plan,
    simulate,
)
from handeye.experiments.fig7 import OPTIMIZERS, run_fig7
from handeye.experiments.sweeps import SWEEPS, run_sweep
from handeye.experiments.table1 import COLUMNS, run_table1

# The experiments read calibrate()'s X only; its result checks (warnings, which they ignore) are
# left out: they would be most of the time (tests/conftest.py).
pytestmark = pytest.mark.usefixtures("no_result_checks")


def test_table1_outputs(tmp_path):
    """table1.csv has one row per trial, scheme and method with the required columns first;
    every scheme view sees the board; errors are finite; the markdown has the paper's layout."""
    rows = run_table1(3, 7, tmp_path, ("pnp",))
    assert len(rows) == 3 * 2 * len(METHODS)
    with (tmp_path / "table1.csv").open() as f:
        header = next(csv.reader(f))
    assert header[:7] == ["scheme", "method", "trial", "e1", "e2", "rot_err_deg", "trans_err_mm"]
    assert tuple(header) == COLUMNS
    back = read_csv(tmp_path / "table1.csv")
    assert len(back) == len(rows)
    assert all(r["n_views"] == 19 for r in back)
    for key in ("e1", "e2", "rot_err_deg", "trans_err_mm"):
        v = np.array([r[key] for r in back])
        assert np.all(np.isfinite(v)) and np.all(v > 0)
    np.testing.assert_allclose([r["e1"] for r in back], [r["e1"] for r in rows], rtol=0)
    md = (tmp_path / "table1.md").read_text()
    assert "| scheme | Tsai e1 | Tsai e2 | Park e1" in md and "4.6795" in md and "e1 +74%" in md


def test_table1_is_reproducible_per_trial():
    """A trial's rows do not depend on how many trials run (per-trial generators)."""
    a = run_table1(1, 3, None, ("gaussian",))
    b = run_table1(2, 3, None, ("gaussian",))
    assert [r["e1"] for r in a] == [r["e1"] for r in b if r["trial"] == 0]


# One noise model in the quick loop; the others run with the slow set.
@pytest.mark.parametrize(
    "name",
    [
        "pnp",
        pytest.param("pnp-joint", marks=pytest.mark.slow),
        pytest.param("gaussian", marks=pytest.mark.slow),
    ],
)
def test_ground_truth_errors_shrink_with_the_noise(name):
    """With the noise scaled by 0.1, the scheme's and the random views' errors against the truth
    and e1, e2 fall by at least a factor 3 (median over a few captures)."""
    for kind in ("scheme", "random"):
        med = {}
        for scale in (1.0, 0.1):
            vals = []
            for k in range(4):
                rng = np.random.default_rng([11, k])
                plan = scheme_plan() if kind == "scheme" else random_plan(19, rng)
                m, _, _ = evaluate(simulate(plan, rng, make_noise(name, scale)), ("tsai",))
                vals.append([m["tsai"][c] for c in ("e1", "e2", "rot_err_deg", "trans_err_mm")])
            med[scale] = np.median(vals, axis=0)
        assert np.all(np.isfinite(med[1.0]))
        assert np.all(med[0.1] < med[1.0] / 3), (kind, med)


@pytest.mark.slow
@pytest.mark.parametrize("fig", ["fig4", "fig5", "fig6"])
def test_sweeps_outputs(tmp_path, fig):
    """A sweep writes a row per value, trial and method, a markdown table per value and a PNG;
    every view of every star sees the board."""
    rows = run_sweep(fig, 1, 0, tmp_path, ("pnp",))
    sw = SWEEPS[fig]
    assert len(rows) == len(sw.values) * len(METHODS)
    assert {r[sw.variable] for r in rows} == set(sw.values)
    for r in rows:
        n = sw.plan_args(r[sw.variable])[0]
        assert r["n_views"] == n
        assert np.isfinite(r["trans_err_mm"]) and np.isfinite(r["e2"])
    md = (tmp_path / f"{fig}.md").read_text()
    assert md.count("\n| ") >= len(sw.values) and "Spearman" in md
    png = (tmp_path / f"{fig}.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


@pytest.mark.slow
def test_fig7_outputs(tmp_path):
    """Every optimiser's best-so-far curve starts at Tsai's objective, never rises and respects
    the budget; the refined objective is never above Tsai's; the claims table is written."""
    rows, curves = run_fig7(2, 0, tmp_path, ("pnp",), budget=600)
    for opt in OPTIMIZERS:
        g, v = curves[("pnp", opt)]
        assert g[-1] <= 600 and v.shape == (2, g.size)
        assert np.all(v <= 1.0 + 1e-15) and np.all(np.diff(v, axis=1) <= 1e-15)
    by = {(r["seed"], r["method"]): r for r in rows}
    for k in range(2):
        for opt in OPTIMIZERS:
            assert by[(k, opt)]["fobj"] <= by[(k, "tsai")]["fobj"] * (
                1 + 1e-9
            )  # quaternion round trip
            assert by[(k, opt)]["nfe"] <= 600
    md = (tmp_path / "fig7.md").read_text()
    assert "19%" in md and "dlh-gwo-de" in md
    assert (tmp_path / "fig7.png").stat().st_size > 10_000
    assert len(read_csv(tmp_path / "fig7_curves.csv")) == len(OPTIMIZERS) * g.size


def test_reproduce_cli(tmp_path, capsys):
    """handeye reproduce writes the files it names; a bad noise model is one error line, exit 1."""
    from handeye.cli.main import main

    code = main(
        [
            "reproduce",
            "table1",
            "--trials",
            "2",
            "--noise",
            "gaussian",
            "--out",
            str(tmp_path),
            "--quiet",
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(tmp_path / "table1.csv"), str(tmp_path / "table1.md")]
    assert len(read_csv(tmp_path / "table1.csv")) == 2 * 2 * len(METHODS)
    assert main(["reproduce", "fig4", "--noise", "nope", "--out", str(tmp_path)]) == 1
    assert "--noise: unknown model(s) nope" in capsys.readouterr().err


def test_reproduce_never_replaces_an_earlier_run_unless_asked(tmp_path, capsys):
    """A second run of an experiment into the same --out is refused before any work (the
    earlier files kept, byte for byte); --overwrite replaces them all at once; a file of the
    user's beside them is never touched, nor another experiment's."""
    from handeye.cli.main import main

    argv = ["reproduce", "table1", "--trials", "1", "--noise", "gaussian", "--quiet"]
    (tmp_path / "notes.txt").write_text("mine")
    assert main([*argv, "--out", str(tmp_path)]) == 0
    before = (tmp_path / "table1.csv").read_bytes()
    capsys.readouterr()
    assert main([*argv, "--seed", "5", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "table1.csv already exists" in err and "--overwrite" in err
    assert (tmp_path / "table1.csv").read_bytes() == before
    assert main([*argv, "--seed", "5", "--out", str(tmp_path), "--overwrite"]) == 0
    assert (tmp_path / "table1.csv").read_bytes() != before
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "table1.csv", "table1.md"]


def test_table1_options_add_schemes_without_changing_the_default_rows(tmp_path):
    """Narrow baselines, all pairs and a second star step add rows; the default schemes' rows
    with consecutive pairs are the default run's, bit for bit; the comparison table is written."""
    base = run_table1(1, 3, None, ("gaussian",))
    rows = run_table1(1, 3, tmp_path, ("gaussian",), baselines=("wide", "narrow"),
                      pairs=("consecutive", "all"), star_steps=(6, 9))  # fmt: skip
    assert {r["scheme"] for r in rows} == {"random", "scheme", "random-narrow", "scheme-s9"}
    assert len(rows) == 4 * 2 * len(METHODS)
    same = [r for r in rows if r["scheme"] in ("random", "scheme") and r["pairs"] == "consecutive"]
    assert [r["trans_err_mm"] for r in same] == [r["trans_err_mm"] for r in base]
    md = (tmp_path / "table1.md").read_text()
    assert "--baselines wide,narrow --pairs consecutive,all --star-steps 6,9" in md
    assert "### Every scheme against the default star: noise `gaussian`" in md
    assert "random, narrow (tilt <= 15 deg, no roll) | all |" in md
    with pytest.raises(InvalidArgumentError, match="unknown random baseline"):
        run_table1(1, 3, None, ("gaussian",), baselines=("overhead",))


def test_reproduce_table1_options_are_checked(capsys):
    """Bad --star-steps, --baselines and --pairs of reproduce table1 are one-line errors."""
    from handeye.cli.main import main

    for extra, message in (
        (["--star-steps", "x"], "--star-steps: expected comma-separated integers"),
        (["--star-steps", "10"], "10 is not a step of the 19-view star"),
        (["--baselines", "overhead"], "unknown random baseline(s) overhead"),
        (["--pairs", "some"], "pairs: expected 'consecutive' and/or 'all'"),
    ):
        assert main(["reproduce", "table1", "--trials", "1", "--quiet", *extra]) == 1
        assert message in capsys.readouterr().err


def test_a_figure_without_matplotlib_is_refused_before_any_trial(tmp_path, capsys, monkeypatch):
    """matplotlib is the optional `figures` extra: without it, reproduce fig4-fig7 is one
    error line naming the extra, before any trial runs or any file is written; table1, which
    draws nothing, still runs."""
    import importlib.util

    from handeye.cli.main import main

    find_spec = importlib.util.find_spec

    def without_matplotlib(name, *args, **kwargs):
        return None if name == "matplotlib" else find_spec(name, *args, **kwargs)

    monkeypatch.setattr(importlib.util, "find_spec", without_matplotlib)
    for fig in ("fig4", "fig7"):
        assert main(["reproduce", fig, "--trials", "1", "--out", str(tmp_path), "--quiet"]) == 1
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "pip install 'handeye[figures]'" in err
        assert f"{fig}.png with matplotlib" in err
    assert list(tmp_path.iterdir()) == []
    argv = ["reproduce", "table1", "--trials", "1", "--noise", "gaussian", "--quiet"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
