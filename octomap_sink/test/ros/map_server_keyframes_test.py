#!/usr/bin/env python3
"""octomap_sink/MapServer following the back-end's keyframe graph: synthetic frames go in, a keyframe graph names
three of them (one before its cloud came), malformed graphs are ignored with a throttled warning, then new revisions
move the keyframes and the published and saved maps move with them. The steps build on each other, so they run in
the order of their names. Waits are on the map server's own acknowledgements and diagnostics, not on time."""
import os
import shutil
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose
from kinect_vo_msgs.msg import KeyframeGraph, Octomap
from kinect_vo_msgs.srv import GetOctomap, SaveFile
from rosgraph_msgs.msg import Log
from std_msgs.msg import Header

import synthetic_scene as scene

RESOLUTION = 0.1
# Frames 0..6 move sideways 5 cm a frame; 0, 3 and 6 are keyframes, each seeing a wall of its own (nearer each
# time, so no later ray clears an earlier wall); the frames between see their keyframe's wall.
KEYFRAMES = {0: 3.05, 3: 2.55, 6: 2.05}   # frame -> wall_x [m]
FRAMES = 7


def wall_of(frame):
    return KEYFRAMES[max(k for k in KEYFRAMES if k <= frame)]


def translated(pose, t):
    """`pose` (geometry_msgs/Pose) moved by the translation t [m] of the map frame (the correction here is a pure
    translation, so orientations stay)."""
    moved = Pose()
    moved.position.x, moved.position.y, moved.position.z = (pose.position.x + t[0], pose.position.y + t[1],
                                                            pose.position.z + t[2])
    moved.orientation = pose.orientation
    return moved


class MapServerKeyframesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('map_server_keyframes_test')
        cls.latest = {}
        cls.taken = set()
        cls.warnings = []
        rospy.Subscriber('octomap_binary', Octomap, cls._keep, 'binary')
        rospy.Subscriber('/diagnostics', DiagnosticArray, cls._keep_diagnostics)
        rospy.Subscriber('map_server/frame_taken', Header, lambda h: cls.taken.add(h.stamp))
        rospy.Subscriber('/rosout', Log, cls._keep_warning)
        cls.cloud_pub = rospy.Publisher('vo/cloud', scene.PointCloud2, queue_size=10)
        cls.pose_pub = rospy.Publisher('vo/camera_pose', scene.PoseStamped, queue_size=10)
        cls.graph_pub = rospy.Publisher('vo/keyframe_graph', KeyframeGraph, queue_size=20)
        for name in ('map_server/get_map', 'map_server/save_map'):
            rospy.wait_for_service(name, timeout=30.0)
        cls.get_map = rospy.ServiceProxy('map_server/get_map', GetOctomap)
        cls.save_map = rospy.ServiceProxy('map_server/save_map', SaveFile)
        cls.tmp = rospy.get_param('map_server/output_directory')
        cls.stamps = []
        cls.raw_poses = []
        deadline = time.time() + 10.0
        while any(p.get_num_connections() == 0 for p in (cls.cloud_pub, cls.pose_pub, cls.graph_pub)) \
                and time.time() < deadline:
            time.sleep(0.05)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    @classmethod
    def _keep(cls, msg, key):
        cls.latest[key] = msg

    @classmethod
    def _keep_diagnostics(cls, msg):
        for status in msg.status:
            if status.name.endswith(': map'):
                cls.latest['diagnostics'] = {kv.key: kv.value for kv in status.values}

    @classmethod
    def _keep_warning(cls, msg):
        if msg.level == Log.WARN and 'keyframe graph of revision' in msg.msg and 'ignored' in msg.msg:
            cls.warnings.append(msg.msg)

    def wait_for(self, predicate, timeout=20.0, what='condition'):
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            value = predicate()
            if value:
                return value
            time.sleep(0.05)
        self.fail('timed out waiting for ' + what)

    def diagnostic(self, key):
        return self.latest.get('diagnostics', {}).get(key)

    def wait_for_diagnostic(self, key, value, what=None):
        self.wait_for(lambda: self.diagnostic(key) == str(value), what=what or '%s = %s' % (key, value))

    def publish_frame(self, stamp, position, wall_x):
        self.pose_pub.publish(scene.make_pose(stamp, position))
        self.cloud_pub.publish(scene.make_cloud(stamp, position, wall_x=wall_x))
        self.wait_for(lambda: stamp in self.taken, what='frame_taken of %.3f s' % stamp.to_sec())

    def graph(self, revision, frames, offset=(0.0, 0.0, 0.0)):
        """A keyframe graph naming `frames` (ids = frame numbers), their poses moved by `offset` [m]."""
        msg = KeyframeGraph()
        msg.header.stamp = self.stamps[max(frames)]
        msg.header.frame_id = 'map'
        msg.fixed_frame = 'odom'
        msg.revision = revision
        msg.ids = list(frames)
        msg.stamps = [self.stamps[i].to_sec() for i in frames]
        msg.poses = [translated(self.raw_poses[i], offset) for i in frames]
        msg.correction.position.x, msg.correction.position.y, msg.correction.position.z = offset
        msg.correction.orientation.w = 1.0
        return msg

    def occupied(self):
        response = self.get_map(0)
        self.assertTrue(response.success, response.message)
        data = scene.to_bytes(response.map.data)
        return scene.occupied_boxes(data, response.map.resolution), data, response.map

    def walls(self, boxes, wall_x, min_z):
        """Occupied voxels of the wall at wall_x (above min_z, so not the floor in front of it)."""
        return [c for c, size in boxes if abs(c[0] - wall_x) < 0.1 and c[2] > min_z]

    # ---- steps ---------------------------------------------------------------------------------------------------

    def test_01_frames_go_in_and_a_graph_names_keyframes(self):
        base = rospy.Time.now()
        for i in range(FRAMES):
            self.stamps.append(base + rospy.Duration(0.1 * i))
            self.raw_poses.append(scene.make_pose(self.stamps[i], scene.camera_position(i)).pose)
        for i in range(FRAMES - 1):
            self.publish_frame(self.stamps[i], scene.camera_position(i), wall_of(i))
        # Keyframe 6 is named before its frame comes; 0 and 3 are found among the recent frames.
        self.graph_pub.publish(self.graph(0, [0, 3, 6]))
        self.wait_for_diagnostic('keyframe graphs received', 1)
        self.wait_for_diagnostic('keyframes waiting for their cloud', 1)
        self.publish_frame(self.stamps[6], scene.camera_position(6), KEYFRAMES[6])
        self.wait_for_diagnostic('keyframe clouds kept', 3)
        self.wait_for_diagnostic('keyframes waiting for their cloud', 0)
        self.assertGreater(float(self.diagnostic('keyframe clouds [MiB]')), 0.0)
        self.assertEqual(self.diagnostic('rebuilds done'), '0', 'revision 0 of the first graph moves nothing')
        self.assertEqual(self.diagnostic('rebuild thread'), 'nice 19')
        # With a keyframe graph the map is in its corrected frame.
        self.wait_for(lambda: self.latest.get('binary') is not None and self.latest['binary'].header.frame_id == 'map'
                      and self.latest['binary'].header.stamp == self.stamps[6], what='octomap_binary in map')
        boxes, _, _ = self.occupied()
        for wall_x in KEYFRAMES.values():
            ys = [c[1] for c in self.walls(boxes, wall_x, 0.15)]
            self.assertTrue(ys, 'wall at x = %.2f' % wall_x)
            self.assertLess(min(ys), -0.5)

    def test_02_malformed_graphs_are_ignored_with_a_throttled_warning(self):
        _, data_before, _ = self.occupied()
        good = self.graph(1, [0, 3, 6], (0.0, 1.5, 0.0))
        lengths = self.graph(1, [0, 3, 6], (0.0, 1.5, 0.0))
        lengths.stamps.pop()
        nan_pose = self.graph(1, [0, 3, 6], (0.0, 1.5, 0.0))
        nan_pose.poses[1].position.y = float('nan')
        descending = self.graph(1, [0, 3, 6], (0.0, 1.5, 0.0))
        descending.ids = [0, 6, 3]
        wrong_frame = self.graph(1, [0, 3, 6], (0.0, 1.5, 0.0))
        wrong_frame.fixed_frame = 'base_footprint'
        self.assertTrue(good.poses)
        # Ten of one kind within a fraction of a second: one warning (the throttle repeats the same problem only
        # every 5 s). A little apart, so the map server's subscriber queue of 2 drops none of them.
        for _ in range(10):
            self.graph_pub.publish(lengths)
            time.sleep(0.03)
        self.wait_for_diagnostic('keyframe graphs refused (bad input)', 10)
        # Each other kind once, more than a second apart: each gets its warning.
        refused = 10
        for bad in (nan_pose, descending, wrong_frame):
            time.sleep(1.2)
            self.graph_pub.publish(bad)
            refused += 1
            self.wait_for_diagnostic('keyframe graphs refused (bad input)', refused)
        time.sleep(0.5)  # for the last rosout line
        length_warnings = [w for w in self.warnings if 'lengths disagree' in w]
        self.assertGreaterEqual(len(length_warnings), 1)
        self.assertLessEqual(len(length_warnings), 2, length_warnings)
        for text in ('non-finite', 'ascending', "fixed_frame 'base_footprint'"):
            self.assertEqual(len([w for w in self.warnings if text in w]), 1, (text, self.warnings))
        # Nothing changed: the same map, no new revision, the same keyframes.
        self.assertEqual(self.diagnostic('keyframe graph revision'), '0')
        self.assertEqual(self.diagnostic('keyframe clouds kept'), '3')
        self.assertEqual(self.diagnostic('rebuilds done'), '0')
        _, data_after, _ = self.occupied()
        self.assertEqual(data_after, data_before)

    def test_03_new_revision_moves_the_map(self):
        self.graph_pub.publish(self.graph(1, [0, 3, 6], (0.0, 1.5, 0.0)))
        self.wait_for_diagnostic('map rebuilt at revision', 1, what='the map rebuilt at revision 1')
        self.assertEqual(self.diagnostic('last rebuild keyframes'), '3')
        self.assertGreater(float(self.diagnostic('last rebuild time [ms]')), 0.0)
        boxes, _, _ = self.occupied()
        for wall_x in KEYFRAMES.values():
            ys = [c[1] for c in self.walls(boxes, wall_x, 0.15)]
            self.assertTrue(ys, 'wall at x = %.2f after the move' % wall_x)
            # The walls spanned y = -1 .. 1 m; moved by 1.5 m they span 0.5 .. 2.5 m, and nothing is left behind.
            self.assertGreater(min(ys), 0.4, 'wall at x = %.2f' % wall_x)
            self.assertGreater(max(ys), 2.2, 'wall at x = %.2f' % wall_x)
        # The floor in front of the far wall is wider than the walls: only wall heights count here.
        self.assertGreater(min(c[1] for c, _ in boxes if c[2] > 0.15), 0.4, 'no wall voxel left at the old poses')

    def test_04_saved_map_is_the_rebuilt_one(self):
        # No frame came since the rebuild: the live map is the rebuilt one, which save_map rebuilds the same way.
        _, data, _ = self.occupied()
        path = os.path.join(self.tmp, 'rebuilt.bt')
        response = self.save_map(path)
        self.assertTrue(response.success, response.message)
        self.assertIn('rebuilt from 3 keyframe clouds', response.message)
        first_line, resolution, stream = scene.read_bt_file(path)
        self.assertEqual(first_line, '# Octomap OcTree binary file')
        self.assertAlmostEqual(resolution, RESOLUTION, places=9)
        self.assertEqual(stream, data)

    def test_05_live_frames_go_in_at_the_correction(self):
        # A frame after the rebuild (raw pose at y = 0, a near wall at x = 1.55) lands 1.5 m along y, as the
        # keyframes did.
        stamp = self.stamps[-1] + rospy.Duration(0.5)
        self.publish_frame(stamp, scene.camera_position(0), 1.55)
        boxes, _, _ = self.occupied()
        ys = [c[1] for c in self.walls(boxes, 1.55, 0.15)]
        self.assertTrue(ys, 'the live frame is in the map')
        self.assertGreater(min(ys), 0.4)

    def test_06_newest_of_several_revisions_wins(self):
        # Two revisions at once: the second may cancel the first's rebuild; the map ends at the second's poses.
        self.graph_pub.publish(self.graph(2, [0, 3, 6], (0.0, 3.0, 0.0)))
        self.graph_pub.publish(self.graph(3, [0, 3, 6], (0.0, -1.0, 0.3)))
        self.wait_for_diagnostic('map rebuilt at revision', 3, what='the map rebuilt at revision 3')
        boxes, _, _ = self.occupied()
        for wall_x in KEYFRAMES.values():
            ys = [c[1] for c in self.walls(boxes, wall_x, 0.45)]
            self.assertTrue(ys, 'wall at x = %.2f at revision 3' % wall_x)
            self.assertLess(max(ys), 0.1)
            self.assertLess(min(ys), -1.8)
        # The floor (z = 0.02 m) moved up with the keyframes: no occupied voxel below z = 0.3 m, some at 0.35 m.
        self.assertGreater(min(c[2] for c, _ in boxes), 0.3)
        self.assertTrue([c for c, _ in boxes if abs(c[2] - 0.35) < 0.01])
        started = int(self.diagnostic('rebuilds done')) + int(self.diagnostic('rebuilds cancelled'))
        self.assertGreaterEqual(int(self.diagnostic('rebuilds done')), 2)
        self.assertLessEqual(started, 3)
        self.assertEqual(self.diagnostic('rebuilds failed'), '0')
        self.assertEqual(self.diagnostic('frames lost to rebuilds (ring full)'), '0')


if __name__ == '__main__':
    rostest.rosrun('octomap_sink', 'map_server_keyframes_test', MapServerKeyframesTest)
