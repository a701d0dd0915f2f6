"""Helpers shared by the kobuki_bridge rostests: latest-message holders, wall-clock waits, poses.

Pass/fail deadlines always use the wall clock (time.monotonic), because some tests run the
simulator faster than real time with /use_sim_time.
"""
import math
import threading
import time

import rospy
from diagnostic_msgs.msg import DiagnosticArray


def yaw_of(q):
    """Yaw [rad] of a geometry_msgs/Quaternion."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def angle_diff(a, b):
    """a - b wrapped into (-pi, pi] [rad]."""
    return math.atan2(math.sin(a - b), math.cos(a - b))


def pose2d(odom):
    """(x [m], y [m], yaw [rad]) of a nav_msgs/Odometry."""
    p = odom.pose.pose
    return p.position.x, p.position.y, yaw_of(p.orientation)


def wait_until(predicate, timeout, step=0.01):
    """Polls predicate until it is true or timeout [s, wall clock] passes; returns its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not rospy.is_shutdown():
        value = predicate()
        if value:
            return value
        time.sleep(step)
    return predicate()


class Latest:
    """Subscribes to a topic and keeps the latest message, a count, and optionally all of them
    with their wall-clock arrival times."""

    def __init__(self, topic, msg_type, keep=False):
        self._lock = threading.Lock()
        self.msg = None
        self.count = 0
        self.keep = keep
        self.history = []  # (wall time [s], msg)
        self.last_wall = None
        self._sub = rospy.Subscriber(topic, msg_type, self._callback, queue_size=200)

    def _callback(self, msg):
        now = time.monotonic()
        with self._lock:
            self.msg = msg
            self.count += 1
            self.last_wall = now
            if self.keep:
                self.history.append((now, msg))

    def get(self):
        with self._lock:
            return self.msg

    def snapshot(self):
        with self._lock:
            return list(self.history)

    def clear_history(self):
        with self._lock:
            self.history = []


class Diagnostics:
    """Latest diagnostic status per task name (e.g. 'Firmware', 'Link'), optionally only of the
    node whose name starts with node (e.g. '/bad/kobuki_bridge')."""

    def __init__(self, node=None):
        self._lock = threading.Lock()
        self.status = {}
        self.node = node
        self._sub = rospy.Subscriber('/diagnostics', DiagnosticArray, self._callback, queue_size=50)

    def _callback(self, msg):
        with self._lock:
            for s in msg.status:
                node, _, task = s.name.rpartition(': ')
                if self.node is None or node.lstrip('/').startswith(self.node.lstrip('/')):
                    self.status[task] = s

    def get(self, name):
        with self._lock:
            return self.status.get(name)

    def value(self, name, key):
        s = self.get(name)
        if s is None:
            return None
        for kv in s.values:
            if kv.key == key:
                return kv.value
        return None


def stamp_of_stop(history, after_stamp, speed=0.01):
    """Stamp [s] of the first message in history (Latest.snapshot() of sim/true_pose) stamped after
    after_stamp whose true linear and angular speed are both below speed, or None."""
    for _, msg in history:
        t = msg.header.stamp.to_sec()
        if t > after_stamp and abs(msg.twist.twist.linear.x) < speed and abs(msg.twist.twist.angular.z) < speed:
            return t
    return None
