"""Independent tasks over worker processes: the serial results, in order, with their warnings."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from handeye.errors import HandEyeWarning, InvalidArgumentError
from handeye.parallel import check_jobs, map_tasks, map_threads


def _square_and_warn(x: float) -> float:
    """A task that warns: its warning must reach the caller as the serial run's would."""
    warnings.warn(f"task {x:g}", HandEyeWarning, stacklevel=1)
    return x * x


def _pose_set(name: str, n: int, seed: int):
    """A simulated eye-in-hand pose-only data set of n views (no images)."""
    from handeye.io import Dataset
    from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture

    rng = np.random.default_rng(seed)
    cap = simulate_capture(random_camera_poses(n, rng), rng, "eye_in_hand", NoiseModel())
    return Dataset(
        name=name, setup="eye_in_hand", T_base_flange=cap.T_base_flange,
        T_cam_target=cap.T_cam_target, image_paths=None,
        view_names=[f"v{i}" for i in range(n)], camera=None, target=None, source=".",
    )  # fmt: skip


@pytest.mark.parametrize("workers", [1, 2])
def test_tasks_give_the_serial_results_and_warnings_in_order(workers):
    ticks: list[tuple[int, int]] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = map_tasks(
            _square_and_warn,
            [(float(x),) for x in range(5)],
            workers,
            lambda i, n: ticks.append((i, n)),
        )
    assert out == [0.0, 1.0, 4.0, 9.0, 16.0]
    assert [str(w.message) for w in caught] == [f"task {x}" for x in range(5)]
    assert all(issubclass(w.category, HandEyeWarning) for w in caught)
    assert len(ticks) == 5 and {n for _, n in ticks} == {5}


def test_check_jobs_refuses_what_is_not_a_count():
    assert check_jobs(3) == 3 and check_jobs(np.int64(2)) == 2 and check_jobs(None) >= 1
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(InvalidArgumentError, match="jobs: expected an int >= 1"):
            check_jobs(bad)


def test_parallel_held_out_folds_equal_the_serial_ones():
    """The pipeline's folds over two processes (each closed form's sweep a task, the refiner's
    folds in two blocks) give the same result.json figures, bit for bit."""
    from handeye.pipeline import run_pipeline

    ds = _pose_set("par", 12, seed=3)
    one = run_pipeline(ds, refiners=("lsq-pose",), jobs=1)
    two = run_pipeline(ds, refiners=("lsq-pose",), jobs=2)
    assert one.methods.keys() == two.methods.keys()
    for name, m in one.methods.items():
        h1, h2 = m.heldout, two.methods[name].heldout
        assert h1 is not None and h2 is not None
        np.testing.assert_array_equal(h1.trans_err_mm, h2.trans_err_mm)
        np.testing.assert_array_equal(h1.rot_err_deg, h2.rot_err_deg)
        np.testing.assert_array_equal(h1.X_folds, h2.X_folds)
    assert one.notes == two.notes


def test_a_pool_travels_as_a_serial_one():
    """A task that carries the pool (a fit holding it) gets a serial pool in its worker."""
    import pickle

    from handeye.parallel import TaskPool

    with TaskPool(2) as pool, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert map_tasks(_square_and_warn, [(2.0,), (3.0,)], pool) == [4.0, 9.0]
        copy = pickle.loads(pickle.dumps(pool))
    assert [str(w.message) for w in caught] == ["task 2", "task 3"]
    assert copy.workers == 1 and copy._executor is None


def test_a_set_too_large_for_the_sweeps_is_held_out_in_ten_blocks(tmp_path, capsys, monkeypatch):
    """Where the closed forms pair views by "spread" (no leave-one-out sweep), handeye
    calibrate holds the views out in 10 blocks and says so in its output, result.json and the
    report; the bounds and the agreement of the methods use the blocks' grouped jackknife."""
    import json

    import handeye.calibration.evaluation as ev
    import handeye.pipeline.closed_forms as cf
    from handeye.cli.main import main
    from handeye.io import save_native

    monkeypatch.setattr(cf, "SPREAD_PAIRS_VIEWS", 30)  # 40 views: "spread", no sweep
    monkeypatch.setattr(ev, "KFOLD_VIEWS", 30)
    save_native(_pose_set("big", 40, seed=8), tmp_path / "big")
    out, par = tmp_path / "out", tmp_path / "par"
    args = ["calibrate", str(tmp_path / "big"), "--quiet", "--out"]
    assert main([*args, str(par), "--jobs", "2"]) == 0
    capsys.readouterr()
    assert main([*args, str(out), "--jobs", "1"]) == 0
    text = capsys.readouterr().out
    assert (
        "fitted without its block (10-fold: view i in block i mod 10), on 40 of 40 views" in text
    )
    result = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert {m["heldout_folds"] for m in result["methods"].values()} == {10}
    assert "10-fold on a set this large" in (out / "report.html").read_text(encoding="utf-8")
    assert result["uncertainty"]["trans_mm_95"] > 0
    # The blocks over two processes: the same figures.
    parallel = json.loads((par / "result.json").read_text(encoding="utf-8"))
    assert parallel["methods"] == result["methods"]
    assert parallel["uncertainty"] == result["uncertainty"]


@pytest.mark.parametrize("workers", [1, 3])
def test_threads_give_the_serial_results_in_order(workers):
    """map_threads: the results of [func(*t) for t in tasks], in task order, whatever the count,
    though the earlier tasks finish last; more than one thread runs them when allowed."""
    import threading
    import time

    ran: set[int] = set()

    def slow_pow(x: float, p: float) -> float:
        ran.add(threading.get_ident())
        time.sleep(0.005 * (7 - x))  # the later tasks finish first
        return x**p

    tasks = [(float(x), 2.0) for x in range(7)]
    assert map_threads(slow_pow, tasks, workers) == [x**2 for x in range(7)]
    assert (len(ran) > 1) == (workers > 1)
    assert map_threads(pow, [], workers) == []


def test_threads_raise_the_first_failure_in_task_order():
    """A failing task's exception reaches the caller: the first in task order, though a later
    one fails first."""
    import time

    def inverse(x: float) -> float:
        if x in (2.0, 4.0):
            time.sleep(0.05 if x == 2.0 else 0.0)  # task 4 fails before task 2
            raise ZeroDivisionError(f"task {x:g}")
        return 1.0 / x

    with pytest.raises(ZeroDivisionError, match="task 2"):
        map_threads(inverse, [(float(x),) for x in range(1, 6)], 2)
