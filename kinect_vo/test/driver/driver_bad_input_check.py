#!/usr/bin/env python3
"""Corrupt device frames never reach the topics (see driver_bad_input.test)."""

import os
import sys
import threading
import time
import unittest

import rospy
import rostest
from sensor_msgs.msg import Image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import driver_test_helpers as h  # noqa: E402


class BadInputTest(unittest.TestCase):
    def test_corrupt_frames_are_dropped_and_counted(self):
        lock = threading.Lock()
        sizes = {'rgb': set(), 'depth': set()}
        counts = {'rgb': 0, 'depth': 0}

        def keep(key):
            def callback(msg):
                with lock:
                    sizes[key].add((msg.width, msg.height, len(msg.data)))
                    counts[key] += 1
            return callback
        diag = h.DriverDiagnostics()
        subs = [rospy.Subscriber('camera/rgb/image_raw', Image, keep('rgb'), queue_size=10),
                rospy.Subscriber('camera/depth_registered/image_raw', Image, keep('depth'), queue_size=10)]
        self.assertTrue(h.wait_for(lambda: counts['depth'] >= 10, 15.0), 'no images')
        start, n0 = time.time(), counts['depth']
        time.sleep(3.0)
        rate = (counts['depth'] - n0) / (time.time() - start)
        corrupt = h.wait_for(lambda: diag.get() and int(diag.get()[2].get('corrupt frames', 0)) > 0 and diag.get(),
                             5.0)
        for s in subs:
            s.unregister()
        self.assertEqual(sizes['rgb'], {(640, 480, 640 * 480 * 3)})
        self.assertEqual(sizes['depth'], {(640, 480, 640 * 480 * 2)})
        self.assertTrue(corrupt, 'diagnostics count no corrupt frames: %s' % (diag.get(),))
        # One frame in five of each stream is corrupt; each costs its partner too: ~30 * 3/5 = 18 pairs/s at best.
        self.assertGreater(rate, 10.0, 'only %.1f pairs/s around corrupt frames' % rate)
        rospy.loginfo('%.1f pairs/s with every 5th frame corrupt; diagnostics %s', rate, corrupt)


if __name__ == '__main__':
    rospy.init_node('driver_bad_input_check')
    rostest.rosrun('kinect_vo', 'driver_bad_input_check', BadInputTest)
