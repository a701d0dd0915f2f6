#!/usr/bin/python3
"""Unplug: the simulator closes its pseudo-terminal and removes the device symlink for 2 s. The
bridge must notice, keep retrying without exiting, and stream odometry again within 6 s of the
device coming back, with the pose continuous."""
import math
import time
import unittest

import rospy
import rostest
from nav_msgs.msg import Odometry
from std_msgs.msg import Bool

from kobuki_bridge.srv import Unplug
from kobuki_test_utils import Diagnostics, Latest, pose2d, wait_until

RECONNECT_LIMIT = 6.0  # [s]


class ReconnectTest(unittest.TestCase):
    def test_reconnects_after_unplug(self):
        odom = Latest('odom', Odometry)
        connected = Latest('sim/connected', Bool)
        diagnostics = Diagnostics()
        self.assertTrue(wait_until(lambda: odom.count > 10, 15.0), 'no odometry before the unplug')
        rospy.wait_for_service('sim/unplug', 10.0)
        before = pose2d(odom.get())

        unplug = rospy.ServiceProxy('sim/unplug', Unplug)
        self.assertTrue(unplug(2.0).success)
        self.assertTrue(wait_until(lambda: connected.get() is not None and not connected.get().data, 2.0))
        # the link is really gone: odometry stops
        time.sleep(0.5)
        count = odom.count
        time.sleep(1.0)
        self.assertEqual(odom.count, count, 'odometry kept coming while the device was unplugged')
        link = diagnostics.get('Link')
        self.assertTrue(link is not None and link.level == 2, 'Link diagnostics did not report the loss')

        self.assertTrue(wait_until(lambda: connected.get().data, 5.0), 'the simulator did not come back')
        replugged = time.monotonic()
        count = odom.count
        back = wait_until(lambda: odom.count > count + 5, RECONNECT_LIMIT + 2.0)
        delay = time.monotonic() - replugged
        self.assertTrue(back, 'no odometry %.1f s after the device came back' % delay)
        rospy.loginfo('reconnect: odometry back %.2f s after the device reappeared', delay)
        self.assertLess(delay, RECONNECT_LIMIT)
        after = pose2d(odom.get())
        self.assertLess(math.hypot(after[0] - before[0], after[1] - before[1]), 0.01, 'pose jumped across the reconnect')
        self.assertTrue(wait_until(lambda: diagnostics.get('Link').level == 0 and
                                   diagnostics.value('Link', 'Reconnects') not in (None, '0'), 3.0))


if __name__ == '__main__':
    rospy.init_node('reconnect_test')
    rostest.rosrun('kobuki_bridge', 'reconnect', ReconnectTest)
