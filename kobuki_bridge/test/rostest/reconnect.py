#!/usr/bin/python3
"""Unplug while the base drives: the simulator closes its pseudo-terminal and removes the device symlink
for 3 s while cmd_vel keeps coming. The bridge must notice, keep retrying without exiting, stream odometry
again within 6 s of the device coming back, and its pose must be continuous across the gap: it neither
jumps nor restarts at zero (the motion during the gap is unobserved, so odometry resumes from where it
stopped), and after the reconnect it tracks the base's true motion again.
The simulated base keeps its last command while unplugged (no firmware timeout, the worst case), so the
base really moves across the reconnect; the stop the bridge sends after reopening is followed at once by
the still-arriving cmd_vel. Durations are judged by stamps; wall-clock bounds are generous deadlines."""
import bisect
import math
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import Bool

from kobuki_bridge.srv import Unplug
from kobuki_test_utils import Diagnostics, Latest, pose2d, wait_until

RECONNECT_LIMIT = 6.0  # [s]
SPEED = 0.15  # [m/s]


class Driver(threading.Thread):
    """Publishes cmd_vel at 10 Hz until stopped."""

    def __init__(self):
        super().__init__(daemon=True)
        self.pub = rospy.Publisher('cmd_vel', Twist, queue_size=1)
        self.running = True

    def run(self):
        command = Twist()
        command.linear.x = SPEED
        while self.running and not rospy.is_shutdown():
            self.pub.publish(command)
            time.sleep(0.1)


def position_at(history, stamp):
    """(x, y) of the message in history (a stamp-ordered list of (wall, Odometry)) nearest to stamp [s]."""
    stamps = [m.header.stamp.to_sec() for (_, m) in history]
    i = min(max(bisect.bisect_left(stamps, stamp), 0), len(stamps) - 1)
    if i > 0 and abs(stamps[i - 1] - stamp) < abs(stamps[i] - stamp):
        i -= 1
    p = history[i][1].pose.pose.position
    return p.x, p.y, stamps[i]


class ReconnectTest(unittest.TestCase):
    def test_reconnects_after_unplug_while_driving(self):
        odom = Latest('odom', Odometry, keep=True)
        truth = Latest('sim/true_pose', Odometry, keep=True)
        connected = Latest('sim/connected', Bool)
        diagnostics = Diagnostics()
        self.assertTrue(wait_until(lambda: odom.count > 10, 30.0), 'no odometry before the unplug')
        rospy.wait_for_service('sim/unplug', 10.0)
        driver = Driver()
        driver.start()
        self.assertTrue(wait_until(lambda: truth.get().twist.twist.linear.x > 0.8 * SPEED, 10.0),
                        'the base does not drive under cmd_vel')
        time.sleep(1.0)  # away from the origin, so a reset to it would show

        unplug = rospy.ServiceProxy('sim/unplug', Unplug)
        self.assertTrue(unplug(3.0).success)
        self.assertTrue(wait_until(lambda: connected.get() is not None and not connected.get().data, 5.0))
        # the link is really gone: diagnostics say so (published every 1-2 s), odometry stops
        lost = wait_until(lambda: diagnostics.get('Link') is not None and diagnostics.get('Link').level == 2, 2.5)
        self.assertTrue(lost, 'Link diagnostics did not report the loss: %s' % diagnostics.get('Link'))
        count = odom.count
        time.sleep(0.3)
        self.assertEqual(odom.count, count, 'odometry kept coming while the device was unplugged')
        last_before = odom.get()
        odom.clear_history()

        self.assertTrue(wait_until(lambda: connected.get().data, 10.0), 'the simulator did not come back')
        replugged = time.monotonic()
        back = wait_until(lambda: len(odom.snapshot()) > 5, RECONNECT_LIMIT + 4.0)
        delay = time.monotonic() - replugged
        self.assertTrue(back, 'no odometry %.1f s after the device came back' % delay)
        rospy.loginfo('reconnect: odometry back %.2f s after the device reappeared', delay)
        self.assertLess(delay, RECONNECT_LIMIT)

        # Continuity: the first pose after the gap is where the last one before it was (plus at most a
        # few packets of driving), not a jump by the unobserved travel and not a reset to the origin.
        first_after = odom.snapshot()[0][1]
        (x0, y0, _), (x1, y1, _) = pose2d(last_before), pose2d(first_after)
        jump = math.hypot(x1 - x0, y1 - y0)
        gap = first_after.header.stamp.to_sec() - last_before.header.stamp.to_sec()
        rospy.loginfo('reconnect: %.3f m between the last pose before and the first after a %.2f s gap', jump, gap)
        self.assertLess(jump, 0.03, 'pose jumped across the reconnect')
        self.assertGreater(math.hypot(x1, y1), 0.05, 'odometry restarted at the origin')
        # The base did move across the gap (so the check above means something).
        truth_history = truth.snapshot()
        tx0, ty0, _ = position_at(truth_history, last_before.header.stamp.to_sec())
        tx1, ty1, _ = position_at(truth_history, first_after.header.stamp.to_sec())
        self.assertGreater(math.hypot(tx1 - tx0, ty1 - ty0), 0.1, 'the base did not move during the unplug')

        # Tracking after the reconnect: over 1.5 s of stamps, odometry moves as the true base does.
        start_stamp = first_after.header.stamp.to_sec()
        self.assertTrue(wait_until(lambda: odom.get().header.stamp.to_sec() > start_stamp + 1.5, 15.0))
        end_msg = odom.get()
        ox = pose2d(end_msg)[0] - x1, pose2d(end_msg)[1] - y1
        truth_history = truth.snapshot()
        sx, sy, _ = position_at(truth_history, start_stamp)
        ex, ey, _ = position_at(truth_history, end_msg.header.stamp.to_sec())
        odom_travel, true_travel = math.hypot(*ox), math.hypot(ex - sx, ey - sy)
        rospy.loginfo('reconnect: after it, odometry travelled %.3f m, the true base %.3f m', odom_travel, true_travel)
        self.assertGreater(true_travel, 0.1, 'the base did not drive again after the reconnect')
        self.assertLess(abs(odom_travel - true_travel), 0.2 * true_travel + 0.02)
        driver.running = False
        self.assertTrue(wait_until(lambda: diagnostics.get('Link').level == 0 and
                                   diagnostics.value('Link', 'Reconnects') not in (None, '0'), 5.0))


if __name__ == '__main__':
    rospy.init_node('reconnect_test')
    rostest.rosrun('kobuki_bridge', 'reconnect', ReconnectTest)
