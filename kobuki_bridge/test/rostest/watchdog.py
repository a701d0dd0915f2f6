#!/usr/bin/python3
"""The command watchdog: the base drives while cmd_vel arrives and is stopped about 0.6 s after
the last one, not earlier. Judged by the simulator's own stamps (sim/true_pose is stamped with the
simulated base's clock, which advances with its physics): the delay is measured from the last
simulated moment seen while cmd_vel still came to the first simulated moment the base stands still.
Wall-clock bounds are only generous deadlines (shared, noisy machines)."""
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry

from kobuki_test_utils import Diagnostics, Latest, stamp_of_stop, wait_until

TIMEOUT = 0.6  # [s], cmd_vel/timeout of the bridge
# Stop delay on the simulated clock after the last cmd_vel: the timeout, plus up to one feedback period
# until the next command goes out, plus the motor lag to below 0.01 m/s (time constant 0.05 s: ~0.15 s),
# plus the age of the last simulated stamp the test had seen when it sent its last cmd_vel (delivery).
MIN_DELAY = TIMEOUT - 0.05
MAX_DELAY = TIMEOUT + 0.45


class WatchdogTest(unittest.TestCase):
    def test_base_stops_after_silence(self):
        truth = Latest('sim/true_pose', Odometry, keep=True)
        diagnostics = Diagnostics()
        pub = rospy.Publisher('cmd_vel', Twist, queue_size=1)
        ok = wait_until(lambda: diagnostics.get('Firmware') and diagnostics.get('Firmware').level == 0, 30.0)
        self.assertTrue(ok, 'bridge never accepted the firmware')
        wait_until(lambda: pub.get_num_connections() > 0, 10.0)

        command = Twist()
        command.linear.x = 0.2
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            pub.publish(command)
            time.sleep(0.1)
        # The simulated moment of the last cmd_vel, bounded from below by the newest stamp seen then.
        last_command_stamp = truth.get().header.stamp.to_sec()
        speed = truth.get().twist.twist.linear.x
        self.assertGreater(speed, 0.15, 'the base did not drive under cmd_vel (%.3f m/s)' % speed)

        truth.clear_history()
        stopped = wait_until(lambda: stamp_of_stop(truth.snapshot(), last_command_stamp) is not None, 10.0)
        self.assertTrue(stopped, 'the base was still moving 10 s (wall clock) after the last cmd_vel')
        history = truth.snapshot()
        stop_stamp = stamp_of_stop(history, last_command_stamp)
        delay = stop_stamp - last_command_stamp
        rospy.loginfo('watchdog: base stopped %.3f s (simulated clock) after the last cmd_vel', delay)
        early = [m.twist.twist.linear.x for (_, m) in history
                 if last_command_stamp < m.header.stamp.to_sec() < last_command_stamp + TIMEOUT - 0.1]
        self.assertTrue(early and min(early) > 0.15, 'the base stopped before the watchdog timeout')
        self.assertGreater(delay, MIN_DELAY)
        self.assertLess(delay, MAX_DELAY)
        # it stays stopped, for 0.5 s of simulated time
        t_end = stop_stamp + 0.5
        self.assertTrue(wait_until(lambda: truth.get().header.stamp.to_sec() > t_end, 10.0))
        later = [m for (_, m) in truth.snapshot() if m.header.stamp.to_sec() > stop_stamp]
        self.assertTrue(all(abs(m.twist.twist.linear.x) < 0.01 for m in later), 'the base moved again')
        trips = wait_until(lambda: diagnostics.value('Watchdog', 'Trips') not in (None, '0'), 5.0)
        self.assertTrue(trips, 'the watchdog trip was not reported in diagnostics')


if __name__ == '__main__':
    rospy.init_node('watchdog_test')
    rostest.rosrun('kobuki_bridge', 'watchdog', WatchdogTest)
