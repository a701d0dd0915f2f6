#!/usr/bin/env python3
"""Every service of the graph answers: vo/save_trajectory and vo/save_landmarks write their files inside the
estimator's output_directory only (a path leading out of it by '..', an absolute path elsewhere or a symlink is
refused with the reason; an unwritable path is reported without losing anything), vo/reset starts a new segment, both nodelets take live
dynamic_reconfigure changes, and, with ~map true, the map server's save_map / get_map / reset answer."""
import os
import sys
import tempfile
import time
import unittest

import rospy
import rostest
from dynamic_reconfigure.client import Client
from kinect_vo_msgs.srv import GetOctomap, SaveFile
from std_srvs.srv import Trigger

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from graph_helpers import StatusLog  # noqa: E402

UNWRITABLE = "/nonexistent_kinect_vo_dir/file"


def service(name, kind):
    rospy.wait_for_service(name, timeout=20.0)
    return rospy.ServiceProxy(name, kind)


def lines(path):
    with open(path) as f:
        return [l for l in f if l.strip() and not l.startswith("#")]


class Services(unittest.TestCase):
    def setUp(self):
        self.log = StatusLog()
        self.assertTrue(self.log.wait_for(20, timeout=40.0), "the graph does not run")
        # The estimator saves only inside its output_directory (the .test sets a fresh one under /tmp).
        self.out_root = rospy.get_param("/pose_estimator/output_directory")
        os.makedirs(self.out_root, exist_ok=True)
        self.out = tempfile.mkdtemp(prefix="services_", dir=self.out_root)

    def test_vo_services(self):
        save_trajectory = service("vo/save_trajectory", SaveFile)
        path = os.path.join(self.out, "trajectory.txt")
        first = save_trajectory(path)
        self.assertTrue(first.success, first.message)
        poses = len(lines(path))
        self.assertGreater(poses, 0)
        failed = save_trajectory(UNWRITABLE + ".txt")
        self.assertFalse(failed.success)
        self.assertIn("nonexistent_kinect_vo_dir", failed.message)
        unwritable = save_trajectory(os.path.join(self.out, "no_such_subdir", "t.txt"))
        self.assertFalse(unwritable.success, unwritable.message)

        # Nothing outside output_directory: '..', an absolute path elsewhere, a symlink that leads out.
        outside = tempfile.mkdtemp(prefix="services_outside_")
        os.symlink(outside, os.path.join(self.out, "link_out"))
        for request in (os.path.join(self.out, "..", "..", os.path.basename(outside), "escape.txt"),
                        os.path.join(outside, "escape.txt"),
                        os.path.join(self.out, "link_out", "escape.txt"),
                        "../escape.txt"):
            refused = save_trajectory(request)
            self.assertFalse(refused.success, f"{request}: {refused.message}")
            self.assertIn("outside", refused.message, request)
            refused = service("vo/save_landmarks", SaveFile)(request.replace(".txt", ".pcd"))
            self.assertFalse(refused.success, f"{request}: {refused.message}")
        self.assertEqual(os.listdir(outside), [], "a refused save wrote outside output_directory")
        relative = save_trajectory(os.path.relpath(path, self.out_root))  # relative: inside output_directory
        self.assertTrue(relative.success, relative.message)
        again = save_trajectory(path)  # nothing was lost by the failure
        self.assertTrue(again.success, again.message)
        self.assertGreaterEqual(len(lines(path)), poses)

        save_landmarks = service("vo/save_landmarks", SaveFile)
        pcd = os.path.join(self.out, "landmarks.pcd")
        reply = save_landmarks(pcd)
        self.assertTrue(reply.success, reply.message)
        with open(pcd, "rb") as f:
            self.assertTrue(f.read(200).startswith(b"# .PCD v0.7"))
        self.assertTrue(os.path.getsize(os.path.join(self.out, "landmarks.desc")) > 0)
        self.assertFalse(save_landmarks(UNWRITABLE + ".pcd").success)

        segment = self.log.snapshot()[-1].segment
        reset = service("vo/reset", Trigger)()
        self.assertTrue(reset.success, reset.message)
        count = len(self.log.snapshot())
        self.assertTrue(self.log.wait_for(count + 5, timeout=20.0))
        self.assertEqual(self.log.snapshot()[-1].segment, segment + 1)

    def test_live_reconfigure(self):
        frontend = Client("feature_frontend", timeout=20.0)
        applied = frontend.update_configuration({"max_features": 120})
        self.assertEqual(applied["max_features"], 120)
        count = len(self.log.snapshot())
        self.assertTrue(self.log.wait_for(count + 10, timeout=20.0))
        later = self.log.snapshot()[count + 5:]  # a few frames for the workers to rebuild
        self.assertTrue(later and all(s.features <= 120 for s in later), [s.features for s in later])

        estimator = Client("pose_estimator", timeout=20.0)
        segment = self.log.snapshot()[-1].segment
        applied = estimator.update_configuration({"inlier_threshold": 0.05, "min_inliers": 8})
        self.assertAlmostEqual(applied["inlier_threshold"], 0.05)
        count = len(self.log.snapshot())
        self.assertTrue(self.log.wait_for(count + 5, timeout=20.0))
        # The core has no setters: the estimator is rebuilt, and the trajectory continues in a new segment.
        self.assertEqual(self.log.snapshot()[-1].segment, segment + 1)

    def test_map_services(self):
        if not rospy.get_param("~map", False):
            # A rostest node cannot report a skip (it would count as a pass): check what map:=false means.
            with self.assertRaises(rospy.ROSException):
                rospy.wait_for_service("map_server/save_map", timeout=3.0)
            return
        time.sleep(2.0)
        saved = service("map_server/save_map", SaveFile)(os.path.join(self.out, "map.bt"))
        self.assertTrue(saved.success, saved.message)
        self.assertGreater(os.path.getsize(os.path.join(self.out, "map.bt")), 0)
        self.assertFalse(service("map_server/save_map", SaveFile)(UNWRITABLE + ".bt").success)
        got = service("map_server/get_map", GetOctomap)(0)
        self.assertTrue(got.success, got.message)
        self.assertGreater(len(got.map.data), 0)
        coarse = service("map_server/get_map", GetOctomap)(10)
        self.assertTrue(coarse.success, coarse.message)
        self.assertTrue(service("map_server/reset", Trigger)().success)


if __name__ == "__main__":
    rospy.init_node("services_check")
    rostest.rosrun("kinect_vo_bringup", "services", Services, sys.argv)
