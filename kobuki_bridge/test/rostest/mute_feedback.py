#!/usr/bin/python3
"""The simulator stops streaming feedback (sim/mute) but keeps obeying commands, while cmd_vel keeps
coming: the watchdog cannot stop the base, the bridge's stale-data stop (sensor_timeout 0.2 s, sent by the
I/O loop without waiting for a packet) must. Then feedback returns and the base drives again. Judged on
the simulator's stamps; wall-clock bounds are generous deadlines."""
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import Bool

from kobuki_test_utils import Latest, stamp_of_stop, wait_until

SPEED = 0.2  # [m/s]
# sensor_timeout 0.2 s + I/O loop poll 0.02 s + motor lag below 0.01 m/s (~0.15 s) + slack; below what the
# watchdog could do (it cannot: cmd_vel keeps coming)
MAX_DELAY = 0.5


class Commander(threading.Thread):
    def __init__(self):
        super().__init__(daemon=True)
        self.pub = rospy.Publisher('cmd_vel', Twist, queue_size=1)

    def run(self):
        command = Twist()
        command.linear.x = SPEED
        while not rospy.is_shutdown():
            self.pub.publish(command)
            time.sleep(0.1)


class MuteFeedbackTest(unittest.TestCase):
    def test_stale_feedback_stops_the_base(self):
        truth = Latest('sim/true_pose', Odometry, keep=True)
        odom = Latest('odom', Odometry)
        mute = rospy.Publisher('sim/mute', Bool, queue_size=1, latch=True)
        self.assertTrue(wait_until(lambda: odom.count > 10, 30.0), 'no odometry from the bridge')
        Commander().start()
        self.assertTrue(wait_until(lambda: truth.get().twist.twist.linear.x > 0.9 * SPEED, 20.0),
                        'the base does not drive under cmd_vel')
        time.sleep(0.5)

        truth.clear_history()
        mute.publish(Bool(data=True))
        mute_stamp = truth.get().header.stamp.to_sec()
        self.assertTrue(wait_until(lambda: stamp_of_stop(truth.snapshot(), mute_stamp) is not None, 10.0),
                        'the base kept driving without feedback')
        delay = stamp_of_stop(truth.snapshot(), mute_stamp) - mute_stamp
        rospy.loginfo('mute_feedback: base stopped %.3f s (simulated clock) after the feedback stopped', delay)
        self.assertLess(delay, MAX_DELAY)
        # it stays stopped while mute (cmd_vel still arriving), over 1.5 s of simulated time
        stop = stamp_of_stop(truth.snapshot(), mute_stamp)
        self.assertTrue(wait_until(lambda: truth.get().header.stamp.to_sec() > stop + 1.5, 10.0))
        self.assertTrue(all(abs(m.twist.twist.linear.x) < 0.01 for (_, m) in truth.snapshot()
                            if m.header.stamp.to_sec() > stop), 'the base moved again without feedback')

        count = odom.count
        mute.publish(Bool(data=False))
        self.assertTrue(wait_until(lambda: odom.count > count + 10, 15.0), 'odometry did not come back')
        self.assertTrue(wait_until(lambda: truth.get().twist.twist.linear.x > 0.9 * SPEED, 10.0),
                        'the base did not drive again once feedback returned')


if __name__ == '__main__':
    rospy.init_node('mute_feedback_test')
    rostest.rosrun('kobuki_bridge', 'mute_feedback', MuteFeedbackTest)
