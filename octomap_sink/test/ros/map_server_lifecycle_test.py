#!/usr/bin/env python3
"""Lifecycle test of octomap_sink/MapServer: the test loads and unloads the nodelet into a running
manager itself, so it can check save_on_shutdown (the map is written when the nodelet is destroyed,
and unloading returns: the worker thread is joined), map_file (the next instance starts with that
map) and an unreadable map_file (an empty map, the nodelet keeps working)."""
import os
import shutil
import signal
import subprocess
import tempfile
import time
import unittest

import rospy
import rostest
from kinect_vo_msgs.srv import GetOctomap

import synthetic_scene as scene

MANAGER = 'manager'


class MapServerLifecycleTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('map_server_lifecycle_test')
        cls.tmp = tempfile.mkdtemp(prefix='map_server_lifecycle_')
        cls.cloud_pub = rospy.Publisher('vo/cloud', scene.PointCloud2, queue_size=10)
        cls.pose_pub = rospy.Publisher('vo/camera_pose', scene.PoseStamped, queue_size=10)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def load(self, name, **params):
        """Loads a MapServer called `name` with these private parameters; returns the loader process,
        which unloads it when interrupted."""
        params.setdefault('output_directory', self.tmp)  # save_on_shutdown writes only inside it
        for key, value in params.items():
            rospy.set_param('/%s/%s' % (name, key), value)
        loader = subprocess.Popen(['rosrun', 'nodelet', 'nodelet', 'load', 'octomap_sink/MapServer', MANAGER,
                                   '__name:=' + name])
        rospy.wait_for_service('map_server/get_map', timeout=30.0)
        return loader

    def unload(self, loader):
        loader.send_signal(signal.SIGINT)
        try:
            loader.wait(timeout=20.0)
        except subprocess.TimeoutExpired:
            loader.kill()
            self.fail('unloading the nodelet did not return')
        # The service goes away with the nodelet.
        deadline = time.time() + 10.0
        while time.time() < deadline:
            try:
                rospy.wait_for_service('map_server/get_map', timeout=0.2)
            except rospy.ROSException:
                return
            time.sleep(0.1)
        self.fail('map_server/get_map still offered after unloading')

    def occupied(self):
        """Occupied leaves of the current map, or None while map_file is still loading."""
        response = rospy.ServiceProxy('map_server/get_map', GetOctomap)(0)
        if not response.success and 'loaded' in response.message:
            return None
        self.assertTrue(response.success, response.message)
        return scene.count_binary_leaves(scene.to_bytes(response.map.data))[0]

    def feed(self, frames=3):
        deadline = time.time() + 10.0
        while (self.cloud_pub.get_num_connections() == 0 or self.pose_pub.get_num_connections() == 0) \
                and time.time() < deadline:
            time.sleep(0.05)
        base = rospy.Time.now()
        for i in range(frames):
            stamp = base + rospy.Duration(0.1 * i)
            self.pose_pub.publish(scene.make_pose(stamp, scene.camera_position(i)))
            self.cloud_pub.publish(scene.make_cloud(stamp, scene.camera_position(i)))
            time.sleep(0.1)

    def test_save_on_shutdown_then_map_file(self):
        saved = os.path.join(self.tmp, 'shutdown.bt')
        first = self.load('map_server_first', save_on_shutdown=saved, publish_period=0.2)
        self.feed()
        deadline = time.time() + 10.0
        occupied = 0
        while time.time() < deadline and (occupied or 0) < 250:
            occupied = self.occupied()
            time.sleep(0.2)
        self.assertGreater(occupied, 250)
        time.sleep(0.5)  # let the last frame in
        occupied = self.occupied()
        self.assertFalse(os.path.exists(saved))
        self.unload(first)
        self.assertTrue(os.path.exists(saved), 'save_on_shutdown wrote nothing')
        first_line, _, stream = scene.read_bt_file(saved)
        self.assertEqual(first_line, '# Octomap OcTree binary file')
        self.assertEqual(scene.count_binary_leaves(stream)[0], occupied)

        second = self.load('map_server_second', map_file=saved)
        try:
            deadline = time.time() + 10.0
            loaded = None
            while time.time() < deadline and loaded != occupied:
                loaded = self.occupied()  # None while the map is still loading
                time.sleep(0.1)
            self.assertEqual(loaded, occupied)
        finally:
            self.unload(second)

    def test_unreadable_map_file_starts_empty(self):
        missing = os.path.join(self.tmp, 'missing.bt')
        third = self.load('map_server_third', map_file=missing, publish_period=0.2)
        try:
            deadline = time.time() + 10.0
            while time.time() < deadline and self.occupied() is None:
                time.sleep(0.1)
            self.assertEqual(self.occupied(), 0)
            self.feed()
            deadline = time.time() + 10.0
            while time.time() < deadline and not self.occupied():
                time.sleep(0.2)
            self.assertGreater(self.occupied(), 0)
        finally:
            self.unload(third)


if __name__ == '__main__':
    rostest.rosrun('octomap_sink', 'map_server_lifecycle_test', MapServerLifecycleTest)
