#!/usr/bin/env python3
"""Registered depth from the Kinect driver lines up with colour, pair by pair (see driver_registration.test)."""

import os
import sys
import threading
import unittest

import rospy
import rostest
from sensor_msgs.msg import Image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import driver_test_helpers as h  # noqa: E402

PAIRS = 30


class RegistrationTest(unittest.TestCase):
    def test_registered_depth_is_aligned_with_colour(self):
        lock = threading.Lock()
        rgb, depth, lag = {}, {}, []

        def keep(store):
            def callback(msg):
                with lock:
                    store[msg.header.stamp.to_nsec()] = msg
                    lag.append((rospy.Time.now() - msg.header.stamp).to_sec())
            return callback
        subs = [rospy.Subscriber('camera/rgb/image_raw', Image, keep(rgb), queue_size=10),
                rospy.Subscriber('camera/depth_registered/image_raw', Image, keep(depth), queue_size=10)]

        def paired():
            with lock:
                return len(set(rgb) & set(depth)) >= PAIRS
        self.assertTrue(h.wait_for(paired, 25.0), 'fewer than %d pairs with one stamp: %d colour, %d depth' %
                        (PAIRS, len(rgb), len(depth)))
        for s in subs:
            s.unregister()
        with lock:
            stamps = sorted(set(rgb) & set(depth))
            pairs = [(rgb[t], depth[t]) for t in stamps]
            lags = list(lag)

        lefts = set()
        for c, d in pairs:
            self.assertEqual(c.encoding, 'rgb8')
            self.assertEqual(d.encoding, '16UC1')
            self.assertEqual((c.width, c.height, c.step), (640, 480, 640 * 3))
            self.assertEqual((d.width, d.height, d.step), (640, 480, 640 * 2))
            self.assertEqual(c.header.frame_id, d.header.frame_id)
            self.assertLessEqual(abs((c.header.stamp - d.header.stamp).to_sec()), 1.0 / 60.0)
            box_c, box_d = h.box_columns(c), h.box_columns(d)
            self.assertIsNotNone(box_c)
            self.assertIsNotNone(box_d)
            self.assertEqual(box_c, box_d, 'depth box %s, colour box %s at stamp %s' %
                             (box_d, box_c, c.header.stamp))
            # Top and bottom edges too.
            col = box_c[0] + 10
            a_c, a_d = h.image_array(c), h.image_array(d)
            rows_c = [y for y in range(480) if a_c[y, col, 0] == h.BOX_COLOUR]
            rows_d = [y for y in range(480) if a_d[y, col] == h.BOX_MM]
            self.assertEqual((rows_c[0], rows_c[-1] + 1), h.BOX_ROWS)
            self.assertEqual(rows_c, rows_d)
            lefts.add(box_c[0])
        self.assertGreater(len(lefts), PAIRS // 2, 'the frames do not move on: %s' % sorted(lefts))
        # Host time: stamps are recent when they arrive (not a device counter).
        self.assertLess(max(abs(x) for x in lags), 0.5, 'stamps far from host time: %s' % lags[:5])


if __name__ == '__main__':
    rospy.init_node('driver_registration_check')
    rostest.rosrun('kinect_vo', 'driver_registration_check', RegistrationTest)
