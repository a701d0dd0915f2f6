#!/usr/bin/python3
"""The command watchdog: the base drives while cmd_vel arrives and is stopped about 0.6 s after
the last one (measured on the simulator's true twist), not earlier."""
import math
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry

from kobuki_test_utils import Diagnostics, Latest, wait_until

TIMEOUT = 0.6  # [s], cmd_vel/timeout of the bridge


class WatchdogTest(unittest.TestCase):
    def test_base_stops_after_silence(self):
        truth = Latest('sim/true_pose', Odometry, keep=True)
        diagnostics = Diagnostics()
        pub = rospy.Publisher('cmd_vel', Twist, queue_size=1)
        ok = wait_until(lambda: diagnostics.get('Firmware') and diagnostics.get('Firmware').level == 0, 15.0)
        self.assertTrue(ok, 'bridge never accepted the firmware')
        wait_until(lambda: pub.get_num_connections() > 0, 5.0)

        command = Twist()
        command.linear.x = 0.2
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            pub.publish(command)
            time.sleep(0.1)
        last_command = time.monotonic()
        speed = truth.get().twist.twist.linear.x
        self.assertGreater(speed, 0.15, 'the base did not drive under cmd_vel (%.3f m/s)' % speed)

        truth.clear_history()
        stopped = wait_until(lambda: abs(truth.get().twist.twist.linear.x) < 0.01, 3.0)
        stop_delay = time.monotonic() - last_command
        self.assertTrue(stopped, 'the base was still moving 3 s after the last cmd_vel')
        history = truth.snapshot()
        early = [m.twist.twist.linear.x for (t, m) in history if t - last_command < TIMEOUT - 0.15]
        self.assertTrue(early and min(early) > 0.15, 'the base stopped before the watchdog timeout')
        rospy.loginfo('watchdog: base stopped %.2f s after the last cmd_vel', stop_delay)
        # timeout + one packet + motor lag (~0.15 s) + scheduling slack
        self.assertLess(stop_delay, TIMEOUT + 0.4)
        self.assertGreater(stop_delay, TIMEOUT - 0.1)
        # it stays stopped
        time.sleep(0.5)
        self.assertLess(abs(truth.get().twist.twist.linear.x), 0.01)
        trips = wait_until(lambda: diagnostics.value('Watchdog', 'Trips') not in (None, '0'), 3.0)
        self.assertTrue(trips, 'the watchdog trip was not reported in diagnostics')


if __name__ == '__main__':
    rospy.init_node('watchdog_test')
    rostest.rosrun('kobuki_bridge', 'watchdog', WatchdogTest)
