"""The guided capture's parts: the data set written view by view, the frame checks, the
stillness test, the session's refusals, the optional sources' contract (fake modules), the
server's token, and the command line's refusals."""

from __future__ import annotations

import json
import sys
import types
import urllib.error
import urllib.request

import numpy as np
import pytest

from handeye.capture import (
    CaptureRefused,
    CaptureSession,
    FrameLimits,
    SimulatedCell,
    Stillness,
    TablePoseSource,
    check_frame,
    open_store,
)
from handeye.capture.optional_sources import Ros2ImageSource, Ros2TfPoseSource, UrRtdePoseSource
from handeye.capture.quality import edge_blur_px
from handeye.capture.server import CaptureServer
from handeye.cli.main import main
from handeye.errors import DatasetError, InvalidArgumentError, MissingDependencyError
from handeye.geometry.se3 import make_transform
from handeye.io import load_native
from handeye.io.poses import PRESETS, write_pose_table
from handeye.simulation.render import render_view

#: Exact round trips (the pose tables keep 17 digits).
EXACT = 1e-9


@pytest.fixture
def cell(rng):
    """A simulated cell whose moves end at once."""
    return SimulatedCell(rng=rng, speed_rad_s=np.inf)


def _store(tmp_path, cell, **kw):
    return open_store(tmp_path / "cap", cell.setup, cell.camera_dict(), cell.target_dict(), **kw)


def _session(tmp_path, cell, **kw):
    limits = FrameLimits(still_s=0.0)
    return CaptureSession(_store(tmp_path, cell), cell, cell.image_source(), limits=limits,
                          mover=cell, **kw)  # fmt: skip


def test_store_writes_a_native_data_set_view_by_view(tmp_path, cell, rng):
    """Each added view is at once in a data set load_native reads (poses to 1e-9, joints in
    joints.csv), with no temporary file left; --resume reads the views back."""
    store = _store(tmp_path, cell)
    image = cell.read_image().image
    F = [make_transform(np.eye(3), [0.1 * i, 0.2, 0.3]) for i in range(3)]
    for i, T in enumerate(F):
        store.add(image, T, np.full(6, 0.1 * i))
        ds = load_native(store.folder)
        assert len(ds.T_base_flange) == i + 1
        np.testing.assert_allclose(ds.T_base_flange, np.stack(F[: i + 1]), atol=EXACT)
    assert [p.name for p in ds.image_paths] == ["view_000.png", "view_001.png", "view_002.png"]
    assert not [p for p in store.folder.rglob(".*")], "a temporary file was left"
    again = _store(tmp_path, cell, resume=True)
    assert again.names == store.names
    np.testing.assert_allclose(again.q[2], np.full(6, 0.2), atol=EXACT)


def test_store_refuses_a_folder_with_files_unless_resume_or_overwrite(tmp_path, cell):
    """A non-empty --out is refused (naming --resume and --overwrite); --resume of a folder
    that is no capture is refused; --overwrite deletes nothing a capture did not write (the
    user's file named), and empties an earlier capture."""
    out = tmp_path / "cap"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    with pytest.raises(InvalidArgumentError, match=r"already holds files \(mine.txt\).*--resume"):
        _store(tmp_path, cell)
    with pytest.raises(DatasetError, match="holds no dataset.yaml"):
        _store(tmp_path, cell, resume=True)
    with pytest.raises(InvalidArgumentError, match=r"holds files no capture wrote \(mine.txt\)"):
        _store(tmp_path, cell, overwrite=True)
    assert (out / "mine.txt").read_text() == "keep"
    (out / "mine.txt").unlink()
    store = _store(tmp_path, cell)
    store.add(cell.read_image().image, make_transform(np.eye(3), [0.1, 0.2, 0.3]), None)
    (out / "images" / "holiday.jpg").write_text("mine")
    with pytest.raises(InvalidArgumentError, match=r"no capture wrote \(images/holiday.jpg\)"):
        _store(tmp_path, cell, overwrite=True)
    (out / "images" / "holiday.jpg").unlink()
    _store(tmp_path, cell, overwrite=True)
    assert list(out.iterdir()) == []


def test_overwrite_empties_a_capture_whose_calibration_was_killed(tmp_path, cell):
    """What the calibration's writer leaves beside calibration/ when it is killed (its lock
    file and staging folder) is the capture's own: --overwrite removes it with the rest; a
    look-alike name that writer never makes is still the user's."""
    from handeye.io.output_folder import OutputFolder

    out = tmp_path / "cap"
    store = _store(tmp_path, cell)
    store.add(cell.read_image().image, make_transform(np.eye(3), [0.1, 0.2, 0.3]), None)
    folder = OutputFolder(out / "calibration", overwrite=True, option="calibration")
    folder.__enter__()  # a run killed inside its calibration: never committed nor released
    left = sorted(p.name for p in out.iterdir() if p.name.startswith("."))
    assert left and all(n.startswith(".calibration.") for n in left), left
    folder.lock.release()
    (out / ".calibration.partial-notours").write_text("mine")
    with pytest.raises(InvalidArgumentError, match=r"no capture wrote \(.calibration.partial-no"):
        _store(tmp_path, cell, overwrite=True)
    (out / ".calibration.partial-notours").unlink()
    _store(tmp_path, cell, overwrite=True)
    assert list(out.iterdir()) == []


def _check(cell, T_cam_target, rng, still=1.0, blur=0.8, previous=None):
    img = render_view(cell.board, cell.camera, T_cam_target, rng, blur=blur, noise_sigma=1.0)
    return check_frame(img, cell.board.chessboard(), cell.camera.K, cell.camera.dist_coeffs,
                       FrameLimits(), still_for_s=still, previous_uv=previous)  # fmt: skip


def test_frame_checks_say_why_a_frame_is_not_usable(cell, rng):
    """The overhead view is usable; blurred (edge blur measured within 0.3 px of the rendered
    blur), too far, partly out of view, robot moving and image moving are each named."""
    T = cell.T_cam_target()
    good = _check(cell, T, rng)
    assert good.usable and good.reasons == [] and good.T_cam_target is not None
    blurred = _check(cell, T, rng, blur=4.0)
    assert any(r.startswith("blurred") for r in blurred.reasons)
    assert abs(blurred.blur_px - 4.0) < 0.3
    far = _check(cell, make_transform(T[:3, :3], T[:3, 3] * 5.0), rng)
    assert any(r.startswith("too far") for r in far.reasons), far.reasons
    edge = make_transform(T[:3, :3], T[:3, 3] + [0.24, 0.0, 0.0])
    partial = _check(cell, edge, rng)
    assert not partial.usable
    assert any("partly out of view" in r or "not found" in r for r in partial.reasons)
    moving = _check(cell, T, rng, still=0.1)
    assert moving.reasons == ["moving: robot still for 0.1 s of 0.5 s"]
    shifted = _check(cell, T, rng, previous=good.uv + [3.0, 0.0])
    assert shifted.reasons == ["moving: the target moved 3.0 px since the last frame"]


def test_edge_blur_of_a_blurred_chessboard_is_its_sigma():
    """A chessboard of 25 px squares blurred by a Gaussian of sigma 2, 3, 4 px measures that
    sigma within 0.15 px (measured 2.12, 3.08, 4.04: the centred differences read the steepest
    slope a little low)."""
    from scipy.ndimage import gaussian_filter

    y, x = np.mgrid[0:200, 0:200]
    board = (((x // 25) + (y // 25)) % 2) * 180 + 40.0
    for sigma in (2.0, 3.0, 4.0):
        assert abs(edge_blur_px(gaussian_filter(board, sigma)) - sigma) < 0.15


def test_stillness_counts_from_the_last_motion_and_a_commanded_move():
    """Still time grows while the pose holds, restarts at a motion beyond the limits (a slow
    creep included) and at reset()."""
    s = Stillness(FrameLimits(still_mm=0.5, still_deg=0.1))
    T = np.eye(4)
    assert s.update(T, 0.0) == 0.0
    assert s.update(T, 1.0) == 1.0
    creep = [make_transform(np.eye(3), [0.0003 * k, 0, 0]) for k in range(1, 4)]
    assert s.update(creep[0], 2.0) == 2.0  # 0.3 mm from the held pose: still
    assert s.update(creep[1], 3.0) == 0.0  # 0.6 mm from it: moved
    s.reset()
    assert s.update(creep[1], 4.0) == 0.0


def test_session_captures_refuses_and_suggests(tmp_path, cell):
    """A usable frame is captured and written; the same pose again is refused as a duplicate;
    a moving robot is refused with its reason; after the first view there are suggestions the
    simulated robot can move to, and the sigmas are finite from the third view."""
    s = _session(tmp_path, cell)
    assert s.capture() == "view_000.png"
    with pytest.raises(CaptureRefused, match="stands where view_000.png was taken"):
        s.capture()
    assert s.guidance is not None and not s.guidance.determined and len(s.guidance.q) >= 2
    for _ in range(2):
        s.move_to_suggestion(0)
        with pytest.raises(CaptureRefused, match="moving: the target moved"):
            s.capture()  # the first frame after the move: the image moved since the last one
        s.capture()
    assert s.guidance.determined and np.all(np.isfinite(s.guidance.sigma_trans_mm))
    state = json.loads(json.dumps(s.state()))
    assert state["views"] == ["view_000.png", "view_001.png", "view_002.png"]
    assert len(state["scene"]["views"]) == 3 and state["guidance"]["suggestions"]
    slow = SimulatedCell(rng=np.random.default_rng(1), speed_rad_s=0.05)
    s2 = CaptureSession(_store(tmp_path / "b", slow), slow, slow.image_source(), mover=slow)
    s2.guidance = s.guidance
    s2.move_to_suggestion(0)
    with pytest.raises(CaptureRefused, match="moving: robot still for"):
        s2.capture()


def test_table_pose_source_reads_the_last_row(tmp_path):
    """A pose table a robot program appends to: read() gives its last pose, in metres."""
    path = tmp_path / "robot.csv"
    T = np.stack([make_transform(np.eye(3), [0.001 * k, 0.5, 0.4]) for k in range(3)])
    write_pose_table(path, T, PRESETS["ur"])
    src = TablePoseSource(path, PRESETS["ur"])
    np.testing.assert_allclose(src.read().T_base_flange, T[-1], atol=EXACT)


def test_optional_sources_name_the_missing_package(monkeypatch):
    """Without rclpy / ur_rtde the sources refuse in one line naming what to install."""
    for name in ("rclpy", "rclpy.executors", "tf2_ros", "rtde_receive", "sensor_msgs.msg"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(MissingDependencyError, match=r"rtde_receive .*ur_rtde \(pip install"):
        UrRtdePoseSource("192.168.0.2")
    with pytest.raises(MissingDependencyError, match="tf2_ros is not importable"):
        Ros2TfPoseSource("base_link", "tool0")
    with pytest.raises(MissingDependencyError, match="sensor_msgs.msg is not importable"):
        Ros2ImageSource("/camera/image_raw")


def test_ur_rtde_source_contract_with_a_fake_module(monkeypatch):
    """RTDE's TCP pose (x, y, z m, rotation vector rad) becomes T_base_flange, its joints q."""
    from scipy.spatial.transform import Rotation

    pose = [0.4, -0.1, 0.3, 0.2, -1.1, 2.9]
    fake = types.ModuleType("rtde_receive")

    class Receive:
        def __init__(self, host):
            self.host = host

        def getActualTCPPose(self):  # noqa: N802 - ur_rtde's name
            return pose

        def getActualQ(self):  # noqa: N802 - ur_rtde's name
            return [0.0, -1.5, 1.2, -1.3, -1.6, 0.1]

        def disconnect(self):
            self.host = None

    fake.RTDEReceiveInterface = Receive
    monkeypatch.setitem(sys.modules, "rtde_receive", fake)
    s = UrRtdePoseSource("10.0.0.5").read()
    np.testing.assert_allclose(s.T_base_flange[:3, 3], pose[:3], atol=EXACT)
    np.testing.assert_allclose(
        s.T_base_flange[:3, :3], Rotation.from_rotvec(pose[3:]).as_matrix(), atol=EXACT
    )
    np.testing.assert_allclose(s.q, [0.0, -1.5, 1.2, -1.3, -1.6, 0.1])


def _fake_ros(monkeypatch, transform):
    """Fake rclpy, tf2_ros and sensor_msgs modules: a tf buffer holding ``transform`` and an
    image topic whose subscription callback the test calls."""
    rclpy = types.ModuleType("rclpy")
    subs = {}

    class Node:
        def create_subscription(self, kind, topic, callback, depth):
            subs[topic] = (kind, callback)
            return topic

        def destroy_subscription(self, sub):
            subs.pop(sub)

    rclpy.ok = lambda: True
    rclpy.create_node = lambda name: Node()
    rtime = types.ModuleType("rclpy.time")
    rtime.Time = lambda: "latest"
    executors = types.ModuleType("rclpy.executors")
    executors.SingleThreadedExecutor = type(
        "Exec", (), {"add_node": lambda self, n: None, "spin": lambda self: None}
    )
    tf2 = types.ModuleType("tf2_ros")
    for e in ("LookupException", "ConnectivityException", "ExtrapolationException"):
        setattr(tf2, e, type(e, (Exception,), {}))
    tf2.Buffer = type("Buffer", (), {"lookup_transform": lambda self, a, b, t: transform})
    tf2.TransformListener = lambda buffer, node: None
    msgs = types.ModuleType("sensor_msgs.msg")
    msgs.Image, msgs.CompressedImage = type("Image", (), {}), type("CompressedImage", (), {})
    for name, mod in (("rclpy", rclpy), ("rclpy.executors", executors), ("rclpy.time", rtime),
                      ("tf2_ros", tf2), ("sensor_msgs.msg", msgs)):  # fmt: skip
        monkeypatch.setitem(sys.modules, name, mod)
    from handeye.capture import optional_sources

    monkeypatch.setattr(optional_sources._Ros2Node, "_shared", None)
    return subs


def test_ros2_sources_contract_with_fake_modules(monkeypatch):
    """tf's translation and x y z w quaternion become T_base_flange; the image topic's latest
    mono8 message becomes the frame."""
    ns = types.SimpleNamespace
    tf = ns(transform=ns(translation=ns(x=0.5, y=0.1, z=0.3), rotation=ns(x=0, y=0, z=1, w=0)))
    subs = _fake_ros(monkeypatch, tf)
    T = Ros2TfPoseSource("base_link", "tool0").read().T_base_flange
    np.testing.assert_allclose(T, make_transform(np.diag([-1.0, -1.0, 1.0]), [0.5, 0.1, 0.3]),
                               atol=EXACT)  # fmt: skip
    src = Ros2ImageSource("/camera/image_raw")
    pixels = np.arange(12, dtype=np.uint8).reshape(3, 4)
    msg = ns(encoding="mono8", height=3, width=4, step=4, data=pixels.tobytes(), is_bigendian=0)
    subs["/camera/image_raw"][1](msg)
    np.testing.assert_array_equal(src.read().image, pixels)


def _get(url, headers=None, data=None):
    req = urllib.request.Request(url, data=data, headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


def test_server_refuses_every_request_without_the_token(tmp_path, cell):
    """Without the token, or with a wrong one, every page and action is 403 (nothing is
    captured); with it (query or header) the page and the state are served; a file outside
    the capture folder is not."""
    s = _session(tmp_path, cell)
    server = CaptureServer(s, port=0).start()
    base = f"http://127.0.0.1:{server.port}"
    try:
        assert server.url.startswith(base) and len(server.token) >= 20
        for path in ("/", "/api/state", "/api/frame.png", "/files/dataset.yaml"):
            assert _get(base + path)[0] == 403
            assert _get(base + path + "?token=wrong")[0] == 403
        assert _get(base + "/api/capture", data=b"{}")[0] == 403
        assert _get(base + "/api/capture", {"X-Handeye-Token": "x" * 22}, b"{}")[0] == 403
        assert len(s.store) == 0
        code, page = _get(server.url)
        assert code == 200 and b"handeye capture" in page
        code, body = _get(base + "/api/state", {"X-Handeye-Token": server.token})
        assert code == 200 and json.loads(body)["views"] == []
        assert _get(base + "/files/../../etc/passwd?token=" + server.token)[0] == 404
    finally:
        server.stop()


def test_cli_refusals_are_one_line(tmp_path, capsys):
    """--auto without --simulate, no sources, a non-empty --out: exit 1, one line, nothing
    written."""
    out = tmp_path / "cap"
    assert main(["capture", "--out", str(out), "--auto", "--images", str(tmp_path)]) == 1
    assert main(["capture", "--out", str(out)]) == 1
    out.mkdir()
    (out / "x").write_text("")
    assert main(["capture", "--out", str(out), "--simulate", "--auto"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("handeye capture: error: ") for line in err)
    assert "one robot source" in err[1] and "--resume" in err[2]
    assert sorted(p.name for p in out.iterdir()) == ["x"]


def test_frames_of_another_size_than_the_intrinsics_are_refused(tmp_path, cell):
    """An image whose size differs from the camera file's is not usable, and says both sizes."""
    camera = {**cell.camera_dict(), "image_size": [640, 480]}
    store = open_store(tmp_path / "cap", cell.setup, camera, cell.target_dict())
    s = CaptureSession(store, cell, cell.image_source(), limits=FrameLimits(still_s=0.0))
    live = s.poll()
    assert not live.check.usable
    assert live.check.reasons[0] == (
        "image is 1280x1024 px, the camera's intrinsics are for 640x480 px"
    )


def test_auto_capture_takes_a_still_frame_at_a_new_pose_once(tmp_path, cell):
    """With auto_capture a usable frame is captured by the poll itself, once per pose: the
    next polls at the same pose add nothing; after a move the next still frame is taken."""
    s = _session(tmp_path, cell, auto_capture=True)
    assert s.poll().added == "view_000.png"
    assert s.poll().added is None and len(s.store) == 1
    s.move_to_suggestion(0)
    added = [s.poll().added for _ in range(3)]
    assert added.count("view_001.png") == 1 and len(s.store) == 2


def test_folder_image_source_reads_the_newest_image(tmp_path):
    """The newest image file of the folder (by modification time) is the frame; other files
    are ignored; an empty folder says so."""
    import os

    from handeye.capture import FolderImageSource
    from handeye.errors import HandEyeError
    from handeye.vision.imageio import write_image

    src = FolderImageSource(tmp_path)
    with pytest.raises(HandEyeError, match="no image in"):
        src.read()
    for k, name in enumerate(("b.png", "a.png")):
        write_image(tmp_path / name, np.full((4, 6), 10 * (k + 1), np.uint8))
        os.utime(tmp_path / name, ns=(10**18 + k, 10**18 + k))
    (tmp_path / "notes.txt").write_text("not an image")
    np.testing.assert_array_equal(src.read().image, np.full((4, 6), 20, np.uint8))
