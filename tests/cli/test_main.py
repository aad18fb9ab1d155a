"""The CLI entry point: exit codes, one-line errors, help."""

from __future__ import annotations

import subprocess
import sys

import pytest

from handeye.cli.main import main


def test_help_in_a_subprocess():
    """`python -m handeye --help` works and lists the subcommands."""
    out = subprocess.run(
        [sys.executable, "-m", "handeye", "--help"], capture_output=True, text=True, check=True
    )
    assert "demo" in out.stdout and "usage: handeye" in out.stdout


def test_help_imports_no_numerical_library():
    """Building the parser for --help loads no numpy, scipy, OpenCV or matplotlib."""
    code = (
        "import sys\nfrom handeye.cli.main import build_parser\nbuild_parser()\n"
        "print(' '.join(m for m in sys.modules if m.split('.')[0] in "
        "('numpy', 'scipy', 'cv2', 'matplotlib')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == []


def _loaded_by(code: str) -> set[str]:
    """The modules in sys.modules after running ``code`` in a fresh interpreter."""
    report = "\nimport sys\nprint(' '.join(sys.modules))"
    out = subprocess.run(
        [sys.executable, "-c", code + report], capture_output=True, text=True, check=True
    )
    return set(out.stdout.split())


#: The libraries a command line's help needs none of (start-up time).
HEAVY = ("matplotlib", "scipy", "cv2", "rosbags", "numpy")


def test_calibrate_help_loads_only_its_own_command():
    """`handeye calibrate --help` loads no numerical library, rosbags or matplotlib, and no
    other subcommand's module."""
    loaded = _loaded_by(
        "from handeye.cli.main import main\n"
        "try:\n    main(['calibrate', '--help'])\nexcept SystemExit:\n    pass"
    )
    assert not {m.split(".")[0] for m in loaded} & set(HEAVY)
    assert not {f"handeye.cli.{c}" for c in ("demo", "plan", "dataset", "capture")} & loaded


def test_a_pose_only_run_without_report_loads_no_opencv_matplotlib_or_rosbags(tmp_path):
    """`handeye calibrate` on a pose-only data set with --no-html loads neither OpenCV (no
    images), matplotlib (no report) nor rosbags (no bag)."""
    import numpy as np

    from handeye.io import Dataset, save_native
    from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture

    rng = np.random.default_rng(3)
    cap = simulate_capture(random_camera_poses(8, rng), rng, "eye_in_hand", NoiseModel())
    views = [f"v{i}" for i in range(8)]
    poses = Dataset(
        "poses", "eye_in_hand", cap.T_base_flange, cap.T_cam_target, None, views, None, None, "."
    )
    folder = save_native(poses, tmp_path / "poses")
    args = [str(folder), "--out", str(tmp_path / "out"), "--quiet", "--no-heldout", "--no-html"]
    loaded = _loaded_by(
        f"from handeye.cli.main import main\nassert main({['calibrate', *args]!r}) == 0"
    )
    assert not {m.split(".")[0] for m in loaded} & {"cv2", "matplotlib", "rosbags"}


def test_no_command_prints_help(capsys):
    """Without a subcommand the CLI prints help and exits with 2."""
    assert main([]) == 2
    assert "usage: handeye" in capsys.readouterr().out


@pytest.mark.slow
def test_demo_runs_and_prints_every_method(demo_eye_to_hand):
    """`handeye demo` on a small capture prints a row per method with finite errors."""
    code, _, out = demo_eye_to_hand
    assert code == 0
    for name in ("tsai", "park", "horaud", "andreff", "daniilidis", "shah", "li"):
        assert f"\n{name} " in out
    assert "T_base_cam" in out and "nan" not in out


def test_handeye_error_is_one_line_with_exit_code_1(capsys):
    """A HandEyeError becomes one line on stderr and exit code 1."""
    assert main(["demo", "--views", "2"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "need at least 3 views" in err
