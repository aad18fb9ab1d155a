"""Robot and camera sources whose libraries are optional: a ROS 2 tf lookup and a ROS 2 image
topic (``rclpy``, ``tf2_ros``, ``sensor_msgs``: a sourced ROS 2 installation) and a Universal
Robots arm over RTDE (``ur_rtde``: ``pip install ur_rtde``). Each library is imported when the
source is made, and its absence is one line (:class:`~handeye.errors.MissingDependencyError`)
naming the package.

Frames and units: the poses are ``T_base_flange`` in metres (ROS quaternions x y z w and UR
rotation vectors translated by :mod:`handeye.io.poses`); joint angles in radians; times on
``time.monotonic``'s clock.
"""

from __future__ import annotations

import importlib
import threading
import time
from typing import Any

import numpy as np

from handeye.capture.sources import Frame, PoseSample
from handeye.errors import HandEyeError, MissingDependencyError

__all__ = ["Ros2ImageSource", "Ros2TfPoseSource", "UrRtdePoseSource", "require"]

#: How long a first message or transform is waited for, seconds.
WAIT_S = 5.0


def require(module: str, package: str) -> Any:
    """``import module``, or a one-line error naming ``package`` (what to install)."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingDependencyError(
            f"{module} is not importable: this source needs {package}"
        ) from None


class _Ros2Node:
    """One rclpy node spun in a daemon thread (shared by the ROS 2 sources)."""

    _shared: _Ros2Node | None = None

    def __init__(self) -> None:
        rclpy = require("rclpy", "ROS 2 (source /opt/ros/<distro>/setup.bash)")
        executors = require("rclpy.executors", "ROS 2's rclpy")
        self.time = require("rclpy.time", "ROS 2's rclpy")
        if not rclpy.ok():
            rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node("handeye_capture")
        self.executor = executors.SingleThreadedExecutor()
        self.executor.add_node(self.node)
        threading.Thread(target=self.executor.spin, daemon=True).start()

    @classmethod
    def get(cls) -> _Ros2Node:
        if cls._shared is None:
            cls._shared = cls()
        return cls._shared


def _wait(what: str, ready) -> Any:
    end = time.monotonic() + WAIT_S
    while True:
        value = ready()
        if value is not None:
            return value
        if time.monotonic() > end:
            raise HandEyeError(f"{what}: nothing received in {WAIT_S:g} s")
        time.sleep(0.02)


class Ros2TfPoseSource:
    """The flange pose from tf: the latest transform of ``flange_frame`` in ``base_frame``.

    Parameters
    ----------
    base_frame, flange_frame : str
        tf frame names (e.g. ``base_link``, ``tool0``).
    """

    def __init__(self, base_frame: str, flange_frame: str) -> None:
        tf2_ros = require("tf2_ros", "ROS 2's tf2_ros (source your ROS 2 installation)")
        self.ros = _Ros2Node.get()
        self.base, self.flange = base_frame, flange_frame
        self.buffer = tf2_ros.Buffer()
        self.listener = tf2_ros.TransformListener(self.buffer, self.ros.node)
        self._tf2 = tf2_ros

    def _lookup(self) -> Any:
        try:
            return self.buffer.lookup_transform(self.base, self.flange, self.ros.time.Time())
        except (self._tf2.LookupException, self._tf2.ConnectivityException,
                self._tf2.ExtrapolationException):  # fmt: skip
            return None

    def read(self) -> PoseSample:
        """The latest ``T_base_flange`` on tf, metres."""
        from handeye.io.poses import PRESETS, poses_from_array

        stamp = time.monotonic()
        msg = _wait(f"tf {self.base} -> {self.flange}", self._lookup)
        t, r = msg.transform.translation, msg.transform.rotation
        row = [[t.x, t.y, t.z, r.x, r.y, r.z, r.w]]
        return PoseSample(poses_from_array(row, PRESETS["ros"])[0], None, stamp)

    def describe(self) -> str:
        return f"ROS 2 tf {self.base} -> {self.flange}"

    def close(self) -> None:
        return None


class Ros2ImageSource:
    """The latest image of a ROS 2 topic (``sensor_msgs/Image``, or ``CompressedImage`` when the
    topic ends in ``/compressed``).

    Parameters
    ----------
    topic : str
    """

    def __init__(self, topic: str) -> None:
        msgs = require("sensor_msgs.msg", "ROS 2's sensor_msgs (source your ROS 2 installation)")
        self.ros = _Ros2Node.get()
        self.topic = topic
        kind = msgs.CompressedImage if topic.endswith("/compressed") else msgs.Image
        self._msg: Any = None
        self._sub = self.ros.node.create_subscription(kind, topic, self._receive, 1)

    def _receive(self, msg: Any) -> None:
        self._msg = msg

    def read(self) -> Frame:
        """The topic's latest image, 8-bit grey or BGR."""
        from handeye.io.ros_images import message_image

        stamp = time.monotonic()
        msg = _wait(f"topic {self.topic}", lambda: self._msg)
        return Frame(message_image(msg, self.topic), stamp)

    def describe(self) -> str:
        return f"ROS 2 image topic {self.topic}"

    def close(self) -> None:
        self.ros.node.destroy_subscription(self._sub)


class UrRtdePoseSource:
    """A Universal Robots arm over RTDE (``ur_rtde``'s ``RTDEReceiveInterface``): the TCP pose
    (x, y, z metres, rotation vector radians, in the base) and the joint angles.

    The controller reports the TCP: with the TCP offset set to zero on the teach pendant it is
    the flange (``tool0``), which the calibration needs; otherwise X comes out relative to that
    TCP.

    Parameters
    ----------
    host : str
        The controller's address.
    """

    def __init__(self, host: str) -> None:
        rtde_receive = require("rtde_receive", "ur_rtde (pip install ur_rtde)")
        self.host = host
        try:
            self.rtde = rtde_receive.RTDEReceiveInterface(host)
        except RuntimeError as exc:
            raise HandEyeError(f"--ur-host {host}: RTDE connection failed ({exc})") from None

    def read(self) -> PoseSample:
        """The reported pose (``T_base_flange``, metres) and joint angles (radians)."""
        from handeye.io.poses import PRESETS, poses_from_array

        stamp = time.monotonic()
        pose = [float(v) for v in self.rtde.getActualTCPPose()]
        q = np.array([float(v) for v in self.rtde.getActualQ()])
        return PoseSample(poses_from_array([pose], PRESETS["ur"])[0], q, stamp)

    def describe(self) -> str:
        return f"UR RTDE {self.host} (TCP pose, joints)"

    def close(self) -> None:
        self.rtde.disconnect()
