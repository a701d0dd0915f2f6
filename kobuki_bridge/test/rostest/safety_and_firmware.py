#!/usr/bin/python3
"""Hazards and firmware. Namespace 'good' runs a supported firmware: a pressed bumper, a cliff
or a lifted wheel stop the base and refuse motion into them (cmd_vel and motion commands) until
they clear; backing away from a bumper stays possible. Namespace 'bad' runs firmware 2.0.0: the
bridge refuses it with a clear error, does not drive and publishes no odometry."""
import time
import unittest

import actionlib
import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry

from kobuki_bridge.msg import MotionAction, MotionGoal, SensorState
from kobuki_bridge.srv import SetHazards
from kobuki_test_utils import Diagnostics, Latest, wait_until

TERMINAL = (GoalStatus.SUCCEEDED, GoalStatus.ABORTED, GoalStatus.REJECTED, GoalStatus.PREEMPTED,
            GoalStatus.RECALLED, GoalStatus.LOST)


def drive(pub, linear, seconds):
    """Publishes cmd_vel for seconds [s, wall] (keeps the watchdog fed)."""
    command = Twist()
    command.linear.x = linear
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pub.publish(command)
        time.sleep(0.05)


class SafetyAndFirmwareTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.truth = Latest('/good/sim/true_pose', Odometry)
        cls.sensors = Latest('/good/sensors/state', SensorState)
        cls.diagnostics = Diagnostics('/good/kobuki_bridge')
        cls.pub = rospy.Publisher('/good/cmd_vel', Twist, queue_size=1)
        cls.client = actionlib.SimpleActionClient('/good/motion', MotionAction)
        rospy.wait_for_service('/good/sim/set_hazards', 15.0)
        cls.set_hazards = rospy.ServiceProxy('/good/sim/set_hazards', SetHazards)
        assert wait_until(lambda: cls.client.wait_for_server(rospy.Duration(0.1)), 15.0)
        assert wait_until(lambda: cls.diagnostics.get('Firmware') and cls.diagnostics.get('Firmware').level == 0, 15.0)
        assert wait_until(lambda: cls.pub.get_num_connections() > 0, 5.0)

    def speed(self):
        return self.truth.get().twist.twist.linear.x

    def send(self, command, amount, timeout=10.0):
        self.client.send_goal(MotionGoal(command=command, amount=amount))
        wait_until(lambda: self.client.get_state() in TERMINAL, timeout)
        return self.client.get_state(), self.client.get_goal_status_text()

    def test_1_bumper_blocks_forward_motion_until_released(self):
        self.assertTrue(self.set_hazards(SensorState.BUMPER_CENTRE, 0, 0).success)
        self.assertTrue(wait_until(lambda: self.sensors.get().bumper == SensorState.BUMPER_CENTRE, 2.0))
        drive(self.pub, 0.2, 1.0)
        self.assertLess(abs(self.speed()), 0.01, 'the base drove into the pressed bumper')
        drive(self.pub, -0.1, 1.0)
        self.assertLess(self.speed(), -0.08, 'backing away from the bumper was refused')
        drive(self.pub, 0.0, 0.5)
        state, text = self.send(MotionGoal.MOVE_STRAIGHT, 0.5)
        self.assertEqual(state, GoalStatus.REJECTED)
        self.assertIn('bumper', text)
        state, text = self.send(MotionGoal.ROTATE_CW, 0.5)
        self.assertEqual(state, GoalStatus.REJECTED)
        self.assertTrue(wait_until(lambda: self.diagnostics.get('Safety').level == 1, 3.0), 'Safety diagnostics')

        self.assertTrue(self.set_hazards(0, 0, 0).success)
        wait_until(lambda: self.sensors.get().bumper == 0, 2.0)
        drive(self.pub, 0.2, 1.0)
        self.assertGreater(self.speed(), 0.15, 'forward motion still refused after the bumper cleared')
        drive(self.pub, 0.0, 0.5)

    def test_2_lifted_wheel_allows_nothing(self):
        self.assertTrue(self.set_hazards(0, 0, SensorState.WHEEL_DROP_LEFT).success)
        wait_until(lambda: self.sensors.get().wheel_drop != 0, 2.0)
        drive(self.pub, -0.1, 1.0)
        self.assertLess(abs(self.speed()), 0.01, 'the base moved with a lifted wheel')
        self.assertTrue(self.set_hazards(0, 0, 0).success)
        wait_until(lambda: self.sensors.get().wheel_drop == 0, 2.0)

    def test_3_cliff_aborts_a_running_motion_command(self):
        self.client.send_goal(MotionGoal(command=MotionGoal.MOVE_STRAIGHT, amount=2.0))
        self.assertTrue(wait_until(lambda: self.speed() > 0.1, 5.0), 'the motion command did not start')
        self.assertTrue(self.set_hazards(0, SensorState.CLIFF_LEFT, 0).success)
        self.assertTrue(wait_until(lambda: self.client.get_state() in TERMINAL, 3.0))
        self.assertEqual(self.client.get_state(), GoalStatus.ABORTED)
        self.assertIn('cliff', self.client.get_goal_status_text())
        self.assertTrue(wait_until(lambda: abs(self.speed()) < 0.01, 1.0), 'the base did not stop at the cliff')
        self.assertTrue(self.set_hazards(0, 0, 0).success)

    def test_4_unsupported_firmware_is_refused(self):
        diagnostics = Diagnostics('/bad/kobuki_bridge')
        odom = Latest('/bad/odom', Odometry)
        truth = Latest('/bad/sim/true_pose', Odometry)
        pub = rospy.Publisher('/bad/cmd_vel', Twist, queue_size=1)
        client = actionlib.SimpleActionClient('/bad/motion', MotionAction)
        self.assertTrue(wait_until(lambda: diagnostics.get('Firmware') is not None and
                                   diagnostics.get('Firmware').level == 2, 10.0))
        self.assertIn('2.0.0', diagnostics.get('Firmware').message)
        wait_until(lambda: pub.get_num_connections() > 0, 5.0)
        drive(pub, 0.2, 1.0)
        self.assertLess(abs(truth.get().twist.twist.linear.x), 0.01, 'the bridge drove a refused firmware')
        self.assertEqual(odom.count, 0, 'odometry published for a refused firmware')
        self.assertTrue(wait_until(lambda: client.wait_for_server(rospy.Duration(0.1)), 5.0))
        client.send_goal(MotionGoal(command=MotionGoal.MOVE_STRAIGHT, amount=0.5))
        wait_until(lambda: client.get_state() in TERMINAL, 5.0)
        self.assertEqual(client.get_state(), GoalStatus.REJECTED)
        self.assertIn('not supported', client.get_goal_status_text())


if __name__ == '__main__':
    rospy.init_node('safety_and_firmware_test')
    rostest.rosrun('kobuki_bridge', 'safety_and_firmware', SafetyAndFirmwareTest)
