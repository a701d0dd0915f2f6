#!/usr/bin/python3
"""The watchdog runs on a steady clock: the base drives under cmd_vel while /clock reads 1000 s, then
/clock jumps back to 900 s and cmd_vel stops. Before the fix the bridge compared ROS times (900 - 1000 is
never more than the timeout) and kept sending 200 mm/s for good. The stop is judged on the simulator's
own stamps (sim/true_pose: its start wall time plus simulated time, not /clock)."""
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from kobuki_test_utils import Latest, stamp_of_stop, wait_until

TIMEOUT = 0.6  # [s] cmd_vel/timeout
MAX_DELAY = TIMEOUT + 0.45  # [s, simulator's clock] timeout + one packet + motor lag + delivery


class ClockPublisher(threading.Thread):
    """Publishes /clock at 100 Hz, advancing with the wall clock from a settable origin."""

    def __init__(self, start):
        super().__init__(daemon=True)
        self.pub = rospy.Publisher('/clock', Clock, queue_size=10)
        self.lock = threading.Lock()
        self.set(start)

    def set(self, seconds):
        with self.lock:
            self.origin = seconds
            self.wall = time.monotonic()

    def run(self):
        while not rospy.core.is_shutdown():
            with self.lock:
                now = self.origin + (time.monotonic() - self.wall)
            self.pub.publish(Clock(clock=rospy.Time.from_sec(now)))
            time.sleep(0.01)


class ClockBackwardsTest(unittest.TestCase):
    def test_watchdog_survives_ros_time_going_backwards(self):
        clock = ClockPublisher(1000.0)
        clock.start()
        truth = Latest('sim/true_pose', Odometry, keep=True)
        odom = Latest('odom', Odometry)
        pub = rospy.Publisher('cmd_vel', Twist, queue_size=1)
        self.assertTrue(wait_until(lambda: odom.count > 10, 30.0), 'no odometry from the bridge')
        self.assertTrue(wait_until(lambda: odom.get().header.stamp.to_sec() > 999.0, 10.0),
                        'the bridge does not run on /clock')

        command = Twist()
        command.linear.x = 0.2
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            pub.publish(command)
            time.sleep(0.1)
        self.assertGreater(truth.get().twist.twist.linear.x, 0.15, 'the base does not drive under cmd_vel')

        # The last cmd_vel went out at ROS time ~1001.5; now ROS time is 900 s and no cmd_vel comes.
        clock.set(900.0)
        last_command_stamp = truth.get().header.stamp.to_sec()
        truth.clear_history()
        self.assertTrue(wait_until(lambda: stamp_of_stop(truth.snapshot(), last_command_stamp) is not None, 10.0),
                        'the base kept driving after ROS time went back 100 s')
        delay = stamp_of_stop(truth.snapshot(), last_command_stamp) - last_command_stamp
        rospy.loginfo('clock_backwards: base stopped %.3f s (simulator clock) after the last cmd_vel', delay)
        self.assertLess(delay, MAX_DELAY)
        self.assertTrue(wait_until(lambda: odom.get().header.stamp.to_sec() < 950.0, 10.0),
                        'odometry stamps did not follow /clock back')


if __name__ == '__main__':
    rospy.init_node('clock_backwards_test')
    rostest.rosrun('kobuki_bridge', 'clock_backwards', ClockBackwardsTest)
