#!/usr/bin/python3
"""With a base that owns odom -> base_footprint, the PoseEstimator nodelet moves the pose by the base's motion on
frames the camera cannot measure, instead of holding it (rostest node, see test/rostest/fault_motion_prior.test).

The sample sequence with 15 frames (0.5 s) without depth in the middle, and an odometry.txt in which the base
drives forward at 0.3 m/s; the DatasetPlayer replays both (odometry as base_odom and TF). Over the LOST frames the
published base pose (vo/odometry) must move as far as the odometry says (not stand still), each LOST status must
say that the motion prior moved the pose, and tracking must come back afterwards."""
import math
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import cv2
import numpy as np
import rospy
import rostest
from kinect_vo_msgs.msg import VoStatus
from nav_msgs.msg import Odometry

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SAMPLE = os.path.join(REPO, "bags", "tum_fr1_rpy_sample")
try:
    from kinect_vo_tools import tum
except ImportError:  # running from the source tree
    sys.path.insert(0, os.path.join(REPO, "kinect_vo", "src"))
    from kinect_vo_tools import tum
LOSS = range(30, 45)
SPEED = 0.3  # [m/s] of the base


class MotionPrior(unittest.TestCase):
    def test_lost_frames_follow_the_base(self):
        data = tempfile.mkdtemp(prefix="motion_prior_")
        rows = tum.read_associations(SAMPLE, strict=True)
        os.makedirs(os.path.join(data, "depth"))
        os.symlink(os.path.join(SAMPLE, "rgb"), os.path.join(data, "rgb"))
        shutil.copy(os.path.join(SAMPLE, "dataset.yaml"), os.path.join(data, "dataset.yaml"))
        cv2.imwrite(os.path.join(data, "depth", "none.png"), np.zeros((480, 640), np.uint16))
        for i, r in enumerate(rows):
            if i not in LOSS:
                os.symlink(os.path.join(SAMPLE, r.depth), os.path.join(data, r.depth))
        tum.write_associations(data, [r._replace(depth="depth/none.png") if i in LOSS else r
                                      for i, r in enumerate(rows)], header="")
        t0 = rows[0].rgb_stamp
        with open(os.path.join(data, "odometry.txt"), "w") as f:
            f.write("# t x y theta: the base driving straight on at 0.3 m/s\n")
            for k in range(0, 400):  # 100 Hz, beyond the last frame
                t = t0 + k * 0.01
                f.write(f"{t:.6f} {SPEED * (t - t0):.6f} 0.0 0.0\n")

        lock = threading.Lock()
        status, pose = {}, {}

        def on_status(m):
            with lock:
                status[m.header.stamp.to_nsec()] = m

        def on_odometry(m):
            p = m.pose.pose.position
            with lock:
                pose[m.header.stamp.to_nsec()] = np.array([p.x, p.y, p.z])

        rospy.Subscriber("vo/status", VoStatus, on_status, queue_size=200)
        rospy.Subscriber("vo/odometry", Odometry, on_odometry, queue_size=200)
        for key, value in (("dataset", data), ("odometry/publish_tf", True), ("publish_clock", True),
                           ("rate", 10.0)):
            rospy.set_param("/dataset_player/" + key, value)
        loader = subprocess.Popen(["rosrun", "nodelet", "nodelet", "load", "kinect_vo/DatasetPlayer", "vo_manager",
                                   "__name:=dataset_player"])
        try:
            deadline = time.time() + 60.0
            while time.time() < deadline and len(status) < len(rows) - 5:
                time.sleep(0.2)
            time.sleep(1.0)
        finally:
            loader.terminate()
            loader.wait(timeout=10)
            shutil.rmtree(data, ignore_errors=True)

        with lock:
            ordered = sorted(status.items())
            lost = [(s, m) for s, m in ordered if m.state_name == "LOST"]
            self.assertGreaterEqual(len(lost), 8, [m.state_name for _, m in ordered])
            for _, m in lost[1:]:
                self.assertIn("motion prior", m.reason)
            first, last = lost[0][0], lost[-1][0]
            self.assertIn(first, pose)
            self.assertIn(last, pose)
            moved = float(np.linalg.norm(pose[last] - pose[first]))
            expected = SPEED * (last - first) * 1e-9
            self.assertGreater(expected, 0.05)
            self.assertAlmostEqual(moved, expected, delta=0.01 + 0.1 * expected)
            after = [m.state_name for s, m in ordered if s > last]
            self.assertIn("RECOVERED", after[:5] + ["-"], after[:10])
            self.assertTrue(all(math.isfinite(v) for p in pose.values() for v in p))


if __name__ == "__main__":
    rospy.init_node("motion_prior_check")
    rostest.rosrun("kinect_vo_bringup", "fault_motion_prior", MotionPrior, sys.argv)
