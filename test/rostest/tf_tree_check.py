#!/usr/bin/env python3
"""The TF tree of the graph follows REP-105: [map -> odom (the back-end's correction) ->] odom -> base_footprint (the
estimator) -> base_link -> camera frames (robot_state_publisher, the URDF) all connect, every frame has exactly one
parent, no frame id starts with '/', the first camera pose is where the URDF puts the camera (base_footprint at the
origin of odom, and of map: the back-end holds its first keyframe fixed) and vo/odometry names odom and
base_footprint.

Parameter: ~map_to_odom (bool, true): the configuration has the back-end on, so the estimator publishes map -> odom
and map is the root."""
import os
import sys
import tempfile
import threading
import time
import unittest

import rospy
import rostest
from kinect_vo_msgs.srv import SaveFile
from nav_msgs.msg import Odometry
from tf2_msgs.msg import TFMessage

EXPECTED = {  # child: parent
    "base_footprint": "odom",
    "base_link": "base_footprint",
    "camera_rgb_frame": "base_link",
    "camera_rgb_optical_frame": "camera_rgb_frame",
    "camera_depth_frame": "camera_rgb_frame",
    "camera_depth_optical_frame": "camera_depth_frame",
}


class TfTree(unittest.TestCase):
    def test_frames_connect(self):
        with_backend = bool(rospy.get_param("~map_to_odom", True))
        expected = dict(EXPECTED, odom="map") if with_backend else EXPECTED
        root = "map" if with_backend else "odom"
        lock = threading.Lock()
        parents = {}   # child -> set of parents seen
        first = {}     # child -> first transform
        odom_frames = set()

        def on_tf(msg):
            with lock:
                for t in msg.transforms:
                    parents.setdefault(t.child_frame_id, set()).add(t.header.frame_id)
                    first.setdefault(t.child_frame_id, t)

        def on_odom(msg):
            with lock:
                odom_frames.add((msg.header.frame_id, msg.child_frame_id))

        rospy.Subscriber("/tf", TFMessage, on_tf, queue_size=100)
        rospy.Subscriber("/tf_static", TFMessage, on_tf, queue_size=10)
        rospy.Subscriber("vo/odometry", Odometry, on_odom, queue_size=10)
        deadline = time.time() + 40.0
        while time.time() < deadline:
            with lock:
                if all(c in parents for c in expected) and odom_frames:
                    break
            time.sleep(0.1)
        time.sleep(1.0)
        with lock:
            for child, parent in expected.items():
                self.assertIn(child, parents, f"nobody publishes {parent} -> {child}")
                self.assertEqual(parents[child], {parent}, f"{child} has parents {parents[child]}")
            for child, ps in parents.items():
                self.assertEqual(len(ps), 1, f"{child} has parents {ps}")
                for frame in list(ps) + [child]:
                    self.assertFalse(frame.startswith("/"), f"frame id '{frame}' starts with '/'")
            # Every frame TF knows reaches the root through the parents TF reported (not through EXPECTED, which
            # would make this check pass whatever was published), with no cycle on the way.
            self.assertNotIn(root, parents, f"the root {root} has a parent")
            reported = {child: next(iter(ps)) for child, ps in parents.items() if len(ps) == 1}
            for child in parents:
                frame, path = child, [child]
                while frame in reported and len(path) <= len(reported):
                    frame = reported[frame]
                    path.append(frame)
                self.assertEqual(frame, root, f"{child} does not reach {root}: {' -> '.join(path)}")
            self.assertEqual(odom_frames, {("odom", "base_footprint")})
            mount = first["camera_rgb_frame"].transform.translation
            self.assertAlmostEqual(mount.x, -0.087, places=6)
            self.assertAlmostEqual(mount.z, 0.287, places=6)
        # The trajectory's first pose (the first frame, whenever this test subscribed) is the camera optical frame
        # where the URDF puts it with the base at the origin of odom: (-0.087, -0.0125, 0.0102 + 0.287) m, z forward.
        rospy.wait_for_service("vo/save_trajectory", timeout=10.0)
        # The estimator saves only inside its output_directory (the .test sets a fresh one).
        out_root = rospy.get_param("/pose_estimator/output_directory")
        os.makedirs(out_root, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=out_root) as out:
            path = os.path.join(out, "trajectory.txt")
            reply = rospy.ServiceProxy("vo/save_trajectory", SaveFile)(path)
            self.assertTrue(reply.success, reply.message)
            with open(path) as f:
                first_pose = [float(v) for v in next(l for l in f if not l.startswith("#")).split()]
        want = [-0.087, -0.0125, 0.2972, -0.5, 0.5, -0.5, 0.5]
        if sum(g * w for g, w in zip(first_pose[4:8], want[3:])) < 0:
            first_pose[4:8] = [-q for q in first_pose[4:8]]  # q and -q are the same rotation
        for got, want in zip(first_pose[1:], want):
            self.assertAlmostEqual(got, want, places=5, msg=f"first pose {first_pose[1:]}")


if __name__ == "__main__":
    rospy.init_node("tf_tree_check")
    rostest.rosrun("kinect_vo_bringup", "tf_tree", TfTree, sys.argv)
