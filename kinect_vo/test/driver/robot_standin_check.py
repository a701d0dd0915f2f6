#!/usr/bin/env python3
"""robot.launch on the stand-in Kinect produces odometry and a map (see robot_standin.test)."""

import math
import os
import sys
import unittest

import rospy
import rostest
from nav_msgs.msg import Odometry

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import driver_test_helpers as h  # noqa: E402


class RobotStandinTest(unittest.TestCase):
    def test_odometry_and_map(self):
        odom = h.Counter('vo/odometry', Odometry)
        octomap = h.Counter('octomap_binary', rospy.AnyMsg)
        self.assertTrue(h.wait_for(lambda: odom.get()[0] >= 30, 40.0),
                        'only %d vo/odometry messages' % odom.get()[0])
        _, last, _ = odom.get()
        p, q = last.pose.pose.position, last.pose.pose.orientation
        values = [p.x, p.y, p.z, q.x, q.y, q.z, q.w] + list(last.pose.covariance)
        self.assertTrue(all(math.isfinite(v) for v in values), 'non-finite odometry: %s' % last)
        self.assertEqual(last.header.frame_id, 'odom')
        self.assertTrue(h.wait_for(lambda: octomap.get()[0] >= 1, 15.0), 'no map on octomap_binary')
        rospy.loginfo('%d odometry messages, %d maps; last pose (%.3f, %.3f, %.3f)', odom.get()[0],
                      octomap.get()[0], p.x, p.y, p.z)


if __name__ == '__main__':
    rospy.init_node('robot_standin_check')
    rostest.rosrun('kinect_vo', 'robot_standin_check', RobotStandinTest)
