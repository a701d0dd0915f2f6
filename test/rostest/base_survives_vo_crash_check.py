#!/usr/bin/python3
"""The base survives a crash of the VO's nodelet manager (base_survives_vo_crash.test).

The base drives at 0.2 m/s under cmd_vel; the VO manager is killed with SIGKILL and cmd_vel stops at
the same moment (whatever commanded the base died with it). Checks: the manager is really gone; the
base stops within the command watchdog (0.6 s) plus one feedback period and the motor lag, measured on
the simulator's clock (sim/true_pose stamps); the bridge keeps publishing odometry afterwards, from the
same process (its pid unchanged: it survived, it was not respawned). Wall-clock bounds are generous
deadlines only."""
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

TIMEOUT = 0.6  # [s] cmd_vel/timeout of the bridge
MAX_DELAY = TIMEOUT + 0.45  # [s, simulated clock] timeout + one packet + motor lag + delivery of the last stamp
SPEED = 0.2  # [m/s]


def wait_until(predicate, timeout, step=0.02):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not rospy.is_shutdown():
        if predicate():
            return True
        time.sleep(step)
    return bool(predicate())


def pid_of(node):
    """The process id of a ROS node, asked over its XML-RPC API; None if it does not answer."""
    try:
        uri = rosnode.get_api_uri(rosgraph.Master('/base_survives_vo_crash'), node, skip_cache=True)
        if not uri:
            return None
        code, _, pid = xmlrpc.client.ServerProxy(uri).getPid('/base_survives_vo_crash')
        return pid if code == 1 else None
    except (OSError, rosnode.ROSNodeIOException, xmlrpc.client.Error):
        return None


def alive(pid):
    try:
        os.kill(pid, 0)
        return True
    except ProcessLookupError:
        return False


class Recorder:
    def __init__(self, topic):
        self.lock = threading.Lock()
        self.messages = []
        rospy.Subscriber(topic, Odometry, self.callback, queue_size=100)

    def callback(self, msg):
        with self.lock:
            self.messages.append(msg)

    def latest(self):
        with self.lock:
            return self.messages[-1] if self.messages else None

    def count(self):
        with self.lock:
            return len(self.messages)

    def after(self, stamp):
        with self.lock:
            return [m for m in self.messages if m.header.stamp.to_sec() > stamp]


class BaseSurvivesVoCrash(unittest.TestCase):
    def test_base_stops_and_odometry_continues(self):
        manager = rospy.get_param('~manager')
        bridge = rospy.get_param('~bridge')
        truth = Recorder('sim/true_pose')
        odom = Recorder('odom')
        cmd_vel = rospy.Publisher('cmd_vel', Twist, queue_size=1)

        self.assertTrue(wait_until(lambda: odom.count() > 20, 60.0), 'no odometry from the bridge')
        self.assertTrue(wait_until(lambda: pid_of(manager) is not None, 30.0), '%s not running' % manager)
        manager_pid, bridge_pid = pid_of(manager), pid_of(bridge)
        self.assertIsNotNone(bridge_pid, '%s not running' % bridge)
        self.assertNotEqual(manager_pid, bridge_pid, 'the bridge runs inside the VO manager')

        command = Twist()
        command.linear.x = SPEED
        end = time.monotonic() + 30.0
        while time.monotonic() < end:
            cmd_vel.publish(command)
            time.sleep(0.1)
            latest = truth.latest()
            if latest is not None and latest.twist.twist.linear.x > 0.9 * SPEED:
                break
        for _ in range(5):  # steady driving for a moment
            cmd_vel.publish(command)
            time.sleep(0.1)
        self.assertGreater(truth.latest().twist.twist.linear.x, 0.9 * SPEED, 'the base does not drive under cmd_vel')

        # The crash: SIGKILL, no chance to clean up; the commander is gone with it.
        os.kill(manager_pid, signal.SIGKILL)
        last_command_stamp = truth.latest().header.stamp.to_sec()
        odom_count = odom.count()
        self.assertTrue(wait_until(lambda: not alive(manager_pid), 10.0), 'the manager did not die')

        def stop_stamp():
            for m in truth.after(last_command_stamp):
                if abs(m.twist.twist.linear.x) < 0.01 and abs(m.twist.twist.angular.z) < 0.01:
                    return m.header.stamp.to_sec()
            return None

        self.assertTrue(wait_until(lambda: stop_stamp() is not None, 15.0),
                        'the base was still driving 15 s (wall clock) after the VO manager died')
        delay = stop_stamp() - last_command_stamp
        rospy.loginfo('base_survives_vo_crash: base stopped %.3f s (simulated clock) after the kill', delay)
        self.assertLess(delay, MAX_DELAY, 'the base stopped %.3f s after the kill, not within the watchdog' % delay)

        # The bridge lives on: odometry keeps coming, over at least 2 s of its own stamps, from the same process.
        after_kill = odom.latest().header.stamp.to_sec()
        self.assertTrue(wait_until(lambda: odom.latest().header.stamp.to_sec() > after_kill + 2.0, 20.0),
                        'odometry stopped after the VO manager died')
        self.assertGreater(odom.count() - odom_count, 50, 'odometry thinned out after the crash')
        self.assertEqual(pid_of(bridge), bridge_pid, 'the bridge was restarted, it did not survive')
        self.assertTrue(all(abs(m.twist.twist.linear.x) < 0.01 for m in truth.after(stop_stamp() + 0.2)),
                        'the base moved again after stopping')


if __name__ == '__main__':
    rospy.init_node('base_survives_vo_crash')
    rostest.rosrun('kinect_vo_bringup', 'base_survives_vo_crash', BaseSurvivesVoCrash)
