#!/usr/bin/python3
"""Regression: a 3 m square driven by the motion commands (straight 3 m, rotate 90 deg CCW, four
times) against the simulator. The gyro-heading odometry must end within 5 cm and 2 deg of the
simulator's true pose; the encoder-heading odometry, computed side by side, must end visibly
further off (the thesis measured 37 mm vs 150 mm on the real base)."""
import math
import sys
import time
import unittest

import actionlib
import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from nav_msgs.msg import Odometry

from kobuki_bridge.msg import MotionAction, MotionGoal
from kobuki_test_utils import Diagnostics, Latest, angle_diff, pose2d, wait_until

SIDE = 3.0  # [m]
TERMINAL = (GoalStatus.SUCCEEDED, GoalStatus.ABORTED, GoalStatus.REJECTED, GoalStatus.PREEMPTED,
            GoalStatus.RECALLED, GoalStatus.LOST)


class SquareTest(unittest.TestCase):
    def test_square_gyro_beats_encoder(self):
        odom = Latest('odom', Odometry)
        encoder = Latest('odom_encoder', Odometry)
        truth = Latest('sim/true_pose', Odometry)
        diagnostics = Diagnostics()
        client = actionlib.SimpleActionClient('motion', MotionAction)
        self.assertTrue(wait_until(lambda: client.wait_for_server(rospy.Duration(0.1)), 15.0),
                        'motion action server not up')
        ok = wait_until(lambda: odom.get() and encoder.get() and truth.get() and diagnostics.get('Firmware')
                        and diagnostics.get('Firmware').level == 0, 15.0)
        self.assertTrue(ok, 'bridge never reported odometry with an accepted firmware')

        legs = []
        for _ in range(4):
            legs.append(MotionGoal(command=MotionGoal.MOVE_STRAIGHT, amount=SIDE))
            legs.append(MotionGoal(command=MotionGoal.ROTATE_CCW, amount=math.pi / 2.0))
        for i, goal in enumerate(legs):
            client.send_goal(goal)
            finished = wait_until(lambda: client.get_state() in TERMINAL, 20.0)
            self.assertTrue(finished, 'leg %d did not finish within 20 s (wall)' % i)
            self.assertEqual(client.get_state(), GoalStatus.SUCCEEDED,
                             'leg %d: %s' % (i, client.get_goal_status_text()))
            result = client.get_result()
            self.assertTrue(result.success)
            self.assertAlmostEqual(result.achieved, goal.amount, delta=0.01)

        # let the base settle (about 0.5 s simulated)
        start_count = truth.count
        wait_until(lambda: truth.count > start_count + 25, 5.0)
        tx, ty, tth = pose2d(truth.get())
        gx, gy, gth = pose2d(odom.get())
        ex, ey, eth = pose2d(encoder.get())
        gyro_error = math.hypot(gx - tx, gy - ty)
        encoder_error = math.hypot(ex - tx, ey - ty)
        gyro_heading = abs(angle_diff(gth, tth))
        encoder_heading = abs(angle_diff(eth, tth))
        report = ('3 m square: gyro heading end error %.1f mm / %.2f deg, encoder heading end error %.1f mm / '
                  '%.2f deg (true end pose %.3f %.3f m)' % (gyro_error * 1000, math.degrees(gyro_heading),
                                                          encoder_error * 1000, math.degrees(encoder_heading), tx, ty))
        rospy.loginfo(report)
        sys.stdout.write(report + '\n')
        self.assertLess(gyro_error, 0.05, report)
        self.assertLess(gyro_heading, math.radians(2.0), report)
        self.assertGreater(encoder_error, 1.5 * gyro_error, report)
        self.assertGreater(encoder_error, 0.08, report)
        # the square really was driven (the base came back near its start)
        self.assertLess(math.hypot(tx, ty), 0.3, report)


if __name__ == '__main__':
    rospy.init_node('square_gyro_vs_encoder_test')
    rostest.rosrun('kobuki_bridge', 'square_gyro_vs_encoder', SquareTest)
