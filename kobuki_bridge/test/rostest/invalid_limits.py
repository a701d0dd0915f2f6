#!/usr/bin/python3
"""A negative cmd_vel/max_linear_speed is refused: zero and forward cmd_vel never move the base (the
simulator's true twist stays zero), the diagnostics report the refusal naming the parameter, and
odometry keeps coming."""
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry

from kobuki_test_utils import Diagnostics, Latest, wait_until


class InvalidLimitsTest(unittest.TestCase):
    def test_refused_limit_holds_the_base(self):
        truth = Latest('sim/true_pose', Odometry, keep=True)
        odom = Latest('odom', Odometry)
        diagnostics = Diagnostics()
        pub = rospy.Publisher('cmd_vel', Twist, queue_size=1)
        self.assertTrue(wait_until(lambda: odom.count > 10, 30.0), 'no odometry from the bridge')
        self.assertTrue(wait_until(lambda: diagnostics.get('Parameters') is not None, 10.0), 'no Parameters status')
        status = diagnostics.get('Parameters')
        self.assertEqual(status.level, 2, 'Parameters not in ERROR: %s' % status.message)
        self.assertIn('cmd_vel/max_linear_speed', status.message)
        wait_until(lambda: pub.get_num_connections() > 0, 10.0)

        truth.clear_history()
        for speed in (0.0, 0.2, -0.2):
            command = Twist()
            command.linear.x = speed
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                pub.publish(command)
                time.sleep(0.1)
        history = truth.snapshot()
        self.assertGreater(len(history), 50, 'too few simulator samples to judge')
        fastest = max(abs(m.twist.twist.linear.x) for (_, m) in history)
        rospy.loginfo('invalid_limits: fastest true speed under a refused limit %.4f m/s', fastest)
        self.assertLess(fastest, 0.005, 'the base moved under a refused limit')
        count = odom.count
        self.assertTrue(wait_until(lambda: odom.count > count + 10, 5.0), 'odometry stopped')


if __name__ == '__main__':
    rospy.init_node('invalid_limits_test')
    rostest.rosrun('kobuki_bridge', 'invalid_limits', InvalidLimitsTest)
