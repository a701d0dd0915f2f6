#!/usr/bin/env python3
"""The nodelet graph on the sample bag keeps its accuracy: after the bag, vo/save_trajectory writes a TUM file
whose ATE RMSE (~max_ate [m]), translation RPE per second (~max_rpe_translation [m/s]) and rotation RPE per
second (~max_rpe_rotation [deg/s]), by kinect_vo_evaluate against the motion capture, are within their limits
(the measured values plus a margin, see graph_accuracy.test), with no NaN and most frames tracked."""
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import rospy
import rostest
from kinect_vo_msgs.srv import SaveFile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from graph_helpers import TRACKED, StatusLog  # noqa: E402


class GraphAccuracy(unittest.TestCase):
    def test_ate_and_rpe_within_tolerance(self):
        groundtruth = rospy.get_param("~groundtruth")
        max_rpe = float(rospy.get_param("~max_rpe_rotation"))
        max_rpe_translation = float(rospy.get_param("~max_rpe_translation"))
        max_ate = float(rospy.get_param("~max_ate"))
        min_tracked = float(rospy.get_param("~min_tracked", 0.9))
        min_frames = int(rospy.get_param("~min_frames", 60))
        log = StatusLog()
        self.assertTrue(log.wait_until_quiet(quiet=3.0, timeout=45.0), "no vo/status, or it never stopped")
        statuses = log.snapshot()
        self.assertGreaterEqual(len(statuses), min_frames, "too few frames went through the graph")
        tracked = sum(s.state in TRACKED for s in statuses)
        self.assertGreaterEqual(tracked / len(statuses), min_tracked, f"only {tracked}/{len(statuses)} tracked")
        self.assertEqual({s.segment for s in statuses}, {0}, "the estimator restarted during a single pass")

        # The estimator saves only inside its output_directory (the .test sets a fresh one).
        out_root = rospy.get_param("/pose_estimator/output_directory")
        os.makedirs(out_root, exist_ok=True)
        out = tempfile.mkdtemp(prefix="graph_accuracy_", dir=out_root)
        try:
            rospy.wait_for_service("vo/save_trajectory", timeout=10.0)
            path = os.path.join(out, "trajectory.txt")
            reply = rospy.ServiceProxy("vo/save_trajectory", SaveFile)(path)
            self.assertTrue(reply.success, reply.message)
            with open(path) as f:
                rows = [line.split() for line in f if line.strip() and not line.startswith("#")]
            self.assertEqual(len(rows), len(statuses))
            self.assertTrue(all(math.isfinite(float(v)) for r in rows for v in r), "NaN in the trajectory")
            tool = shutil.which("kinect_vo_evaluate")
            self.assertIsNotNone(tool, "kinect_vo_evaluate is not on PATH")
            run = subprocess.run(["/usr/bin/python3", tool, groundtruth, path, "--out", os.path.join(out, "eval")],
                                 capture_output=True, text=True, timeout=120)
            self.assertEqual(run.returncode, 0, run.stderr)
            with open(os.path.join(out, "eval", "metrics.json")) as f:
                metrics = json.load(f)
            rpe = metrics["rpe_per_second_rotation_rmse_deg_per_s"]
            rpe_translation = metrics["rpe_per_second_translation_rmse_m_per_s"]
            ate = metrics["ate_rmse_m"]
            rospy.loginfo("graph accuracy: %d frames, %d tracked, %d associated, ATE %.4f m (limit %.4f), "
                          "RPE %.4f m/s (limit %.4f), %.3f deg/s (limit %.3f)", len(statuses), tracked,
                          metrics["associated_poses"], ate, max_ate, rpe_translation, max_rpe_translation, rpe,
                          max_rpe)
            # Every pose of the trajectory is judged, not a lucky subset of it.
            self.assertGreaterEqual(metrics["associated_poses"], 0.95 * len(rows))
            for value in (ate, rpe_translation, rpe):
                self.assertTrue(math.isfinite(value), metrics)
            self.assertLessEqual(ate, max_ate, "ATE RMSE [m]")
            self.assertLessEqual(rpe_translation, max_rpe_translation, "translation RPE [m/s]")
            self.assertLessEqual(rpe, max_rpe, "rotation RPE [deg/s]")
        finally:
            shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    rospy.init_node("graph_accuracy_check")
    rostest.rosrun("kinect_vo_bringup", "graph_accuracy", GraphAccuracy, sys.argv)
