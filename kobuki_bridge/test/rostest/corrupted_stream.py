#!/usr/bin/python3
"""A corrupted stream (flipped bytes, truncated packets, garbage, shuffled and unknown
sub-payloads): odometry keeps coming at most of the packet rate, never jumps, and still tracks
the simulator's true pose while the base drives an arc."""
import math
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry

from kobuki_test_utils import Diagnostics, Latest, angle_diff, pose2d, wait_until


class CorruptedStreamTest(unittest.TestCase):
    def test_odometry_stays_continuous(self):
        odom = Latest('odom', Odometry, keep=True)
        truth = Latest('sim/true_pose', Odometry)
        diagnostics = Diagnostics()
        pub = rospy.Publisher('cmd_vel', Twist, queue_size=1)
        ok = wait_until(lambda: diagnostics.get('Firmware') and diagnostics.get('Firmware').level == 0, 15.0)
        self.assertTrue(ok, 'bridge never accepted the firmware through the corrupted stream')
        wait_until(lambda: pub.get_num_connections() > 0, 5.0)
        start_truth = pose2d(truth.get())
        start_odom = pose2d(odom.get())

        odom.clear_history()
        command = Twist()
        command.linear.x = 0.25
        command.angular.z = 0.4
        started = time.monotonic()
        while time.monotonic() - started < 5.0:
            pub.publish(command)
            time.sleep(0.05)
        pub.publish(Twist())
        duration = time.monotonic() - started
        history = odom.snapshot()
        wait_until(lambda: abs(truth.get().twist.twist.linear.x) < 0.005, 3.0)
        time.sleep(0.2)

        rate = len(history) / duration
        self.assertGreater(rate, 30.0, 'odometry rate %.1f Hz (50 Hz stream, ~20 %% damaged)' % rate)
        max_gap = max(history[i + 1][1].header.stamp.to_sec() - history[i][1].header.stamp.to_sec()
                      for i in range(len(history) - 1))
        self.assertLess(max_gap, 0.25, 'odometry stalled for %.2f s' % max_gap)
        for (_, a), (_, b) in zip(history, history[1:]):
            dt = max(b.header.stamp.to_sec() - a.header.stamp.to_sec(), 0.0)
            ax, ay, ath = pose2d(a)
            bx, by, bth = pose2d(b)
            step = math.hypot(bx - ax, by - ay)
            turn = abs(angle_diff(bth, ath))
            self.assertLess(step, 0.7 * dt + 0.02, 'odometry jumped %.3f m in %.3f s' % (step, dt))
            self.assertLess(turn, 2.0 * dt + 0.02, 'odometry turned %.3f rad in %.3f s' % (turn, dt))

        tx, ty, tth = pose2d(truth.get())
        ox, oy, oth = pose2d(odom.get())
        true_motion = math.hypot(tx - start_truth[0], ty - start_truth[1])
        odom_motion = math.hypot(ox - start_odom[0], oy - start_odom[1])
        self.assertGreater(true_motion, 0.8, 'the base did not drive')
        self.assertAlmostEqual(odom_motion, true_motion, delta=0.05)
        turned_true = angle_diff(tth, start_truth[2])
        turned_odom = angle_diff(oth, start_odom[2])
        self.assertAlmostEqual(turned_odom, turned_true, delta=math.radians(3.0))
        errors = int(diagnostics.value('Link', 'Checksum errors') or 0)
        self.assertGreater(errors, 20, 'the simulator did not corrupt the stream')
        rospy.loginfo('corrupted stream: %.1f Hz odometry, max gap %.3f s, %d checksum errors, odom %.3f m vs true '
                      '%.3f m', rate, max_gap, errors, odom_motion, true_motion)


if __name__ == '__main__':
    rospy.init_node('corrupted_stream_test')
    rostest.rosrun('kobuki_bridge', 'corrupted_stream', CorruptedStreamTest)
