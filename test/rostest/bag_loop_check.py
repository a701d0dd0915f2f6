#!/usr/bin/env python3
"""rosbag play --loop restarts the bag's time: the estimator must reset cleanly (a new trajectory segment that
starts at the origin again) and track the second pass like the first, in the same manager."""
import os
import sys
import time
import unittest

import rospy
import rostest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from graph_helpers import TRACKED, StatusLog  # noqa: E402


class BagLoop(unittest.TestCase):
    def test_loop_starts_a_new_segment(self):
        log = StatusLog()
        deadline = time.time() + 60.0
        while time.time() < deadline:
            second = [s for s in log.snapshot() if s.segment >= 1]
            if len(second) >= 30:
                break
            time.sleep(0.2)
        statuses = log.snapshot()
        second = [s for s in statuses if s.segment == 1]
        self.assertGreaterEqual(len(second), 30, f"segments seen: {sorted({s.segment for s in statuses})}")
        first_pass = [s for s in statuses if s.segment == 0]
        self.assertTrue(first_pass, "the first pass is missing")
        # The reset happens where the stamps go back, not elsewhere.
        for a, b in zip(statuses, statuses[1:]):
            if b.segment != a.segment:
                self.assertLess(b.header.stamp, a.header.stamp, "a new segment without time going back")
        tracked = sum(s.state in TRACKED for s in second)
        self.assertGreaterEqual(tracked / len(second), 0.9, f"second pass: {tracked}/{len(second)} tracked")
        self.assertEqual(second[0].landmarks, second[0].features, "the second pass did not start with an empty map")


if __name__ == "__main__":
    rospy.init_node("bag_loop_check")
    rostest.rosrun("kinect_vo_bringup", "bag_loop", BagLoop, sys.argv)
