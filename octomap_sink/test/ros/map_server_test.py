#!/usr/bin/env python3
"""Wiring test of octomap_sink/MapServer: synthetic wall + floor clouds with poses of the same stamp go
in; octomap_binary, projected_map, the markers and the three services are checked. The steps build on
each other, so they run in the order of their names."""
import os
import shutil
import tempfile
import time
import unittest

import rospy
import rostest
from dynamic_reconfigure.client import Client as ReconfigureClient
from diagnostic_msgs.msg import DiagnosticArray
from kinect_vo_msgs.msg import Octomap
from kinect_vo_msgs.srv import GetOctomap, SaveFile
from nav_msgs.msg import OccupancyGrid
from std_srvs.srv import Trigger

import synthetic_scene as scene

FRAMES = 4


class MapServerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('map_server_test')
        cls.latest = {}
        cls.marker_messages = []
        rospy.Subscriber('octomap_binary', Octomap, cls._keep, 'binary')
        rospy.Subscriber('projected_map', OccupancyGrid, cls._keep, 'grid')
        # visualization_msgs has no Python package in Debian 12: take the raw message.
        rospy.Subscriber('occupied_cells_vis_array', rospy.AnyMsg, cls.marker_messages.append)
        rospy.Subscriber('/diagnostics', DiagnosticArray, cls._keep_diagnostics)
        cls.cloud_pub = rospy.Publisher('vo/cloud', scene.PointCloud2, queue_size=10)
        cls.pose_pub = rospy.Publisher('vo/camera_pose', scene.PoseStamped, queue_size=10)
        for name in ('map_server/get_map', 'map_server/save_map', 'map_server/reset'):
            rospy.wait_for_service(name, timeout=30.0)
        cls.get_map = rospy.ServiceProxy('map_server/get_map', GetOctomap)
        cls.save_map = rospy.ServiceProxy('map_server/save_map', SaveFile)
        cls.reset = rospy.ServiceProxy('map_server/reset', Trigger)
        # The map server writes only inside its output_directory (created at start).
        cls.tmp = rospy.get_param('map_server/output_directory')
        cls.outside = tempfile.mkdtemp(prefix='map_server_test_outside_')
        cls.stamps = []
        deadline = time.time() + 10.0
        while (cls.cloud_pub.get_num_connections() == 0 or cls.pose_pub.get_num_connections() == 0) \
                and time.time() < deadline:
            time.sleep(0.05)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)
        shutil.rmtree(cls.outside, ignore_errors=True)

    @classmethod
    def _keep(cls, msg, key):
        cls.latest[key] = msg

    @classmethod
    def _keep_diagnostics(cls, msg):
        for status in msg.status:
            if status.name.endswith(': map'):
                cls.latest['diagnostics'] = {kv.key: kv.value for kv in status.values}

    def wait_for(self, predicate, timeout=10.0, what='condition'):
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            value = predicate()
            if value:
                return value
            time.sleep(0.05)
        self.fail('timed out waiting for ' + what)

    def publish_pair(self, stamp, position, cloud=None, pose=None):
        self.pose_pub.publish(pose if pose is not None else scene.make_pose(stamp, position))
        self.cloud_pub.publish(cloud if cloud is not None else scene.make_cloud(stamp, position))

    def map_leaves(self, depth=0):
        response = self.get_map(depth)
        self.assertTrue(response.success, response.message)
        data = scene.to_bytes(response.map.data)
        return scene.count_binary_leaves(data), data, response

    def binary_stamped(self, stamp):
        msg = self.latest.get('binary')
        return msg if msg is not None and msg.header.stamp == stamp else None

    # ---- steps ---------------------------------------------------------------------------------

    def test_01_binary_map_arrives(self):
        base = rospy.Time.now()
        for i in range(FRAMES):
            stamp = base + rospy.Duration(0.1 * i)
            self.stamps.append(stamp)
            self.publish_pair(stamp, scene.camera_position(i))
            time.sleep(0.1)
        msg = self.wait_for(lambda: self.binary_stamped(self.stamps[-1]), what='octomap_binary of the last frame')
        self.assertTrue(msg.binary)
        self.assertEqual(msg.id, 'OcTree')
        self.assertAlmostEqual(msg.resolution, 0.1, places=9)
        self.assertEqual(msg.header.frame_id, 'odom')
        self.assertGreater(len(msg.data), 0)

    def test_02_occupied_count_is_plausible(self):
        (occupied, free), data, _ = self.map_leaves()
        # The visible wall is ~20 x 15 voxels, the visible floor ~200 more.
        self.assertGreater(occupied, 250)
        self.assertLess(occupied, 1200)
        self.assertGreater(free, 0)
        self.assertEqual(data, scene.to_bytes(self.latest['binary'].data))
        # The nodelet's own count (diagnostics, refreshed with the outputs) agrees with the stream.
        self.wait_for(lambda: self.latest.get('diagnostics', {}).get('occupied leaves') == str(occupied),
                      what='diagnostics with %d occupied leaves' % occupied)
        diagnostics = self.latest['diagnostics']
        self.assertEqual(int(diagnostics['frames inserted']), FRAMES)
        self.assertGreater(float(diagnostics['median insertion time [ms]']), 0.0)
        self.assertGreater(float(diagnostics['map memory [MiB]']), 0.0)

    def test_03_cloud_without_pose_changes_nothing(self):
        (before, _), data_before, _ = self.map_leaves()
        stamp = self.stamps[-1] + rospy.Duration(1.0)
        # A nearer wall: inserted, it would add occupied voxels and clear part of the old wall.
        self.cloud_pub.publish(scene.make_cloud(stamp, scene.camera_position(0), wall_x=1.05))
        # A pose with a stamp no cloud has.
        self.pose_pub.publish(scene.make_pose(stamp + rospy.Duration(0.05), scene.camera_position(0)))
        time.sleep(1.5)  # several publish periods
        (after, _), data_after, _ = self.map_leaves()
        self.assertEqual(after, before)
        self.assertEqual(data_after, data_before)
        self.assertEqual(self.latest['binary'].header.stamp, self.stamps[-1])

    def test_04_projected_map_shows_the_wall_not_the_floor(self):
        grid = self.wait_for(lambda: self.latest.get('grid') if self.latest.get('grid') is not None
                             and self.latest['grid'].header.stamp == self.stamps[-1] else None,
                             what='projected_map of the last frame')
        self.assertEqual(grid.header.frame_id, 'odom')
        self.assertAlmostEqual(grid.info.resolution, 0.1, places=6)
        wall = [scene.grid_cell(grid, scene.WALL_X, 0.1 * k + 0.05) for k in range(-5, 5)]
        self.assertEqual(wall.count(100), len(wall), 'wall cells: %s' % wall)
        # The floor was seen between ~1.3 m and the wall: there the grid is free, not occupied.
        floor = [scene.grid_cell(grid, x, y) for x in (1.45, 1.65, 1.85) for y in (-0.25, 0.05, 0.35)]
        self.assertEqual(floor.count(0), len(floor), 'floor cells: %s' % floor)
        occupied_x = [grid.info.origin.position.x + (i % grid.info.width + 0.5) * grid.info.resolution
                      for i, v in enumerate(grid.data) if v == 100]
        self.assertGreater(min(occupied_x), scene.WALL_X - 0.1)

    def test_05_markers_are_published(self):
        self.wait_for(lambda: self.marker_messages, what='occupied_cells_vis_array')
        msg = self.marker_messages[-1]
        self.assertEqual(msg._connection_header['type'], 'visualization_msgs/MarkerArray')
        self.assertGreater(len(msg._buff), 1000)

    def test_06_coarse_map_is_not_larger(self):
        (occupied, _), full, _ = self.map_leaves(0)
        (coarse_occupied, _), coarse, response = self.map_leaves(14)
        self.assertLessEqual(len(coarse), len(full))
        self.assertGreater(coarse_occupied, 0)
        self.assertLess(coarse_occupied, occupied)  # 4 x 4 x 4 voxels per cube at depth 14
        self.assertAlmostEqual(response.map.resolution, 0.1, places=9)
        bad = self.get_map(17)
        self.assertFalse(bad.success)
        self.assertTrue(bad.message)

    def test_07_save_writes_files_that_read_back(self):
        (occupied, free), _, _ = self.map_leaves()
        path = os.path.join(self.tmp, 'map.bt')
        response = self.save_map(path)
        self.assertTrue(response.success, response.message)
        first_line, resolution, stream = scene.read_bt_file(path)
        self.assertEqual(first_line, '# Octomap OcTree binary file')
        self.assertAlmostEqual(resolution, 0.1, places=9)
        self.assertEqual(scene.count_binary_leaves(stream), (occupied, free))
        self.assertEqual([f for f in os.listdir(self.tmp) if f != 'map.bt'], [], 'temporary files left')

        path_ot = os.path.join(self.tmp, 'map.ot')
        response = self.save_map(path_ot)
        self.assertTrue(response.success, response.message)
        with open(path_ot, 'rb') as f:
            self.assertEqual(f.readline().rstrip(b'\n'), b'# Octomap OcTree file')

        response = self.save_map(os.path.join(self.tmp, 'map.png'))
        self.assertFalse(response.success)

        # A relative path is relative to output_directory.
        response = self.save_map('relative.bt')
        self.assertTrue(response.success, response.message)
        self.assertTrue(os.path.isfile(os.path.join(self.tmp, 'relative.bt')))

    def test_07b_save_outside_the_output_directory_is_refused(self):
        victim = os.path.join(self.outside, 'victim.bt')
        with open(victim, 'w') as f:
            f.write('keep')
        os.symlink(self.outside, os.path.join(self.tmp, 'escape'))
        for path in ('../' + os.path.basename(self.outside) + '/x.bt', '../../../../../../../tmp/x.bt',
                     os.path.join(self.outside, 'x.bt'), 'escape/x.bt', 'escape/victim.bt',
                     os.path.join(self.tmp, 'escape', 'victim.bt')):
            response = self.save_map(path)
            self.assertFalse(response.success, path)
            self.assertIn('outside the output directory', response.message)
        with open(victim) as f:
            self.assertEqual(f.read(), 'keep')
        self.assertEqual(sorted(os.listdir(self.outside)), ['victim.bt'])
        os.remove(os.path.join(self.tmp, 'escape'))

    def test_08_unwritable_path_fails_and_keeps_the_map(self):
        (before, _), data_before, _ = self.map_leaves()
        os.mkdir(os.path.join(self.tmp, 'plain_dir.bt'))  # a directory where the file should go
        response = self.save_map('plain_dir.bt')
        self.assertFalse(response.success)
        self.assertTrue(response.message)
        (after, _), data_after, _ = self.map_leaves()
        self.assertEqual(data_after, data_before)

    def test_09_live_settings(self):
        client = ReconfigureClient('map_server', timeout=10.0)
        # A window that holds only the lowest voxel layer: now the floor shows as occupied.
        config = client.update_configuration({'projected_min_z': -1.0, 'projected_max_z': 0.06})
        self.assertAlmostEqual(config['projected_max_z'], 0.06)

        def floor_occupied():
            grid = self.latest.get('grid')
            return grid is not None and scene.grid_cell(grid, 1.65, 0.05) == 100
        self.wait_for(floor_occupied, what='projected_map with the floor in the window')
        # An inverted window is refused and the previous one kept.
        config = client.update_configuration({'projected_min_z': 1.0, 'projected_max_z': 0.5})
        self.assertAlmostEqual(config['projected_min_z'], -1.0)
        self.assertAlmostEqual(config['projected_max_z'], 0.06)
        config = client.update_configuration({'projected_min_z': 0.1, 'projected_max_z': 2.0})
        self.assertAlmostEqual(config['projected_min_z'], 0.1)
        self.wait_for(lambda: not floor_occupied(), what='projected_map without the floor again')
        # New probabilities are taken; the map does not change until the next cloud.
        (before, _), data_before, _ = self.map_leaves()
        config = client.update_configuration({'prob_hit': 0.9, 'prob_miss': 0.3})
        self.assertAlmostEqual(config['prob_hit'], 0.9)
        self.assertAlmostEqual(config['prob_miss'], 0.3)
        (after, _), data_after, _ = self.map_leaves()
        self.assertEqual(data_after, data_before)
        client.close()

    def test_10_reset_empties_the_map(self):
        response = self.reset()
        self.assertTrue(response.success, response.message)
        (occupied, free), _, _ = self.map_leaves()
        self.assertEqual((occupied, free), (0, 0))
        # The latched outputs follow at once.
        self.wait_for(lambda: self.latest['binary'].header.stamp != self.stamps[-1]
                      and scene.count_binary_leaves(scene.to_bytes(self.latest['binary'].data))[0] == 0,
                      what='an empty octomap_binary after the reset')

    def test_11_bad_input_is_skipped_without_harm(self):
        base = rospy.Time.now()
        position = scene.camera_position(0)
        bad_pairs = []
        # A pose in another frame than the fixed frame.
        stamp = base
        bad_pairs.append((stamp, None, scene.make_pose(stamp, position, frame_id='map')))
        # A non-finite pose.
        stamp = base + rospy.Duration(0.1)
        pose = scene.make_pose(stamp, position)
        pose.pose.position.x = float('nan')
        bad_pairs.append((stamp, None, pose))
        # A cloud without a z field.
        stamp = base + rospy.Duration(0.2)
        cloud = scene.make_cloud(stamp, position)
        cloud.fields = cloud.fields[:2]
        bad_pairs.append((stamp, cloud, None))
        # Field offsets that wrap 32-bit arithmetic (x at 2^32 - 4: y = 0 and z = 4 look consecutive).
        stamp = base + rospy.Duration(0.21)
        cloud = scene.make_cloud(stamp, position)
        cloud.fields[0].offset, cloud.fields[1].offset, cloud.fields[2].offset = 0xfffffffc, 0, 4
        bad_pairs.append((stamp, cloud, None))
        # A quaternion far from unit length.
        stamp = base + rospy.Duration(0.22)
        pose = scene.make_pose(stamp, position)
        pose.pose.orientation.x *= 3.0
        pose.pose.orientation.y *= 3.0
        pose.pose.orientation.z *= 3.0
        pose.pose.orientation.w *= 3.0
        bad_pairs.append((stamp, None, pose))
        # A sensor far outside the map (1e30 m).
        stamp = base + rospy.Duration(0.23)
        pose = scene.make_pose(stamp, position)
        pose.pose.position.x = 1e30
        bad_pairs.append((stamp, None, pose))
        for stamp, cloud, pose in bad_pairs:
            self.publish_pair(stamp, position, cloud=cloud, pose=pose)
            time.sleep(0.1)
        time.sleep(1.0)
        (occupied, free), _, _ = self.map_leaves()
        self.assertEqual((occupied, free), (0, 0))
        # The nodelet still maps good frames.
        stamp = base + rospy.Duration(0.3)
        self.publish_pair(stamp, position)
        self.wait_for(lambda: self.binary_stamped(stamp), what='octomap_binary of the good frame')
        (occupied, _), _, _ = self.map_leaves()
        self.assertGreater(occupied, 100)
        diagnostics = self.wait_for(lambda: self.latest.get('diagnostics') if int(
            self.latest.get('diagnostics', {}).get('frames skipped (bad input)', 0)) >= len(bad_pairs) else None,
            what='diagnostics counting the skipped frames')
        self.assertEqual(int(diagnostics['frames skipped (bad input)']), len(bad_pairs))


if __name__ == '__main__':
    rostest.rosrun('octomap_sink', 'map_server_test', MapServerTest)
