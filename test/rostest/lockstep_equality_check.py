#!/usr/bin/env python3
"""The graph in lock-step and kinect_vo_offline --sequential give the same run on the same frames.

The .test plays the sample directory through dataset.launch with lockstep:=true (32FC1 depth, every frame waits
for the last one's vo/status and, for a tracked frame, the map's acknowledgement; the back-end, when the
configuration has it, runs inline). When the player is done this check saves the graph's trajectories and map, runs
kinect_vo_offline --sequential on the same directory with the same configuration, --backend and map resolution (and
--urdf, so both are in the shared fixed frame), and requires:
  - every frame has a status and none was refused, and the map server acknowledged every tracked frame
    (when it publishes map_server/frame_taken);
  - the same stamps in both trajectories, each pose within ~max_translation [m] and ~max_rotation [rad]: the
    corrected trajectory.txt and, with the back-end, the raw trajectory_vo.txt as well;
  - with the back-end, the same keyframes and loops (vo/status's last counts against the offline summary, when it
    reports them) and the same pose graph (pose_graph.g2o: the same vertices and edges, numbers within the
    tolerances);
  - the same map.bt bytes (unless ~compare_map is false).
An offline runner without --urdf writes its poses in the first camera's frame and its map in another one: the
check then compares mount * offline pose (the mount from TF, as the estimator takes it), reports that figure, and
fails on the frame convention (the map cannot be compared).

Parameters: ~dataset (string), ~urdf (string), ~map_resolution (double [m]), ~config (string, a preset name),
~backend (string, on | off | "": kinect_vo_offline's --backend, "" leaves it out), ~compare_map (bool, true),
~loops (int, 1: passes the player plays, kinect_vo_offline's --loops; both keep time running forward),
~min_loops_accepted (int, 0: loops the graph's back-end must have accepted, so that corrections are compared),
~max_translation (double [m], 1e-6), ~max_rotation (double [rad], 1e-6), ~timeout (double [s, wall], 600),
~expected_frames (int, frames in the dataset).
"""
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import rospy
import rostest
from kinect_vo_msgs.srv import SaveFile
from std_msgs.msg import Bool, Header
from tf2_msgs.msg import TFMessage

from graph_helpers import TRACKED, StatusLog


def read_tum(path):
    """{stamp in microseconds: (t, q)} of a TUM trajectory; t = (x, y, z), q = (x, y, z, w)."""
    poses = {}
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            v = [float(x) for x in line.split()]
            poses[round(v[0] * 1e6)] = (tuple(v[1:4]), tuple(v[4:8]))
    return poses


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def rotate(q, v):
    x, y, z, _ = quat_mul(quat_mul(q, (v[0], v[1], v[2], 0.0)), (-q[0], -q[1], -q[2], q[3]))
    return (x, y, z)


def compose(a, b):
    """Pose a * pose b."""
    t = rotate(a[1], b[0])
    return ((a[0][0] + t[0], a[0][1] + t[1], a[0][2] + t[2]), quat_mul(a[1], b[1]))


def rotation_angle(qa, qb):
    """The angle of qa^-1 qb [rad], by atan2 (acos near 1 would lose half the digits)."""
    x, y, z, w = quat_mul((-qa[0], -qa[1], -qa[2], qa[3]), qb)
    return 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def compare_poses(graph, offline):
    """(missing in the graph, extra in the graph, worst translation [m], worst rotation [rad], stamp of the worst)."""
    missing = sorted(set(offline) - set(graph))
    extra = sorted(set(graph) - set(offline))
    worst_t = worst_r = 0.0
    worst_stamp = None
    for stamp in sorted(set(graph) & set(offline)):
        (tg, qg), (to, qo) = graph[stamp], offline[stamp]
        dt = math.sqrt(sum((a - b) ** 2 for a, b in zip(tg, to)))
        dr = rotation_angle(qg, qo)
        if dt > worst_t or dr > worst_r:
            worst_stamp = stamp
        worst_t, worst_r = max(worst_t, dt), max(worst_r, dr)
    return missing, extra, worst_t, worst_r, worst_stamp


def compare_g2o(graph_path, offline_path, tolerance):
    """Problems between two g2o text files: the same lines, tags and ids; numbers within `tolerance` relative to
    their size (information entries run to 1e6)."""
    with open(graph_path) as f:
        graph = [line.split() for line in f if line.strip() and not line.startswith("#")]
    with open(offline_path) as f:
        offline = [line.split() for line in f if line.strip() and not line.startswith("#")]
    if len(graph) != len(offline):
        return ["pose_graph.g2o: %d lines in the graph's, %d in the offline runner's" % (len(graph), len(offline))]
    for number, (a, b) in enumerate(zip(graph, offline), 1):
        if len(a) != len(b) or a[0] != b[0]:
            return ["pose_graph.g2o line %d differs: %s / %s" % (number, " ".join(a[:4]), " ".join(b[:4]))]
        for x, y in zip(a[1:], b[1:]):
            if x == y:
                continue
            try:
                fx, fy = float(x), float(y)
            except ValueError:
                return ["pose_graph.g2o line %d: %s against %s" % (number, x, y)]
            if not abs(fx - fy) <= tolerance * max(1.0, abs(fx), abs(fy)):
                return ["pose_graph.g2o line %d (%s): %s against %s" % (number, a[0], x, y)]
    return []


def first_difference(a, b):
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            return i
    return min(len(a), len(b)) if len(a) != len(b) else None


class Acknowledgements:
    """Stamps on the map server's map_server/frame_taken (one per frame it handled), when it publishes them."""

    def __init__(self):
        self.lock = threading.Lock()
        self.stamps = set()
        self.subscriber = rospy.Subscriber("map_server/frame_taken", Header, self._on, queue_size=200)

    def _on(self, msg):
        with self.lock:
            self.stamps.add(msg.stamp.to_nsec())

    def count(self):
        with self.lock:
            return len(self.stamps)


class StaticTransforms:
    """/tf_static (robot_state_publisher's URDF joints): child -> (parent, pose)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.parent = {}
        rospy.Subscriber("/tf_static", TFMessage, self._on, queue_size=10)

    def _on(self, msg):
        with self.lock:
            for t in msg.transforms:
                r, q = t.transform.translation, t.transform.rotation
                self.parent[t.child_frame_id.lstrip("/")] = (t.header.frame_id.lstrip("/"),
                                                             ((r.x, r.y, r.z), (q.x, q.y, q.z, q.w)))

    def pose(self, parent, child):
        """parent_T_child through the chain of static transforms, or None."""
        with self.lock:
            pose = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
            frame = child
            while frame != parent:
                if frame not in self.parent:
                    return None
                frame, step = self.parent[frame]
                pose = compose(step, pose)
            return pose


class LockstepEquality(unittest.TestCase):
    def test_graph_equals_offline(self):
        dataset = rospy.get_param("~dataset")
        urdf = rospy.get_param("~urdf")
        resolution = float(rospy.get_param("~map_resolution", 0.10))
        preset = rospy.get_param("~config", "default")
        max_t = float(rospy.get_param("~max_translation", 1e-6))
        max_r = float(rospy.get_param("~max_rotation", 1e-6))
        timeout = float(rospy.get_param("~timeout", 600.0))
        expected = int(rospy.get_param("~expected_frames", 0))
        backend = rospy.get_param("~backend", "")
        compare_map = bool(rospy.get_param("~compare_map", True))
        loops = int(rospy.get_param("~loops", 1))
        min_loops_accepted = int(rospy.get_param("~min_loops_accepted", 0))

        # Both before vo/status: the player starts once someone besides it listens to vo/status.
        acknowledgements = Acknowledgements()
        statuses = StatusLog()
        done = threading.Event()
        rospy.Subscriber("player/done", Bool, lambda m: done.set() if m.data else None, queue_size=1)
        static_tf = StaticTransforms()
        deadline = time.time() + timeout
        while not done.is_set() and time.time() < deadline and not rospy.is_shutdown():
            time.sleep(0.1)
        self.assertTrue(done.is_set(), "the player did not finish in %.0f s" % timeout)

        messages = statuses.snapshot()
        states = [m.state_name for m in messages]
        tracked = sum(1 for m in messages if m.state in TRACKED)
        refused = ["%.6f %s: %s" % (m.header.stamp.to_sec(), m.state_name, m.reason) for m in messages
                   if m.state_name == "REJECTED"]
        rospy.loginfo("lockstep equality: %d statuses (%d tracked): %s", len(messages), tracked,
                      {s: states.count(s) for s in set(states)})
        if expected:
            self.assertEqual(len(messages), expected, "statuses: %d of %d frames" % (len(messages), expected))
        self.assertEqual(refused, [], "frames refused in the graph: %s" % refused[:5])
        # The last frame may still be in the map server's worker. With acknowledgements (the player waited for
        # each) every tracked frame has one; without them only a generous pause remains (the diagnostics cannot
        # tell: their clock is the dataset's, which stops with the last frame).
        map_acknowledges = acknowledgements.subscriber.get_num_connections() > 0
        if map_acknowledges:
            until = time.time() + 30.0
            while acknowledgements.count() < tracked and time.time() < until and not rospy.is_shutdown():
                time.sleep(0.1)
        else:
            time.sleep(5.0)
        rospy.loginfo("lockstep equality: the map server acknowledged %s", "%d frames" % acknowledgements.count()
                      if map_acknowledges else "nothing (it does not publish map_server/frame_taken)")

        out_root = rospy.get_param("/pose_estimator/output_directory")
        for service, name in (("vo/save_trajectory", "trajectory.txt"), ("map_server/save_map", "map.bt")):
            rospy.wait_for_service(service, timeout=30.0)
            reply = rospy.ServiceProxy(service, SaveFile)(name)
            self.assertTrue(reply.success, reply.message)

        offline_out = tempfile.mkdtemp(prefix="kinect_vo_lockstep_offline_")
        usage = subprocess.run(["kinect_vo_offline", "--help"], capture_output=True, text=True).stdout
        has_urdf = "--urdf" in usage
        command = ["kinect_vo_offline", "--dataset", dataset, "--out", offline_out, "--sequential", "--quiet",
                   "--preset", preset, "--map-resolution", "%g" % resolution]
        if has_urdf:
            command += ["--urdf", urdf]
        if loops > 1:
            command += ["--loops", str(loops)]
        if backend:
            self.assertIn("--backend", usage, "kinect_vo_offline has no --backend")
            command += ["--backend", backend]
        # The graph's configuration decides whether it ran the back-end; the files it saved show it.
        with_backend = os.path.isfile(os.path.join(out_root, "pose_graph.g2o")) or backend == "on"
        run = subprocess.run(command, capture_output=True, text=True)
        rospy.loginfo("lockstep equality: %s -> %d: %s", " ".join(command), run.returncode, run.stdout.strip())
        self.assertEqual(run.returncode, 0, run.stderr)

        problems = []
        if map_acknowledges and acknowledgements.count() < tracked:
            problems.append("the map server acknowledged %d of %d tracked frames" % (acknowledgements.count(), tracked))
        mount_pose = None
        if not has_urdf:
            # Today's offline runner: poses in the first camera's frame. The graph's fixed frame puts that camera at
            # the mount base_footprint -> camera frame (from TF, as the estimator takes it).
            mount_pose = static_tf.pose("base_footprint", "camera_rgb_optical_frame")
            self.assertIsNotNone(mount_pose, "no base_footprint -> camera_rgb_optical_frame on /tf_static")
        # With the back-end trajectory.txt is the corrected trajectory and trajectory_vo.txt the raw one: both equal.
        for name in ["trajectory.txt"] + (["trajectory_vo.txt"] if with_backend else []):
            graph = read_tum(os.path.join(out_root, name))
            offline = read_tum(os.path.join(offline_out, name))
            if mount_pose is not None:
                offline = {s: compose(mount_pose, p) for s, p in offline.items()}
            missing, extra, worst_t, worst_r, worst_stamp = compare_poses(graph, offline)
            rospy.loginfo("lockstep equality: %s: %d graph poses, %d offline poses%s; %d missing in the graph, "
                          "%d extra; worst difference %.3g m, %.3g rad (at %s)", name, len(graph), len(offline),
                          "" if has_urdf else " (offline without --urdf: compared as mount * offline pose)",
                          len(missing), len(extra), worst_t, worst_r,
                          "%.6f" % (worst_stamp * 1e-6) if worst_stamp is not None else "-")
            if not graph:
                problems.append("%s: no poses in the graph's" % name)
            if missing or extra:
                problems.append("%s: stamps differ: %d offline poses missing in the graph (first %s), %d extra" %
                                (name, len(missing), missing[:3], len(extra)))
            if worst_t > max_t or worst_r > max_r:
                problems.append("%s: poses differ by up to %.3g m and %.3g rad (limits %.g m, %.g rad)" %
                                (name, worst_t, worst_r, max_t, max_r))
        if with_backend:
            last = messages[-1]
            rospy.loginfo("lockstep equality: back-end in the graph: %d keyframes, loops found %d, accepted %d, "
                          "rejected %d, revision %d", last.backend_keyframes, last.loops_found, last.loops_accepted,
                          last.loops_rejected, last.graph_revision)
            if last.backend_keyframes == 0:
                problems.append("the configuration has the back-end on but the graph made no keyframe")
            if last.loops_accepted < min_loops_accepted:
                problems.append("%d loops accepted, fewer than %d: the corrections were not compared" %
                                (last.loops_accepted, min_loops_accepted))
            for name in ("pose_graph.g2o", "pose_graph_landmarks.txt"):
                for where, root in (("graph", out_root), ("offline runner", offline_out)):
                    if not os.path.isfile(os.path.join(root, name)):
                        problems.append("the %s wrote no %s" % (where, name))
            if not any(p.endswith(("pose_graph.g2o", "pose_graph_landmarks.txt")) for p in problems):
                problems += compare_g2o(os.path.join(out_root, "pose_graph.g2o"),
                                        os.path.join(offline_out, "pose_graph.g2o"), max(max_t, max_r))
                with open(os.path.join(out_root, "pose_graph_landmarks.txt")) as f:
                    graph_refs = [line for line in f if not line.startswith("#")]
                with open(os.path.join(offline_out, "pose_graph_landmarks.txt")) as f:
                    offline_refs = [line for line in f if not line.startswith("#")]
                if graph_refs != offline_refs:
                    problems.append("pose_graph_landmarks.txt differs (%d against %d lines)" %
                                    (len(graph_refs), len(offline_refs)))

        if not compare_map:
            rospy.loginfo("lockstep equality: map.bt not compared (~compare_map false)")
            self.assertEqual(problems, [], "; ".join(problems) + " (graph outputs in %s, offline in %s)" %
                             (out_root, offline_out))
            return
        with open(os.path.join(out_root, "map.bt"), "rb") as f:
            graph_map = f.read()
        with open(os.path.join(offline_out, "map.bt"), "rb") as f:
            offline_map = f.read()
        at = first_difference(graph_map, offline_map)
        rospy.loginfo("lockstep equality: map.bt %d bytes (graph) and %d bytes (offline), %s", len(graph_map),
                      len(offline_map), "identical" if at is None else "first difference at byte %d" % at)
        if not has_urdf:
            problems.append("kinect_vo_offline has no --urdf: its map.bt is in another frame than the graph's "
                            "(the shared map-frame convention is missing), so the maps cannot be compared")
        elif at is not None:
            problems.append("map.bt differs (%d against %d bytes, first difference at byte %d)" %
                            (len(graph_map), len(offline_map), at))
        self.assertEqual(problems, [], "; ".join(problems) + " (graph outputs in %s, offline in %s)" %
                         (out_root, offline_out))


if __name__ == "__main__":
    rospy.init_node("lockstep_equality_check")
    rostest.rosrun("kinect_vo_bringup", "lockstep_equality", LockstepEquality, sys.argv)
