#!/usr/bin/env python3
"""Zero-copy check: the pose estimator must receive the very FeatureFrame object the front-end published.

Both nodelets run with debug/publish_addresses and report the address of each feature frame (front-end: the
object it published; estimator: the object its callback got) on vo/debug/*_address. Inside one nodelet manager
with shared-pointer publishing and ConstPtr subscription the two addresses of a stamp are equal; any
serialisation on the way (by-value publish, another subscriber type, another process) makes a new object, so
they differ. ~expect_shared false runs the same check on a graph with the estimator in another manager, which
must see different addresses: that proves the check can fail.
"""
import os
import sys
import threading
import time
import unittest

import rospy
import rostest
from kinect_vo_msgs.msg import MessageAddress

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from synthetic_camera import SyntheticCamera  # noqa: E402

FRAMES = 40


class ZeroCopy(unittest.TestCase):
    def test_estimator_gets_the_published_object(self):
        expect_shared = rospy.get_param("~expect_shared", True)
        lock = threading.Lock()
        published, received = {}, {}

        def keep(into):
            def callback(msg):
                with lock:
                    into[msg.header.stamp.to_nsec()] = msg.address
            return callback

        rospy.Subscriber("vo/debug/published_address", MessageAddress, keep(published), queue_size=100)
        rospy.Subscriber("vo/debug/received_address", MessageAddress, keep(received), queue_size=100)
        camera = SyntheticCamera()
        self.assertTrue(camera.wait_for_subscribers(), "the front-end never subscribed to the camera topics")
        start = rospy.Time.now()
        for i in range(FRAMES):
            camera.publish(start + rospy.Duration(i / 15.0), shift=(i * 3) % 400)
            time.sleep(1.0 / 15.0)
        time.sleep(1.0)
        with lock:
            common = sorted(set(published) & set(received))
            same = [s for s in common if published[s] == received[s]]
        rospy.loginfo("zero-copy: %d frames published, %d received, %d paired, %d with the same address",
                      len(published), len(received), len(common), len(same))
        self.assertGreaterEqual(len(common), FRAMES // 2, "too few frames made it through the graph")
        if expect_shared:
            self.assertEqual(len(same), len(common), "the estimator got a copy of some feature frames")
        else:
            self.assertEqual(len(same), 0, "a serialised delivery kept the address: the check proves nothing")


if __name__ == "__main__":
    rospy.init_node("zero_copy_check")
    rostest.rosrun("kinect_vo", "zero_copy", ZeroCopy, sys.argv)
