"""One grammar across the subcommands: --help snapshots (plain text, defaults shown), the pose
options' quaternion order, easy_handeye's setup names, -V, and the bash completion script run
by bash itself."""

from __future__ import annotations

import contextlib
import io
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from handeye.cli.args import pose_from_text
from handeye.cli.completion import bash_script
from handeye.cli.main import SUBCOMMANDS, build_parser, main
from handeye.errors import InvalidArgumentError

SNAPSHOTS = Path(__file__).parent / "help"
#: Regenerate the snapshots: HANDEYE_UPDATE_HELP=1 pytest tests/cli/test_grammar.py
UPDATE = os.environ.get("HANDEYE_UPDATE_HELP") == "1"
COMMANDS = [(), *((c,) for c in SUBCOMMANDS), ("dataset", "init")]


def _help(words: tuple[str, ...], monkeypatch) -> str:
    monkeypatch.setenv("COLUMNS", "100")  # argparse wraps at the terminal's width
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        main([*words, "--help"])
    return out.getvalue()


@pytest.mark.parametrize("words", COMMANDS, ids=lambda w: "-".join(w) or "handeye")
def test_help_snapshot(words, monkeypatch):
    """Each --help equals its snapshot (tests/cli/help/); a change of an option shows up here
    and is reviewed with the snapshot's diff."""
    text = _help(words, monkeypatch)
    path = SNAPSHOTS / (("-".join(words) or "handeye") + ".txt")
    if UPDATE:
        path.parent.mkdir(exist_ok=True)
        path.write_text(text, encoding="utf-8")
    assert path.is_file(), f"no snapshot {path}: run with HANDEYE_UPDATE_HELP=1"
    assert text == path.read_text(encoding="utf-8")


@pytest.mark.parametrize("words", COMMANDS, ids=lambda w: "-".join(w) or "handeye")
def test_help_is_plain_text_with_defaults(words, monkeypatch):
    """No docstring markup in any --help, and every option that has a default says it."""
    text = _help(words, monkeypatch)
    assert "``" not in text and not re.search(r":[a-z]+:`", text), text
    parser = build_parser()
    for w in words:
        parser = next(
            a.choices[w] for a in parser._actions if getattr(a, "choices", None) and w in a.choices
        )
    for action in parser._actions:
        if action.option_strings and action.default not in (None, False, "==SUPPRESS==", []):
            if action.nargs != 0:
                flag = action.option_strings[0]  # its help's line starts with it
                block = text[text.index(f"\n  {flag} ") + 1 :].split("\n  -", 1)[0]
                assert "default" in block, (flag, block)


def test_pose_options_take_ros_order_or_the_stated_one():
    """x y z qx qy qz qw by default (ROS's order), w first with --quat-order wxyz: the same
    pose; the other order's quaternion is refused in words naming the option."""
    xyzw = ["0.1", "0.2", "0.3", "0", "0", "0.7071068", "0.7071068"]
    wxyz = ["0.1", "0.2", "0.3", "0.7071068", "0", "0", "0.7071068"]
    T = pose_from_text(xyzw, "xyzw", "--hand-eye")
    np.testing.assert_allclose(T, pose_from_text(wxyz, "wxyz", "--hand-eye"), atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-6)
    with pytest.raises(InvalidArgumentError, match="--hand-eye: QX = x is not a finite number"):
        pose_from_text([*xyzw[:3], "x", *xyzw[4:]], "xyzw", "--hand-eye")
    with pytest.raises(InvalidArgumentError, match=r"norm 1\.41421.*--quat-order xyzw"):
        pose_from_text(["0", "0", "0", "1", "0", "0", "1"], "xyzw", "--board-pose")


def test_plan_and_calibrate_share_the_pose_grammar(tmp_path):
    """plan --board-pose and calibrate --camera-link-to-optical take the same seven numbers,
    x y z qx qy qz qw, and the same --quat-order."""
    parser = build_parser()
    plan = parser.parse_args(["plan", "--board-pose", *"0.5 0 0 0 0 0 1".split()])
    link = "0 0.015 0 -0.5 0.5 -0.5 0.5".split()
    cal = parser.parse_args(["calibrate", "ds", "--out", "o", "--camera-link-to-optical", *link,
                             "--quat-order", "wxyz"])  # fmt: skip
    assert plan.board_pose == "0.5 0 0 0 0 0 1".split() and plan.quat_order == "xyzw"
    assert len(cal.camera_link_to_optical) == 7 and cal.quat_order == "wxyz"
    assert parser.parse_args(["plan", "--out", "p.json"]).output == "p.json"
    assert parser.parse_args(["plan", "--output", "p.json"]).output == "p.json"
    assert parser.parse_args(["plan", "--base-link", "b", "--flange-frame", "t"]).tip_link == "t"


@pytest.mark.parametrize(("given", "setup"), [("eye_on_hand", "eye_in_hand"),
                                               ("eye_on_base", "eye_to_hand")])  # fmt: skip
def test_easy_handeye_setup_names_are_taken(given, setup):
    """--setup takes easy_handeye's eye_on_hand / eye_on_base on every subcommand that has it;
    a misspelling is argparse's usage error, naming the allowed values."""
    parser = build_parser()
    init = ["dataset", "init", "d", "--target", "t"]
    for argv in (["plan"], ["calibrate", "ds", "--out", "o"], ["demo"], init):
        assert parser.parse_args([*argv, "--setup", given]).setup == setup
    err = io.StringIO()
    with contextlib.redirect_stderr(err), pytest.raises(SystemExit):
        parser.parse_args(["plan", "--setup", "eye_at_hand"])
    assert "eye_on_base" in err.getvalue() and "'eye_at_hand'" in err.getvalue()


def test_version_short_and_long(capsys):
    for flag in ("-V", "--version"):
        with pytest.raises(SystemExit):
            main([flag])
        assert re.fullmatch(r"handeye \S+\n", capsys.readouterr().out)


@pytest.mark.skipif(shutil.which("bash") is None, reason="bash not installed")
@pytest.mark.parametrize(
    ("line", "expected"),
    [
        ("handeye ca", {"calibrate", "capture"}),
        ("handeye plan --quat", {"--quat-order"}),
        ("handeye plan --setup eye_o", {"eye_on_hand", "eye_on_base"}),
        ("handeye calibrate --rob", {"--robust"}),
        ("handeye dataset i", {"init"}),
        ("handeye dataset init --pose-t", {"--pose-table"}),
        ("handeye completion b", {"bash"}),
    ],
)
def test_bash_completion_completes(line, expected):
    """The generated script, sourced by bash, completes subcommands, options and choices
    (COMP_WORDS set as bash sets them for the line typed so far)."""
    words = line.split(" ")
    script = bash_script(build_parser())
    driver = (
        f"{script}\nCOMP_WORDS=({' '.join(words)}); COMP_CWORD={len(words) - 1}; _handeye; "
        'printf "%s\\n" "${COMPREPLY[@]}"'
    )
    out = subprocess.run(["bash", "-c", driver], capture_output=True, text=True, check=True)
    assert set(out.stdout.split()) == expected, out.stdout


def test_completion_command_prints_the_script(capsys):
    assert main(["completion", "bash"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("# bash completion of handeye") and "complete -o filenames" in text
    assert main(["completion", "zsh"]) == 0
    assert capsys.readouterr().out.startswith("autoload -U bashcompinit && bashcompinit\n")


@pytest.mark.skipif(shutil.which("bash") is None, reason="bash not installed")
def test_output_piped_into_head_is_no_traceback(tmp_path):
    """``handeye plan ... | head -2``: the reader leaves after two lines; the command finishes
    quietly (no BrokenPipeError traceback) and still writes its plan."""
    import sys

    import handeye

    src = str(Path(handeye.__file__).parents[1])
    out = tmp_path / "p.json"
    cmd = f"{sys.executable} -m handeye plan --views 8 --trials 0 -o {out} | head -2"
    env = {**os.environ, "PYTHONPATH": src}
    run = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, env=env)
    assert run.stdout.count("\n") == 2 and run.stderr == "", run.stderr
    assert out.is_file()


def test_warnings_are_one_line_each_once(capsys):
    """A HandEyeWarning inside a command prints as 'handeye CMD: warning: ...', one line, each
    text once however often it is raised."""
    import warnings

    from handeye.cli.main import _warnings_as_lines
    from handeye.errors import HandEyeWarning

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        with _warnings_as_lines("demo"):
            for _ in range(3):
                warnings.warn("only 3 views:\ncapture at least 5", HandEyeWarning, stacklevel=1)
    err = capsys.readouterr().err
    assert err == "handeye demo: warning: only 3 views: capture at least 5\n"


@pytest.mark.slow
def test_demo_of_five_views_does_not_say_four(demo_eye_to_hand):
    """The held-out folds hold one view less: their view-count advice is not the user's."""
    _, _, stdout = demo_eye_to_hand
    assert "only 4 views" not in stdout


def test_method_table_columns_align_with_long_names(capsys):
    """A refiner's name longer than the default column (lsq-reproj(daniilidis)) widens the
    method column: every row's numbers start under their header."""
    from types import SimpleNamespace

    from handeye.cli.calibrate import print_table

    m = SimpleNamespace(spread_mm=1.0, spread_deg=0.1, heldout_px=None, heldout=None,
                        uncertainty=None)  # fmt: skip
    methods = {"park": m, "lsq-reproj(daniilidis)": m}
    result = SimpleNamespace(methods=methods, method="park", uncertainty=None, view_names=[],
                             notes=[], suspects=[])  # fmt: skip
    print_table(result)
    lines = capsys.readouterr().out.splitlines()
    col = lines[0].index("spread_mm") + len("spread_mm")
    assert all(line[col - 4 : col] == "1.00" for line in lines[1:3]), lines
