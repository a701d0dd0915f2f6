#!/usr/bin/env python3
"""The back-end's outputs on the sample agree with each other.

Requires, once the player is done and the back-end's thread has caught up:
  - vo/status: keyframe_id never below -1; the frames marked keyframe carry ascending ids; loops_accepted +
    loops_rejected <= loops_found on every frame; backend_keyframes and
    graph_revision never decrease within a segment; some keyframes were made;
  - vo/keyframe_graph: in map, fixed frame odom, ids ascending and unique, one stamp and one finite pose with a unit
    quaternion per id, loops between ids it holds; revisions never decrease within a segment;
  - vo/loop_markers: in map, one "keyframes" point per keyframe of a published graph, finite points, an even number
    of "loops" points; vo/path in map; a "back-end" diagnostics status counting loops found, accepted and rejected;
  - vo/save_trajectory writes trajectory.txt, trajectory_vo.txt (the same stamps), pose_graph.g2o (one VERTEX_SE3:QUAT
    per keyframe of the last graph, at least as many EDGE_SE3:QUAT as accepted loops, and some) and
    pose_graph_landmarks.txt (one line per keyframe).
Parameters: ~timeout (double [s, wall], 200).
"""
import math
import os
import sys
import threading
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from kinect_vo_msgs.msg import KeyframeGraph
from kinect_vo_msgs.srv import SaveFile
from nav_msgs.msg import Path
from std_msgs.msg import Bool
from visualization_msgs.msg import Marker, MarkerArray

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from graph_helpers import MessageLog, StatusLog, read_tum_matrices  # noqa: E402


def non_decreasing_per_segment(values):
    """values: [(segment, value)]; the first place where a value drops inside one segment, or None."""
    last = {}
    for i, (segment, value) in enumerate(values):
        if segment in last and value < last[segment]:
            return i
        last[segment] = value
    return None


def data_lines(path):
    with open(path) as f:
        return [line.split() for line in f if line.strip() and not line.startswith("#")]


class BackendOutputs(unittest.TestCase):
    def test_outputs_agree(self):
        timeout = float(rospy.get_param("~timeout", 200.0))
        statuses = StatusLog()
        graphs = MessageLog("vo/keyframe_graph", KeyframeGraph)
        markers = MessageLog("vo/loop_markers", MarkerArray, queue_size=10)
        paths = MessageLog("vo/path", Path, queue_size=10)
        diagnostics = MessageLog("/diagnostics", DiagnosticArray, queue_size=50)
        done = threading.Event()
        rospy.Subscriber("player/done", Bool, lambda m: done.set() if m.data else None, queue_size=1)
        deadline = time.time() + timeout
        while not done.is_set() and time.time() < deadline and not rospy.is_shutdown():
            time.sleep(0.1)
        self.assertTrue(done.is_set(), "the player did not finish in %.0f s" % timeout)
        self.assertTrue(statuses.wait_until_quiet(2.0, 30.0))

        # Saving waits for the back-end's queue; a second later vo/keyframe_graph has caught up (loop_markers rate).
        out_root = rospy.get_param("/pose_estimator/output_directory")
        rospy.wait_for_service("vo/save_trajectory", timeout=30.0)
        reply = rospy.ServiceProxy("vo/save_trajectory", SaveFile)("trajectory.txt")
        self.assertTrue(reply.success, reply.message)
        time.sleep(3.0)

        messages = statuses.snapshot()
        self.assertTrue(messages, "no vo/status")
        for m in messages:
            self.assertGreaterEqual(m.keyframe_id, -1)
            self.assertLessEqual(m.loops_accepted + m.loops_rejected, m.loops_found,
                                 "at %.6f: %d accepted + %d rejected of %d found" %
                                 (m.header.stamp.to_sec(), m.loops_accepted, m.loops_rejected, m.loops_found))
        for name in ("backend_keyframes", "graph_revision"):
            drop = non_decreasing_per_segment([(m.segment, getattr(m, name)) for m in messages])
            self.assertIsNone(drop, "%s decreases at status %s" % (name, drop))
        keyframes = [m.keyframe_id for m in messages if m.keyframe]
        self.assertTrue(keyframes, "no frame became a keyframe")
        self.assertEqual(keyframes, sorted(set(keyframes)), "the keyframes' ids do not ascend")
        last = messages[-1]
        self.assertGreater(last.backend_keyframes, 0)

        published = graphs.snapshot()
        self.assertTrue(published, "no vo/keyframe_graph")
        for g in published:
            self.assertEqual(g.header.frame_id, "map")
            self.assertEqual(g.fixed_frame, "odom")
            self.assertEqual(list(g.ids), sorted(set(g.ids)), "graph ids not ascending at revision %d" % g.revision)
            self.assertEqual(len(g.stamps), len(g.ids))
            self.assertEqual(len(g.poses), len(g.ids))
            for p in list(g.poses) + [g.correction]:
                values = (p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y,
                          p.orientation.z, p.orientation.w)
                self.assertTrue(all(math.isfinite(v) for v in values), "non-finite pose in the graph")
                self.assertAlmostEqual(sum(v * v for v in values[3:]), 1.0, places=6)
            self.assertEqual(len(g.loop_from), len(g.loop_to))
            ids = set(g.ids)
            self.assertTrue(all(a in ids and b in ids for a, b in zip(g.loop_from, g.loop_to)))
        drop = non_decreasing_per_segment([(g.segment, g.revision) for g in published])
        self.assertIsNone(drop, "the graph's revision decreases at message %s" % drop)
        final = published[-1]
        rospy.loginfo("backend outputs: %d statuses, %d keyframes (last status %d), %d graphs, final revision %d; "
                      "loops found %d, accepted %d (graph %d), rejected %d; %d marker arrays, %d paths",
                      len(messages), len(final.ids), last.backend_keyframes, len(published), final.revision,
                      last.loops_found, last.loops_accepted, len(final.loop_from), last.loops_rejected,
                      len(markers.snapshot()), len(paths.snapshot()))
        self.assertGreaterEqual(len(final.ids), last.backend_keyframes)

        arrays = markers.snapshot()
        self.assertTrue(arrays, "no vo/loop_markers")
        sizes = {len(g.ids) for g in published}
        for array in arrays:
            by_ns = {m.ns: m for m in array.markers}
            self.assertEqual(set(by_ns), {"keyframes", "loops"})
            for m in array.markers:
                self.assertEqual(m.header.frame_id, "map")
                self.assertTrue(all(math.isfinite(v) for p in m.points for v in (p.x, p.y, p.z)))
            self.assertIn(len(by_ns["keyframes"].points), sizes, "keyframe markers match no published graph")
            self.assertEqual(by_ns["loops"].type, Marker.LINE_LIST)
            self.assertEqual(len(by_ns["loops"].points) % 2, 0)
        self.assertTrue(paths.snapshot(), "no vo/path")
        self.assertTrue(all(p.header.frame_id == "map" for p in paths.snapshot()))
        backend_status = [s for a in diagnostics.snapshot() for s in a.status if "back-end" in s.name]
        self.assertTrue(backend_status, "no back-end diagnostics")
        keys = {v.key for v in backend_status[-1].values}
        self.assertTrue({"loops found", "loops accepted", "loops rejected"} <= keys, keys)

        corrected = read_tum_matrices(os.path.join(out_root, "trajectory.txt"))
        raw = read_tum_matrices(os.path.join(out_root, "trajectory_vo.txt"))
        self.assertTrue(corrected)
        self.assertEqual(set(corrected), set(raw), "trajectory.txt and trajectory_vo.txt differ in stamps")
        g2o = data_lines(os.path.join(out_root, "pose_graph.g2o"))
        vertices = [line for line in g2o if line[0] == "VERTEX_SE3:QUAT"]
        edges = [line for line in g2o if line[0] == "EDGE_SE3:QUAT"]
        self.assertEqual(len(vertices), len(final.ids), "pose_graph.g2o against the last vo/keyframe_graph")
        self.assertGreaterEqual(len(edges), max(1 if len(final.ids) > 1 else 0, len(final.loop_from)))
        self.assertTrue(all(math.isfinite(float(v)) for line in vertices + edges for v in line[1:]))
        references = data_lines(os.path.join(out_root, "pose_graph_landmarks.txt"))
        self.assertEqual(len(references), len(final.ids), "pose_graph_landmarks.txt: one line per keyframe")


if __name__ == "__main__":
    rospy.init_node("backend_outputs_check")
    rostest.rosrun("kinect_vo_bringup", "backend_outputs", BackendOutputs, sys.argv)
