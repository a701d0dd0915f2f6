#!/usr/bin/env python3
"""camera_info of the Kinect driver on the stand-in: consistent with the images it goes with (size, stamp, frame
id), intrinsics non-zero and those of the stream's field of view (the stand-in's 525 px), registered depth sharing
the colour camera's frame and intrinsics; and the driver streams only while someone subscribes."""

import os
import sys
import threading
import unittest

import rospy
import rostest
from sensor_msgs.msg import CameraInfo, Image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import driver_test_helpers as h  # noqa: E402


class CameraInfoTest(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.msgs = {}

    def keep(self, key):
        def callback(msg):
            with self.lock:
                self.msgs.setdefault(key, []).append(msg)
        return callback

    def test_camera_info_matches_images(self):
        subs = [rospy.Subscriber('camera/rgb/image_raw', Image, self.keep('rgb'), queue_size=5),
                rospy.Subscriber('camera/rgb/camera_info', CameraInfo, self.keep('rgb_info'), queue_size=5),
                rospy.Subscriber('camera/depth_registered/image_raw', Image, self.keep('depth'), queue_size=5),
                rospy.Subscriber('camera/depth_registered/camera_info', CameraInfo, self.keep('depth_info'),
                                 queue_size=5)]

        def enough():
            with self.lock:
                return all(len(self.msgs.get(k, [])) >= 10 for k in ('rgb', 'rgb_info', 'depth', 'depth_info'))
        self.assertTrue(h.wait_for(enough, 20.0), 'not 10 messages on each topic: %s' %
                        {k: len(v) for k, v in self.msgs.items()})
        for s in subs:
            s.unregister()
        with self.lock:
            msgs = {k: list(v) for k, v in self.msgs.items()}

        for key in ('rgb_info', 'depth_info'):
            for info in msgs[key]:
                self.assertEqual((info.width, info.height), (640, 480))
                self.assertEqual(info.header.frame_id, 'camera_rgb_optical_frame')
                fx, fy, cx, cy = info.K[0], info.K[4], info.K[2], info.K[5]
                self.assertTrue(all(v > 0 for v in (fx, fy, cx, cy)), info.K)
                self.assertAlmostEqual(fx, h.FX_SYNTHETIC, delta=0.5)
                self.assertAlmostEqual(fy, h.FX_SYNTHETIC, delta=0.5)
                self.assertAlmostEqual(cx, 319.5, delta=0.01)
                self.assertAlmostEqual(cy, 239.5, delta=0.01)
                self.assertEqual(info.K[8], 1.0)
                self.assertEqual(info.P[0], fx)
                self.assertEqual(len(info.D), 5)
        for key in ('rgb', 'depth'):
            for img in msgs[key]:
                self.assertEqual((img.width, img.height), (640, 480))
                self.assertEqual(img.header.frame_id, 'camera_rgb_optical_frame')
        self.assertEqual({m.encoding for m in msgs['rgb']}, {'rgb8'})
        self.assertEqual({m.encoding for m in msgs['depth']}, {'16UC1'})
        # Every image has its camera_info with the very same stamp.
        for img_key, info_key in (('rgb', 'rgb_info'), ('depth', 'depth_info')):
            info_stamps = {m.header.stamp for m in msgs[info_key]}
            matched = sum(1 for m in msgs[img_key] if m.header.stamp in info_stamps)
            self.assertGreaterEqual(matched, len(msgs[img_key]) - 2, img_key)
        self.assertEqual(msgs['rgb_info'][0].K, msgs['depth_info'][0].K)

    def test_streams_only_while_subscribed(self):
        diag = h.DriverDiagnostics()
        # Other tests of this launch may still be subscribed at first; wait for the idle state.
        idle = h.wait_for(lambda: diag.get() and 'idle' in diag.get()[1], 15.0)
        self.assertTrue(idle, 'driver not idle without subscribers: %s' % (diag.get(),))
        counter = h.Counter('camera/depth_registered/image_raw', Image)
        self.assertTrue(h.wait_for(lambda: counter.get()[0] >= 5, 10.0), 'no depth images once subscribed')
        self.assertTrue(h.wait_for(lambda: diag.get() and diag.get()[1].startswith('streaming'), 5.0),
                        'diagnostics do not say streaming: %s' % (diag.get(),))
        counter.unregister()
        self.assertTrue(h.wait_for(lambda: diag.get() and 'idle' in diag.get()[1], 10.0),
                        'still streaming after the last subscriber left: %s' % (diag.get(),))


if __name__ == '__main__':
    rospy.init_node('driver_camera_info_check')
    rostest.rosrun('kinect_vo', 'driver_camera_info_check', CameraInfoTest)
