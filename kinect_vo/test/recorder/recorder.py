#!/usr/bin/python3
"""The dataset recorder end to end: synthetic RGB (rgb8), depth (16UC1 mm) and camera info at 30 Hz
plus base odometry at 50 Hz go in; a dataset of max_frames frames comes out whose files, index
lines, intrinsics and per-frame odometry match what was published, and which kinect_vo_tools.tum
reads back (the Python reader of the same format)."""
import math
import os
import shutil
import time
import unittest

import cv2
import numpy as np
import rospy
import rostest
from kinect_vo_tools import tum
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image

W, H = 64, 48


def wait_until(predicate, timeout, step=0.01):
    """Polls predicate until it is true or timeout [s, wall clock] passes; returns its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not rospy.is_shutdown():
        value = predicate()
        if value:
            return value
        time.sleep(step)
    return predicate()


def odom_at(stamp):
    """The published base trajectory: 0.2 m/s along x, turning at 0.1 rad/s."""
    t = stamp.to_sec() - START
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = 'odom'
    msg.child_frame_id = 'base_footprint'
    msg.pose.pose.position.x = 0.2 * t
    yaw = 0.1 * t
    msg.pose.pose.orientation.z = math.sin(yaw / 2.0)
    msg.pose.pose.orientation.w = math.cos(yaw / 2.0)
    return msg


START = 0.0


class RecorderTest(unittest.TestCase):
    def test_records_a_dataset(self):
        global START
        out = rospy.get_param('~output_dir')
        frames = rospy.get_param('~frames')
        rgb_pub = rospy.Publisher('camera/rgb/image_raw', Image, queue_size=5)
        depth_pub = rospy.Publisher('camera/depth_registered/image_raw', Image, queue_size=5)
        info_pub = rospy.Publisher('camera/rgb/camera_info', CameraInfo, queue_size=1, latch=True)
        odom_pub = rospy.Publisher('odom', Odometry, queue_size=50)
        self.assertTrue(wait_until(lambda: rgb_pub.get_num_connections() and depth_pub.get_num_connections() and
                                   odom_pub.get_num_connections() and info_pub.get_num_connections(), 15.0))
        info = CameraInfo(width=W, height=H, distortion_model='plumb_bob', D=[0.1, 0.0, 0.0, 0.0, 0.0],
                          K=[50.0, 0, 31.5, 0, 51.0, 23.5, 0, 0, 1])
        info_pub.publish(info)
        time.sleep(0.5)
        START = rospy.Time.now().to_sec()
        rgb = np.zeros((H, W, 3), np.uint8)
        rgb[:, :, 0] = 200  # red
        depth = np.full((H, W), 1234, np.uint16)
        published = []
        next_odom = next_frame = time.monotonic()
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            now = time.monotonic()
            if now >= next_odom:
                odom_pub.publish(odom_at(rospy.Time.now()))
                next_odom += 0.02
            if now >= next_frame:
                stamp = rospy.Time.now()
                for pub, data, enc, step in ((rgb_pub, rgb, 'rgb8', W * 3), (depth_pub, depth, '16UC1', W * 2)):
                    img = Image(height=H, width=W, encoding=enc, step=step, data=data.tobytes())
                    img.header.stamp = stamp
                    img.header.frame_id = 'camera_rgb_optical_frame'
                    pub.publish(img)
                published.append(stamp.to_sec())
                next_frame += 1.0 / 30.0
            if len(published) > 3 * frames and self.count_frames(out) >= frames:
                break
            time.sleep(0.002)

        self.assertTrue(wait_until(lambda: self.count_frames(out) >= frames, 5.0), 'dataset.yaml never reached frames')
        lines = lambda name: [l.split() for l in open(os.path.join(out, name)) if l.strip() and not l.startswith('#')]
        # Read by the Python module with the C++ reader's rules: no line may be skipped.
        assoc = tum.read_associations(out, strict=True)
        with open(os.path.join(out, 'odometry.txt')) as f:
            odom, skipped, problem = tum.parse_base_odometry(f)
        self.assertEqual(skipped, 0, problem)
        self.assertEqual(len(assoc), frames)
        self.assertEqual(len(odom), frames)
        self.assertEqual(len(lines('rgb.txt')), frames)
        self.assertEqual(len(lines('depth.txt')), frames)
        for a, o in zip(assoc, odom):
            self.assertEqual(a.rgb_stamp, o.stamp)
            self.assertTrue(os.path.exists(os.path.join(out, a.rgb)))
            self.assertTrue(os.path.exists(os.path.join(out, a.depth)))
            self.assertLess(abs(a.rgb_stamp - a.depth_stamp), 0.02)
            # the pose interpolated at the frame time matches the published trajectory
            t = a.rgb_stamp - START
            self.assertAlmostEqual(o.x, 0.2 * t, delta=0.002)
            self.assertAlmostEqual(o.theta, 0.1 * t, delta=0.002)
        info = tum.read_dataset_info(out)
        self.assertEqual((info['name'], info['frames'], info['width'], info['height']), ('recorder_test', frames, W, H))
        self.assertEqual((info['fx'], info['fy'], info['cx'], info['cy']), (50.0, 51.0, 31.5, 23.5))
        self.assertEqual(info['distortion'], [0.1, 0.0, 0.0, 0.0, 0.0])
        self.assertEqual((info['depth_scale'], info['depth_invalid'], info['depth_registered_to_rgb']),
                         (1000.0, [0], True))
        # The C++ writer and the Python one write the same text for the same dataset.
        with open(os.path.join(out, 'dataset.yaml')) as f:
            self.assertEqual(f.read(), tum.format_dataset_yaml(info))
        png = cv2.imread(os.path.join(out, assoc[0].rgb), cv2.IMREAD_UNCHANGED)
        self.assertEqual(tuple(png[0, 0]), (0, 0, 200))  # OpenCV reads BGR: red stays red
        d = cv2.imread(os.path.join(out, assoc[0].depth), cv2.IMREAD_UNCHANGED)
        self.assertEqual(d.dtype, np.uint16)
        self.assertEqual(int(d[5, 5]), 1234)
        shutil.rmtree(out, ignore_errors=True)

    @staticmethod
    def count_frames(out):
        try:
            return tum.read_dataset_info(out)['frames'] or 0
        except tum.DatasetError:  # not there yet, or still without the camera
            return 0


if __name__ == '__main__':
    rospy.init_node('recorder_test')
    rostest.rosrun('kinect_vo', 'recorder', RecorderTest)
