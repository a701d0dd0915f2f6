"""Shared pieces of the Kinect driver rostests: image decoding without cv_bridge, the synthetic scene's
known geometry (see kinect_vo/openni2_standin/standin_source.h), waiting, and the driver's diagnostics."""

import threading
import time

import numpy as np
import rospy
from diagnostic_msgs.msg import DiagnosticArray

# The stand-in's synthetic scene: a box at 1000 mm on a 2000 mm wall, white (230) in colour; rows [140, 340).
BOX_MM = 1000
BOX_COLOUR = 230
BOX_ROWS = (140, 340)
FX_SYNTHETIC = 525.0  # [px]


def image_array(msg):
    """The pixels of a sensor_msgs/Image as a numpy array (rgb8: HxWx3 uint8, 16UC1: HxW uint16)."""
    if msg.encoding == 'rgb8':
        return np.frombuffer(msg.data, dtype=np.uint8).reshape(msg.height, msg.step // 3, 3)[:, :msg.width]
    if msg.encoding in ('16UC1', 'mono16'):
        return np.frombuffer(msg.data, dtype='<u2').reshape(msg.height, msg.step // 2)[:, :msg.width]
    raise ValueError('unexpected encoding %s' % msg.encoding)


def box_columns(msg, row=240):
    """(first, last) column of the synthetic box on `row`, or None."""
    a = image_array(msg)
    line = a[row, :, 0] == BOX_COLOUR if a.ndim == 3 else a[row] == BOX_MM
    cols = np.flatnonzero(line)
    if cols.size == 0:
        return None
    return int(cols[0]), int(cols[-1])


def wait_for(predicate, timeout):
    """Polls `predicate` until true or `timeout` [s] passes; returns its last value."""
    end = time.time() + timeout
    while time.time() < end and not rospy.is_shutdown():
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    return predicate()


class Counter(object):
    """Counts messages on a topic and keeps the newest (thread-safe)."""

    def __init__(self, topic, msg_type):
        self.lock = threading.Lock()
        self.count = 0
        self.last = None
        self.last_time = None
        self.sub = rospy.Subscriber(topic, msg_type, self._callback, queue_size=5)

    def _callback(self, msg):
        with self.lock:
            self.count += 1
            self.last = msg
            self.last_time = time.time()

    def get(self):
        with self.lock:
            return self.count, self.last, self.last_time

    def unregister(self):
        self.sub.unregister()


class DriverDiagnostics(object):
    """The newest 'Kinect device' status of the driver on /diagnostics, as (level, message, {key: value})."""

    def __init__(self):
        self.lock = threading.Lock()
        self.status = None
        self.sub = rospy.Subscriber('/diagnostics', DiagnosticArray, self._callback, queue_size=10)

    def _callback(self, msg):
        for s in msg.status:
            if s.name.endswith('Kinect device'):
                with self.lock:
                    self.status = (s.level, s.message, {kv.key: kv.value for kv in s.values})

    def get(self):
        with self.lock:
            return self.status
