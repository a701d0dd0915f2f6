#!/usr/bin/env python3
"""The Kinect driver without a device, through an unplug and a replug (see driver_reconnect.test)."""

import os
import sys
import time
import unittest

import rospkg
import rospy
import rostest
from sensor_msgs.msg import Image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import driver_test_helpers as h  # noqa: E402

ERROR = 2


class ReconnectTest(unittest.TestCase):
    def test_no_device_then_unplug_and_replug(self):
        # The stand-in resolves a relative flag path against the manager's working directory, ROS_HOME.
        flag = os.path.join(rospkg.get_ros_home(), rospy.get_param('~unplug_file'))
        diag = h.DriverDiagnostics()
        depth = h.Counter('camera/depth_registered/image_raw', Image)
        try:
            # 1. No device yet: a clear error in the diagnostics, no images, the driver keeps trying.
            no_device = h.wait_for(lambda: diag.get() and diag.get()[0] == ERROR and 'no device' in diag.get()[1],
                                   3.0)
            self.assertTrue(no_device, 'diagnostics did not report the missing device: %s' % (diag.get(),))
            # 2. The device appears (3 s after the driver loaded): images within 5 s of that.
            self.assertTrue(h.wait_for(lambda: depth.get()[0] >= 10, 8.0), 'no images once the device appeared')

            # 3. Unplug in mid-stream: images stop, the diagnostics say so.
            with open(flag, 'w') as f:
                f.write('unplugged\n')
            self.assertTrue(h.wait_for(lambda: time.time() - depth.get()[2] > 1.0, 3.0),
                            'images still coming after the unplug')
            self.assertTrue(h.wait_for(lambda: diag.get()[0] == ERROR, 3.0),
                            'diagnostics not in error while unplugged: %s' % (diag.get(),))
            count_unplugged = depth.get()[0]
            time.sleep(1.0)
            self.assertEqual(depth.get()[0], count_unplugged, 'images while unplugged')

            # 4. Replug: images again within 5 s.
            os.remove(flag)
            replugged = time.time()
            self.assertTrue(h.wait_for(lambda: depth.get()[0] >= count_unplugged + 10, 6.0),
                            'no images within 5 s of the replug')
            rospy.loginfo('images again %.2f s after the replug', depth.get()[2] - replugged)
            self.assertLess(depth.get()[2] - replugged, 5.0)
            status = h.wait_for(lambda: diag.get() if diag.get()[1].startswith('streaming') else None, 3.0)
            self.assertTrue(status, 'diagnostics not streaming after the replug: %s' % (diag.get(),))
            self.assertGreaterEqual(int(status[2]['reconnects']), 1)
        finally:
            if os.path.exists(flag):
                os.remove(flag)


if __name__ == '__main__':
    rospy.init_node('driver_reconnect_check')
    rostest.rosrun('kinect_vo', 'driver_reconnect_check', ReconnectTest)
