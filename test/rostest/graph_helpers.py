"""Shared pieces of the graph rostests: waiting for the run to end and collecting vo/status."""
import threading
import time

import rospy
from kinect_vo_msgs.msg import VoStatus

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
