"""Hostile and careless inputs, round 2 (issue 24): broken or wrong outputs and URDFs. Each
case reproduced as found, its refusal or handling checked, and that nothing of the user's was
touched."""

from __future__ import annotations

import csv
import json
import re
from contextlib import nullcontext
from pathlib import Path

import lxml.html
import numpy as np
import pytest
import yaml
from test_hardening import FAST, NOISE, _fail, _native

import handeye
from handeye.cli.main import main
from handeye.errors import HandEyeWarning, InvalidArgumentError
from handeye.geometry.se3 import invert, pose_distance
from handeye.io.bag import load_bag
from handeye.io.dataset import Dataset
from handeye.io.ros import RosFrames
from handeye.kinematics import PANDA, UR5E, forward_kinematics, geometric_jacobian, solve_ik
from handeye.kinematics.urdf import load_urdf
from handeye.pipeline import run_pipeline
from handeye.report.html import render_html
from handeye.report.names import script_json, view_anchor
from handeye.simulation import default_ground_truth, random_camera_poses, simulate_capture
from handeye.simulation.streams import stop_and_go
from report.test_report_chromium import CHROMIUM, _chromium
from urdf_samples import model_urdf

# ------------------------------------------------------------------ frame names as tf2 takes them


@pytest.mark.parametrize(
    "option, value, fix",
    [
        ("--flange-frame", "/tool0", "'tool0'"),
        ("--base-frame", "/robot1/base_link", "'robot1/base_link'"),
        ("--camera-frame", "camera optical", "'camera_optical'"),
    ],
)
def test_frame_names_as_tf2_takes_them(tmp_path, capsys, option, value, fix) -> None:
    """``--flange-frame /tool0`` (tf2 refuses a leading '/': the camera would hang under a frame
    the robot does not publish) is refused in one line naming the fix, before any work: the
    data set is not read further and no --out is written."""
    data = _native(tmp_path / "data")
    before = {p: p.read_bytes() for p in data.rglob("*") if p.is_file()}
    out = tmp_path / "out"
    head = rf"^handeye calibrate: error: \w+ frame \({option}\): {value!r} is not a ROS frame name"
    err = _fail(capsys, ["calibrate", str(data), "--out", str(out), option, value, *FAST], head)
    assert err.rstrip().endswith(fix) and ("leading '/'" in err) == value.startswith("/"), err
    assert not out.exists()
    assert {p: p.read_bytes() for p in data.rglob("*") if p.is_file()} == before


def test_frame_names_in_the_api() -> None:
    """The same rule in the library (RosFrames, which every writer of frames takes); names tf2
    takes pass."""
    with pytest.raises(InvalidArgumentError, match=r"leading '/'.*give 'tool0'$"):
        RosFrames(flange="/tool0")
    with pytest.raises(InvalidArgumentError, match=r"'/' is not a ROS frame name: use letters"):
        RosFrames(camera="/")
    with pytest.raises(InvalidArgumentError, match=r"^camera .{,250}$"):
        RosFrames(camera="x" * 10_000 + " ")
    assert RosFrames("robot1/base_link", "_tool0", "cam/optical_frame").flange == "_tool0"


# ------------------------------------------------------------------ hostile names in the report

#: View (image file) names an attacker tried ("/" cannot be in a file name: the data set's name
#: and a note carry "</script>", the data set's name U+2028 and U+2029).
HOSTILE = [
    "<!--<script>.png",
    "<script>alert(1)<\\script>&lt;.png",
    "]]>&amp;<![CDATA[.png",
    "\"quoted\" 'single' $\\frac{$.png",
    "a&b <img src=x onerror=alert(1)>.png",
]


def test_script_json_of_hostile_strings() -> None:
    """The 3-D view's data holds no ``<``, ``>``, ``&``, U+2028 or U+2029 as itself, and reads
    back as the same strings."""
    data = {"views": [{"name": s} for s in [*HOSTILE, "</script>", "<script", "]]>", "\u2028"]]}
    blob = script_json(data)
    assert not set("<>&\u2028\u2029") & set(blob)
    assert json.loads(blob) == data
    assert view_anchor("a b") != view_anchor("a_b") and view_anchor("v1.png") == "view-v1.png"
    assert re.fullmatch(r"view-[A-Za-z0-9_.-]+", view_anchor(HOSTILE[0]))


def _hostile_data_set(tmp_path: Path) -> Path:
    """The demo's 5-view eye-in-hand data set with its images (and poses.csv's image column)
    renamed to the first five :data:`HOSTILE` names, and the data set's name and a note hostile
    too."""
    demo = tmp_path / "demo"
    argv = ["demo", "--out", str(demo), "--quiet", "--setup", "eye_in_hand", "--views", "5"]
    assert main(argv) == 0
    data = demo / "dataset"
    with (data / "poses.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    for row, name in zip(rows[1:], HOSTILE, strict=False):
        (data / "images" / row[0]).rename(data / "images" / name)
        row[0] = name
    with (data / "poses.csv").open("w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerows(rows)
    cfg = yaml.safe_load((data / "dataset.yaml").read_text(encoding="utf-8"))
    cfg["name"] = "<!--<script>\u2028\u2029"
    cfg["notes"] = ["</script><!--<script>"]
    (data / "dataset.yaml").write_text(yaml.safe_dump(cfg), encoding="utf-8")
    return data


#: Every section of the report, in order (the convergence section is drawn when a refiner moved).
SECTIONS = [
    "Notes",
    "Views that disagree with the others",
    "Per-view residuals",
    "Frames in 3-D (base frame)",
    "Spread of T_base_target",
    "Methods",
    "Refinement convergence",
    "Intrinsics",
    "Views left out",
    "Every view: detected and reprojected corners",
]


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (Debian package 'chromium')")
def test_hostile_view_names_keep_every_section_of_the_report(tmp_path) -> None:
    """Views named ``<!--<script>.png``, ``</script><b>...``, ``]]>...``, quotes, U+2028 and
    a data set and note named so too: headless Chromium's DOM of the report holds every
    section after the 3-D view, every view's thumbnail, the 3-D view drawn by its script (which
    sets data-drawn) with every view's name as the user gave it, and no console error; the data
    set's files are untouched."""
    data = _hostile_data_set(tmp_path)
    before = {p: p.read_bytes() for p in data.rglob("*") if p.is_file()}
    out = tmp_path / "out"
    argv = ["calibrate", str(data), "--out", str(out), "--quiet", "--no-heldout"]
    assert main([*argv, "--refiner", "lsq-pose"]) == 0
    assert {p: p.read_bytes() for p in data.rglob("*") if p.is_file()} == before
    dom, console = _chromium((out / "report.html").resolve().as_uri(), "--dump-dom")
    assert console == [], console
    root = lxml.html.fromstring(dom)
    titles = [h.text_content() for h in root.iter("h2")]
    assert [t for t in titles if t in SECTIONS] == [t for t in SECTIONS if t in titles]
    assert set(SECTIONS) - set(titles) <= {"Refinement convergence"}, titles
    thumbs = root.xpath("//figure[@class='thumb']")
    assert [f.find("img").get("alt") for f in thumbs] == HOSTILE
    scene = root.get_element_by_id("scene3d")
    assert int(scene.get("data-drawn")) > 5 * 6
    options = [o.text_content() for o in scene.iter("option")][1:]
    assert sorted(options) == sorted(HOSTILE)
    assert root.find(".//h1").text_content() == "Hand-eye calibration: <!--<script>\u2028\u2029"
    assert "</script><!--<script>" in [li.text_content() for li in root.iter("li")]


def test_hostile_and_long_view_names_in_a_pose_only_report() -> None:
    """Without a browser: a pose-only report of views named hostile, one 10,000 characters of
    ``$x$``, renders (no name is taken as markup or math, and a figure makes room for 40
    characters at most); its 3-D data reads back as the names and every section is there."""
    rng = np.random.default_rng(3)
    cap = simulate_capture(random_camera_poses(8, rng), rng)
    names = [*HOSTILE, "</script><!--", "$x$" * 3000, "v7"]
    ds = Dataset(
        name="</script>",
        setup=cap.setup,
        T_base_flange=cap.T_base_flange,
        T_cam_target=cap.T_cam_target,
        image_paths=None,
        view_names=names,
        camera=None,
        target=None,
        source=Path("sim"),
    )
    page = render_html(run_pipeline(ds, heldout=False, robust="none"))
    root = lxml.html.fromstring(page)
    blob = root.get_element_by_id("scene3d-data").text
    assert [v["name"] for v in json.loads(blob)["views"]] == names
    titles = [h.text_content() for h in root.iter("h2")]
    assert {"Methods", "Intrinsics", "Views left out"} <= set(titles)
    assert len(page) < 2_000_000


# ------------------------------------------------------------------ URDFs: mimic joints, C++ noise


def _mimic_urdf(tmp_path: Path, robot, name: str, joint: str, mimic: str) -> tuple[Path, Path]:
    """``robot``'s URDF as written (tests/urdf_samples.py) and a copy with ``<mimic mimic/>`` in
    ``joint``."""
    text = model_urdf(robot, name)
    plain, coupled = tmp_path / f"{name}.urdf", tmp_path / f"{name}_mimic.urdf"
    plain.write_text(text)
    end = text.index("</joint>", text.index(f'<joint name="{joint}"'))
    coupled.write_text(text[:end] + f"<mimic {mimic}/>" + text[end:])
    return plain, coupled


def test_mimic_joint_follows_its_master(tmp_path) -> None:
    """A UR5e whose joint_6 mimics joint_5 (-1 * q5 + 0.3): five joints in q, the forward
    kinematics that of the six-joint chain with q6 = -q5 + 0.3, the Jacobian that of finite
    differences, and the IK of a reachable pose a solution that reproduces it."""
    plain, coupled = _mimic_urdf(
        tmp_path, UR5E, "arm", "joint_6", 'joint="joint_5" multiplier="-1" offset="0.3"'
    )
    free, full = load_urdf(coupled, "base_link", "tool0"), load_urdf(plain, "base_link", "tool0")
    assert free.n_joints == 5 and free.joint_names == tuple(f"joint_{i}" for i in range(1, 6))
    assert "joint_6 = -1 * joint_5 + 0.3 rad, mimic" in free.description
    q = np.random.default_rng(0).uniform(-2, 2, (4, 5))
    q6 = np.column_stack([q, 0.3 - q[:, 4]])
    np.testing.assert_allclose(
        forward_kinematics(free, q), forward_kinematics(full, q6), atol=1e-12
    )
    J, h = geometric_jacobian(free, q[0]), 1e-6
    for k in range(5):
        dq = np.zeros(5)
        dq[k] = h
        T1, T0 = forward_kinematics(free, q[0] + dq), forward_kinematics(free, q[0] - dq)
        np.testing.assert_allclose(J[3:, k], (T1[:3, 3] - T0[:3, 3]) / (2 * h), atol=1e-7)
    sol = solve_ik(free, forward_kinematics(free, q[1]))
    assert sol.reachable and sol.q is not None and sol.q.shape == (5,)
    np.testing.assert_allclose(
        forward_kinematics(free, sol.q), forward_kinematics(free, q[1]), atol=1e-6
    )


def test_plan_honours_a_mimic_joint(tmp_path, capsys) -> None:
    """``plan --urdf`` of a Panda whose joint_3 mimics joint_1 (0.5 * q1 + 0.1) says so, plans
    six joints per view, and every reachable view's joints put the seven-joint chain (joint_3
    from the rule) at the view's flange pose: not the unconstrained plan."""
    plain, coupled = _mimic_urdf(
        tmp_path, PANDA, "panda", "joint_3", 'joint="joint_1" multiplier="0.5" offset="0.1"'
    )
    out = tmp_path / "plan.json"
    argv = ["plan", "--urdf", str(coupled), "--base-link", "base_link", "--tip-link", "tool0"]
    # Exit 1: one view's pose is out of the coupled arm's reach (plan's code for "not every
    # view reachable"); the seven-joint Panda of the plain file reaches all six.
    assert main([*argv, "--views", "6", "--trials", "20", "-o", str(out)]) == 1
    assert "joint_3 = 0.5 * joint_1 + 0.1 rad, mimic" in capsys.readouterr().out
    plan = json.loads(out.read_text())
    views = [v for v in plan["views"] if v["reachable"]]
    assert plan["n_joints"] == 6 and len(views) == 5
    full = load_urdf(plain, "base_link", "tool0")
    for v in views:
        q = np.asarray(v["joints_rad"])
        q7 = np.r_[q[:2], 0.5 * q[0] + 0.1, q[2:]]
        np.testing.assert_allclose(
            forward_kinematics(full, q7)[:3, 3], v["flange_position_m"], atol=1e-5
        )


def test_mimic_joint_that_cannot_be_honoured_is_refused(tmp_path, capsys) -> None:
    """A mimic joint on the chain whose master is off it: one line naming both, nothing
    written."""
    _, coupled = _mimic_urdf(tmp_path, UR5E, "arm", "joint_6", 'joint="camera_mount_fixed"')
    out = tmp_path / "plan.json"
    argv = ["plan", "--urdf", str(coupled), "--base-link", "base_link", "--tip-link", "tool0"]
    _fail(
        capsys,
        [*argv, "-o", str(out)],
        r"joint 'joint_6' on the chain mimics 'camera_mount_fixed', not on the chain base_link "
        r"-> tool0: not supported",
    )
    assert not out.exists()


@pytest.mark.parametrize(
    "text, reason",
    [
        (
            '<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
            '<parent link="a"/><child link="b"/></joint></robot>',
            r"joint 'j': a revolute joint needs a <limit>: not a valid URDF",
        ),
        ('<robot name="x"><link name="a"', r"is not XML \(unclosed token"),
        ("<sdf/>", r"has root <sdf>, a URDF has <robot>"),
    ],
)
def test_bad_urdf_is_one_line_without_the_parsers_own_output(
    tmp_path, capfd, text, reason
) -> None:
    """A URDF that urdfdom refuses (it prints its errors from C++ on the process's stderr) or
    that is not XML: only our line on stderr (the file descriptor, not just sys.stderr), with
    the reason in it; nothing written."""
    urdf, out = tmp_path / "bad.urdf", tmp_path / "plan.json"
    urdf.write_text(text)
    argv = ["plan", "--urdf", str(urdf), "--base-link", "a", "--tip-link", "b", "-o", str(out)]
    assert main(argv) == 1
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and err.startswith("handeye plan: error: "), err
    assert re.search(reason, err), err
    assert not out.exists() and urdf.read_text() == text


# ------------------------------------------------------------------ bags: one pose per stop


def test_bag_with_one_tracker_pose_per_stop_gives_one_view_per_stop(tmp_path, capsys) -> None:
    """A tracker that publishes the board's pose once per robot stop (tf at 50 Hz, the robot
    moving between stops): every stop is a view (it was 1 view in all, no reason given: the
    still frames were one run), each paired with its stop's robot pose; the bag untouched."""
    pytest.importorskip("rosbags")
    from handeye.io.bag_write import BagContent, write_bag

    rng = np.random.default_rng(14)
    X, Y = default_ground_truth("eye_in_hand")
    stops = Y @ random_camera_poses(8, rng) @ invert(X)
    motion = stop_and_go(stops, 0.4, 0.3)
    t_r = np.arange(0.0, motion.duration_s, 0.02)
    t_c = 0.2 + 0.7 * np.arange(8)  # each stop's middle
    content = BagContent(
        tf=[
            (float(t), "base_link", "tool0", T)
            for t, T in zip(t_r, motion.pose_at(t_r), strict=True)
        ],
        target_poses=list(zip(t_c, invert(motion.pose_at(t_c) @ X) @ Y, strict=True)),
    )
    bag = write_bag(tmp_path / "capture", content)
    before = {p: p.read_bytes() for p in bag.rglob("*") if p.is_file()}
    ds = load_bag(bag, target_pose_topic="/target_pose")
    assert len(ds.view_names) == 8 and "8 stops, one view each" in ds.notes[0]
    np.testing.assert_allclose(ds.T_base_flange, stops, atol=1e-9)
    out = tmp_path / "out"
    argv = ["calibrate", str(bag), "--target-pose-topic", "/target_pose", "--out", str(out)]
    assert main([*argv, *FAST]) == 0
    assert "capture: eye_in_hand, 8 views used" in capsys.readouterr().out
    assert {p: p.read_bytes() for p in bag.rglob("*") if p.is_file()} == before


def test_bag_with_fewer_than_three_stops_says_why(tmp_path, capsys) -> None:
    """A pose bag whose robot stays at one pose (30 frames, all still): one line saying how
    many frames were still and how many stops they make, and what to do (it said "1 usable
    views, need at least 3"); nothing written."""
    pytest.importorskip("rosbags")
    from handeye.io.bag_write import BagContent, write_bag

    X, Y = default_ground_truth("eye_in_hand")
    T = Y @ random_camera_poses(1, np.random.default_rng(1))[0] @ invert(X)
    content = BagContent(
        tf=[(0.02 * k, "base_link", "tool0", T) for k in range(150)],
        target_poses=[(0.1 * k, invert(T @ X) @ Y) for k in range(1, 30)],
    )
    bag, out = write_bag(tmp_path / "capture", content), tmp_path / "out"
    argv = ["calibrate", str(bag), "--target-pose-topic", "/target_pose", "--out", str(out)]
    _fail(
        capsys,
        [*argv, *FAST],
        r"capture: /target_pose: 29 frames considered, 29 kept as still, .*; these make 1 "
        r"stop\(s\) of the robot \(base_link -> tool0 in tf\), one view each: a calibration "
        r"needs the robot still at 3 or more poses",
    )
    assert not out.exists()


# ------------------------------------------------------------------ API: unknown scale, robust


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
@pytest.mark.parametrize("factor", [0.5, 1000.0])
def test_estimated_scale_with_ransac_recovers_x(setup, factor) -> None:
    """``calibrate(scale="estimate", robust="ransac")`` on board poses whose translations are
    off by one factor (x0.5: a board size; x1000: millimetres) and one view 50 mm off: the
    factor found (result.scale = 1 / factor to 0.5 %), X within 3 mm and 0.2 deg of the truth,
    the bad view left out (it returned scale 1.0 and X 335 mm instead of 80 mm in an attack
    report; already handled on main since issue 11: this test shows it)."""
    rng = np.random.default_rng(7)
    cap = simulate_capture(random_camera_poses(15, rng), rng, setup, NOISE)
    C = cap.T_cam_target.copy()
    C[:, :3, 3] *= factor
    C[3, :3, 3] += 0.05 * factor
    mm = pytest.warns(HandEyeWarning, match="millimetres") if factor > 1 else nullcontext()
    with mm:
        res = handeye.calibrate(
            cap.T_base_flange, C, setup=setup, method="park", robust="ransac", scale="estimate"
        )
    assert res.scale * factor == pytest.approx(1.0, rel=5e-3)
    rot, pos = pose_distance(res.X, cap.X_true)
    assert pos < 3e-3 and np.degrees(rot) < 0.2
    assert not res.inliers[3] and res.inliers.sum() == 14
