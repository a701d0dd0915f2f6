#!/usr/bin/python3
"""The bridge leaves the base standing when its process ends, and stops it when it comes back.

kobuki_sim keeps its last command forever (as nothing known says the firmware would not), so:
- SIGINT and SIGTERM while cmd_vel keeps arriving: the watchdog cannot be what stops the base (commands
  keep coming), and once the process is gone nothing else could; the base stops within 0.3 s of the
  signal (simulator's clock) only if the bridge wrote a stop on its way out (shutdown, SIGTERM handler).
- SIGKILL (no last word possible) with cmd_vel stopping too: the base keeps driving, until the respawned
  bridge opens the port and sends its stop first; it stops no later than shortly after the new bridge's
  first odometry.
Durations on the simulator's stamps; wall-clock bounds are generous deadlines."""
import os
import signal
import threading
import time
import unittest
import xmlrpc.client

import rosgraph
import rosnode
import rospy
import rostest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry

from kobuki_test_utils import Latest, stamp_of_stop, wait_until

SPEED = 0.2  # [m/s]
# [s, simulated clock] from the signal to a standing base. Below what the watchdog could do: its stop needs
# 0.6 s from the last cmd_vel delivered (at most 0.1 s before the signal) plus the motor lag, so a stop
# within 0.5 s is the bridge's own (SIGINT: roscpp shutdown, nodelet unload, destructor's stop, motor lag).
EXIT_STOP = 0.5


def pid_of(node):
    try:
        uri = rosnode.get_api_uri(rosgraph.Master('/stop_on_exit'), node, skip_cache=True)
        if not uri:
            return None
        code, _, pid = xmlrpc.client.ServerProxy(uri).getPid('/stop_on_exit')
        return pid if code == 1 else None
    except (OSError, rosnode.ROSNodeIOException, xmlrpc.client.Error):
        return None


class Commander(threading.Thread):
    def __init__(self):
        super().__init__(daemon=True)
        self.pub = rospy.Publisher('cmd_vel', Twist, queue_size=1)
        self.driving = False

    def run(self):
        command = Twist()
        command.linear.x = SPEED
        while not rospy.is_shutdown():
            if self.driving:
                self.pub.publish(command)
            time.sleep(0.1)


class StopOnExitTest(unittest.TestCase):
    def setUp(self):
        self.truth = Latest('sim/true_pose', Odometry, keep=True)
        self.odom = Latest('odom', Odometry, keep=True)
        self.commander = Commander()
        self.commander.start()

    def bridge_up(self, old_pid=None):
        """Waits for a bridge process (other than old_pid) that publishes odometry; returns its pid."""
        self.assertTrue(wait_until(lambda: pid_of('/kobuki_bridge') not in (None, old_pid), 30.0), 'no bridge')
        pid = pid_of('/kobuki_bridge')
        self.odom.clear_history()
        self.assertTrue(wait_until(lambda: len(self.odom.snapshot()) > 10, 30.0), 'the bridge publishes no odometry')
        return pid

    def drive(self):
        self.commander.driving = True
        self.assertTrue(wait_until(lambda: self.truth.get().twist.twist.linear.x > 0.9 * SPEED, 20.0),
                        'the base does not drive under cmd_vel')
        time.sleep(0.3)

    def check_stop_on_signal(self, sig, name):
        pid = self.bridge_up()
        self.drive()
        self.truth.clear_history()
        os.kill(pid, sig)
        signal_stamp = self.truth.get().header.stamp.to_sec()
        # cmd_vel keeps coming: only the bridge's last stop can stop the base
        self.assertTrue(wait_until(lambda: stamp_of_stop(self.truth.snapshot(), signal_stamp) is not None, 10.0),
                        'the base kept driving after %s to the bridge' % name)
        delay = stamp_of_stop(self.truth.snapshot(), signal_stamp) - signal_stamp
        rospy.loginfo('stop_on_exit: %s: base stopped %.3f s (simulated clock) after the signal', name, delay)
        self.assertLess(delay, EXIT_STOP)
        self.commander.driving = False
        return pid

    def test_stops_when_the_bridge_goes_and_comes_back(self):
        pid = self.check_stop_on_signal(signal.SIGINT, 'SIGINT')
        pid = self.bridge_up(pid)  # respawned
        pid = self.check_stop_on_signal(signal.SIGTERM, 'SIGTERM')
        pid = self.bridge_up(pid)

        # SIGKILL: no stop on the way out; the base keeps going until the new bridge's first stop.
        self.drive()
        self.commander.driving = False
        self.truth.clear_history()
        os.kill(pid, signal.SIGKILL)
        kill_stamp = self.truth.get().header.stamp.to_sec()
        self.assertTrue(wait_until(lambda: self.truth.get().header.stamp.to_sec() > kill_stamp + 0.9, 10.0))
        moving = [m for (_, m) in self.truth.snapshot() if m.header.stamp.to_sec() > kill_stamp + 0.8]
        self.assertTrue(moving and moving[0].twist.twist.linear.x > 0.9 * SPEED,
                        'the simulated base did not keep its last command (the test would prove nothing)')
        self.odom.clear_history()
        self.assertTrue(wait_until(lambda: stamp_of_stop(self.truth.snapshot(), kill_stamp) is not None, 30.0),
                        'the respawned bridge did not stop the base')
        stop = stamp_of_stop(self.truth.snapshot(), kill_stamp)
        self.assertTrue(wait_until(lambda: len(self.odom.snapshot()) > 0, 10.0), 'no odometry from the new bridge')
        first_odom = self.odom.snapshot()[0][1].header.stamp.to_sec()
        rospy.loginfo('stop_on_exit: SIGKILL: base stopped %.3f s after the kill, %.3f s after the new bridge\'s '
                      'first odometry', stop - kill_stamp, stop - first_odom)
        self.assertLess(stop - first_odom, EXIT_STOP)
        self.assertNotEqual(pid_of('/kobuki_bridge'), pid)


if __name__ == '__main__':
    rospy.init_node('stop_on_exit')
    rostest.rosrun('kobuki_bridge', 'stop_on_exit', StopOnExitTest)
