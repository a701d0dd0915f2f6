#!/usr/bin/env python3
"""With a base that owns odom -> base_footprint (here: the DatasetPlayer replaying odometry.txt as base odometry
and its TF), the estimator run with publish_map_to_odom publishes map -> odom instead (REP-105: one publisher per
transform), vo/odometry is in map, and map -> odom -> base_footprint agrees with vo/odometry's pose.

The test writes a copy of the sample directory with an odometry.txt (the thesis's recording format) and loads the
DatasetPlayer into the graph's manager itself. With the back-end (~frames large enough for loops to close, and
~min_correction > 0) vo/odometry is the corrected base: it must differ from the raw one (vo/camera_pose through the
mount) by more than ~min_correction [m] somewhere, or the check proved nothing about the correction.

Parameters: ~frames (int, 40: vo/odometry messages to collect), ~min_correction (double [m], 0)."""
import math
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from tf2_msgs.msg import TFMessage

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SAMPLE = os.path.join(REPO, "bags", "tum_fr1_rpy_sample")
try:
    from kinect_vo_tools import tum
except ImportError:  # running from the source tree
    sys.path.insert(0, os.path.join(REPO, "kinect_vo", "src"))
    from kinect_vo_tools import tum


def matrix(translation, rotation):
    x, y, z, w = rotation.x, rotation.y, rotation.z, rotation.w
    m = np.eye(4)
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    m[:3, 3] = [translation.x, translation.y, translation.z]
    return m


class MapToOdom(unittest.TestCase):
    def test_map_to_odom(self):
        data = tempfile.mkdtemp(prefix="map_to_odom_")
        for name in os.listdir(SAMPLE):
            os.symlink(os.path.join(SAMPLE, name), os.path.join(data, name))
        stamps = [a.rgb_stamp for a in tum.read_associations(SAMPLE, strict=True)]
        with open(os.path.join(data, "odometry.txt"), "w") as f:
            f.write("# t x y theta: the base creeping forward and turning slowly\n")
            for i, t in enumerate(stamps):
                f.write(f"{t:.6f} {0.002 * i:.6f} 0.0 {0.001 * i:.6f}\n")

        lock = threading.Lock()
        tf, parents, odometry, base_odom = {}, {}, [], []

        def on_tf(msg):
            with lock:
                for t in msg.transforms:
                    parents.setdefault(t.child_frame_id, set()).add(t.header.frame_id)
                    tf.setdefault((t.header.frame_id, t.child_frame_id), {})[t.header.stamp.to_nsec()] = t

        rospy.Subscriber("/tf", TFMessage, on_tf, queue_size=200)
        rospy.Subscriber("vo/odometry", Odometry, lambda m: odometry.append(m), queue_size=100)
        rospy.Subscriber("base_odom", Odometry, lambda m: base_odom.append(m), queue_size=100)
        camera_poses = {}
        rospy.Subscriber("vo/camera_pose", PoseStamped,
                         lambda m: camera_poses.__setitem__(m.header.stamp.to_nsec(), m.pose), queue_size=100)
        frames = int(rospy.get_param("~frames", 40))
        min_correction = float(rospy.get_param("~min_correction", 0.0))
        for key, value in (("dataset", data), ("loop", True), ("odometry/publish_tf", True), ("publish_clock", True)):
            rospy.set_param("/dataset_player/" + key, value)
        loader = subprocess.Popen(["rosrun", "nodelet", "nodelet", "load", "kinect_vo/DatasetPlayer", "vo_manager",
                                   "__name:=dataset_player"])
        try:
            deadline = time.time() + 40.0 + frames / 10.0
            while time.time() < deadline and len(odometry) < frames:
                time.sleep(0.1)
            time.sleep(0.5)
        finally:
            loader.terminate()
            loader.wait(timeout=10)
            shutil.rmtree(data, ignore_errors=True)
        with lock:
            self.assertGreaterEqual(len(odometry), frames, "vo/odometry does not flow")
            self.assertTrue(base_odom, "the player did not publish odometry.txt on base_odom")
            self.assertEqual(parents.get("odom"), {"map"}, f"odom's parents: {parents.get('odom')}")
            self.assertEqual(parents.get("base_footprint"), {"odom"}, f"base_footprint: {parents.get('base_footprint')}")
            self.assertEqual({(o.header.frame_id, o.child_frame_id) for o in odometry}, {("map", "base_footprint")})
            checked = 0
            for o in odometry[5:]:
                s = o.header.stamp.to_nsec()
                a, b = tf.get(("map", "odom"), {}).get(s), tf.get(("odom", "base_footprint"), {}).get(s)
                if a is None or b is None:
                    continue
                composed = matrix(a.transform.translation, a.transform.rotation) @ \
                    matrix(b.transform.translation, b.transform.rotation)
                p = o.pose.pose
                direct = matrix(p.position, p.orientation)
                self.assertLess(np.abs(composed - direct).max(), 1e-4)
                checked += 1
            self.assertGreater(checked, 10, "too few stamps with both map -> odom and odom -> base_footprint")
            self.assertTrue(all(math.isfinite(o.pose.pose.position.x) for o in odometry))
            if min_correction > 0:
                # vo/camera_pose is the raw VO's camera. Before the first correction the corrected base and the raw
                # camera differ by the mount alone, so the first pair gives it; later pairs show the correction.
                pairs = [(matrix(o.pose.pose.position, o.pose.pose.orientation), camera_poses[o.header.stamp.to_nsec()])
                         for o in odometry if o.header.stamp.to_nsec() in camera_poses]
                self.assertTrue(pairs, "no vo/camera_pose of a vo/odometry stamp")
                base_T_camera = np.linalg.inv(pairs[0][0]) @ matrix(pairs[0][1].position, pairs[0][1].orientation)
                largest = max(float(np.linalg.norm((base @ base_T_camera)[:3, 3] -
                                                   [raw.position.x, raw.position.y, raw.position.z]))
                              for base, raw in pairs)
                rospy.loginfo("map_to_odom: vo/odometry differs from the raw VO by up to %.4f m", largest)
                self.assertGreater(largest, min_correction, "no correction reached vo/odometry")


if __name__ == "__main__":
    rospy.init_node("map_to_odom_check")
    rostest.rosrun("kinect_vo_bringup", "map_to_odom", MapToOdom, sys.argv)
