"""Shared pieces of the graph rostests: waiting for the run to end, collecting vo/status and /tf, poses as 4x4
matrices."""
import threading
import time

import numpy as np
import rospy
from kinect_vo_msgs.msg import VoStatus
from tf2_msgs.msg import TFMessage

TRACKED = {VoStatus.TRACKING, VoStatus.STATIC, VoStatus.RECOVERED}


class StatusLog:
    """Keeps every vo/status message, with the wall time of the last one."""

    def __init__(self, topic="vo/status"):
        self.lock = threading.Lock()
        self.messages = []
        self.last_wall = None
        rospy.Subscriber(topic, VoStatus, self._on_status, queue_size=200)

    def _on_status(self, msg):
        with self.lock:
            self.messages.append(msg)
            self.last_wall = time.time()

    def snapshot(self):
        with self.lock:
            return list(self.messages)

    def wait_for(self, count, timeout):
        """Waits [s, wall] until at least `count` statuses arrived; returns whether they did."""
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            with self.lock:
                if len(self.messages) >= count:
                    return True
            time.sleep(0.05)
        return False

    def wait_until_quiet(self, quiet, timeout):
        """Waits [s, wall] for the first status, then until none came for `quiet` seconds (the input ended)."""
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            with self.lock:
                last = self.last_wall
            if last is not None and time.time() - last >= quiet:
                return True
            time.sleep(0.1)
        return False


class MessageLog:
    """Keeps every message of one topic."""

    def __init__(self, topic, message_type, queue_size=1000):
        self.lock = threading.Lock()
        self.messages = []
        rospy.Subscriber(topic, message_type, self._on, queue_size=queue_size)

    def _on(self, msg):
        with self.lock:
            self.messages.append(msg)

    def snapshot(self):
        with self.lock:
            return list(self.messages)


def matrix(translation, rotation):
    """4x4 pose from a translation (x, y, z attributes or a sequence) and a unit quaternion (x, y, z, w)."""
    if hasattr(rotation, "w"):
        rotation = (rotation.x, rotation.y, rotation.z, rotation.w)
    if hasattr(translation, "x"):
        translation = (translation.x, translation.y, translation.z)
    x, y, z, w = rotation
    m = np.eye(4)
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    m[:3, 3] = translation
    return m


def pose_matrix(pose):
    """4x4 of a geometry_msgs/Pose."""
    return matrix(pose.position, pose.orientation)


def read_tum_matrices(path):
    """{stamp in microseconds: 4x4 pose} of a TUM trajectory file."""
    poses = {}
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            v = [float(x) for x in line.split()]
            poses[round(v[0] * 1e6)] = matrix(v[1:4], v[4:8])
    return poses


def pose_difference(a, b):
    """(translation [m], rotation [rad]) between two 4x4 poses."""
    d = np.linalg.inv(a) @ b
    r = d[:3, :3]
    # atan2 of sine and cosine: arccos of the trace alone loses half the digits near 0.
    sine = 0.5 * np.linalg.norm([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    angle = np.arctan2(sine, 0.5 * (np.trace(r) - 1.0))
    return float(np.linalg.norm(a[:3, 3] - b[:3, 3])), float(angle)


class TfLog:
    """Every transform on /tf (and /tf_static) by (parent, child) and stamp [ns], and the parents of each frame."""

    def __init__(self):
        self.lock = threading.Lock()
        self.by_pair = {}
        self.parents = {}
        self.static = {}  # child -> (parent, 4x4)
        rospy.Subscriber("/tf", TFMessage, self._on, queue_size=1000)
        rospy.Subscriber("/tf_static", TFMessage, self._on_static, queue_size=10)

    def _on(self, msg):
        with self.lock:
            for t in msg.transforms:
                parent, child = t.header.frame_id.lstrip("/"), t.child_frame_id.lstrip("/")
                self.parents.setdefault(child, set()).add(parent)
                self.by_pair.setdefault((parent, child), {})[t.header.stamp.to_nsec()] = \
                    matrix(t.transform.translation, t.transform.rotation)

    def _on_static(self, msg):
        with self.lock:
            for t in msg.transforms:
                parent, child = t.header.frame_id.lstrip("/"), t.child_frame_id.lstrip("/")
                self.parents.setdefault(child, set()).add(parent)
                self.static[child] = (parent, matrix(t.transform.translation, t.transform.rotation))

    def transforms(self, parent, child):
        """{stamp [ns]: 4x4} of parent -> child."""
        with self.lock:
            return dict(self.by_pair.get((parent, child), {}))

    def parents_of(self, child):
        with self.lock:
            return set(self.parents.get(child, set()))

    def static_pose(self, parent, child):
        """parent_T_child through the chain of static transforms, or None."""
        with self.lock:
            pose, frame = np.eye(4), child
            while frame != parent:
                if frame not in self.static:
                    return None
                frame, step = self.static[frame]
                pose = step @ pose
            return pose
