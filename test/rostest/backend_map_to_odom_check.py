#!/usr/bin/env python3
"""With the back-end and no base, map -> odom carries the correction and odom stays continuous (REP-105).

The .test plays the sample directory several times in lock-step (the back-end inline). When the player is done, this
check saves the trajectories (trajectory.txt corrected, trajectory_vo.txt raw) and requires:
  - odom has the one parent map, base_footprint the one parent odom;
  - odom -> base_footprint at every frame is the raw visual odometry: through the mount (base_footprint ->
    camera_rgb_optical_frame from /tf_static) it is trajectory_vo.txt's pose of that stamp (1e-5 m, 1e-5 rad);
  - map -> odom at every frame is the back-end's correction for that frame: identity before the first keyframe, else
    corrected * raw^-1 of the frame's keyframe (vo/status keyframe_id), with the corrected pose from the
    vo/keyframe_graph of the frame's revision (graph_revision) and the raw one from trajectory_vo.txt;
  - the back-end did correct something (a loop was accepted and map -> odom moved), else the above proves nothing.
Parameters: ~timeout (double [s, wall], 600), ~expected_frames (int, statuses the run gives; 0: unknown).
"""
import os
import sys
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from kinect_vo_msgs.msg import KeyframeGraph
from kinect_vo_msgs.srv import SaveFile
from std_msgs.msg import Bool

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from graph_helpers import MessageLog, StatusLog, TfLog, pose_difference, pose_matrix, read_tum_matrices  # noqa: E402

TOLERANCE = 1e-5  # [m] and [rad]: the TUM files hold 7 decimals, TF doubles


def us(nsec):
    return round(nsec / 1000.0)


def at_stamp(poses, stamp):
    """The pose of `stamp` [s] in {stamp [us]: pose}, allowing for the 1 us of the TUM file's 6 decimals."""
    key = round(stamp * 1e6)
    for k in (key, key - 1, key + 1):
        if k in poses:
            return poses[k]
    return None


class BackendMapToOdom(unittest.TestCase):
    def test_map_to_odom_is_the_correction(self):
        timeout = float(rospy.get_param("~timeout", 600.0))
        expected = int(rospy.get_param("~expected_frames", 0))
        tf = TfLog()
        statuses = StatusLog()
        graphs = MessageLog("vo/keyframe_graph", KeyframeGraph)
        done = threading.Event()
        rospy.Subscriber("player/done", Bool, lambda m: done.set() if m.data else None, queue_size=1)
        deadline = time.time() + timeout
        while not done.is_set() and time.time() < deadline and not rospy.is_shutdown():
            time.sleep(0.1)
        self.assertTrue(done.is_set(), "the player did not finish in %.0f s" % timeout)
        time.sleep(2.0)  # the last frame's messages

        out_root = rospy.get_param("/pose_estimator/output_directory")
        rospy.wait_for_service("vo/save_trajectory", timeout=30.0)
        reply = rospy.ServiceProxy("vo/save_trajectory", SaveFile)("trajectory.txt")
        self.assertTrue(reply.success, reply.message)
        rospy.loginfo("backend map -> odom: %s", reply.message)
        raw = read_tum_matrices(os.path.join(out_root, "trajectory_vo.txt"))
        messages = statuses.snapshot()
        if expected:
            self.assertEqual(len(messages), expected, "statuses: %d of %d frames" % (len(messages), expected))
        self.assertEqual(tf.parents_of("odom"), {"map"}, "odom's parents")
        self.assertEqual(tf.parents_of("base_footprint"), {"odom"}, "base_footprint's parents")
        mount = tf.static_pose("base_footprint", "camera_rgb_optical_frame")
        self.assertIsNotNone(mount, "no base_footprint -> camera_rgb_optical_frame on /tf_static")

        # odom -> base_footprint is the raw odometry, frame by frame.
        odom_base = tf.transforms("odom", "base_footprint")
        worst = (0.0, 0.0)
        compared = 0
        for stamp, transform in odom_base.items():
            camera = at_stamp(raw, stamp * 1e-9)
            if camera is None:
                continue
            d = pose_difference(transform @ mount, camera)
            worst = max(worst[0], d[0]), max(worst[1], d[1])
            compared += 1
        rospy.loginfo("backend map -> odom: odom -> base_footprint against %d raw poses: worst %.3g m, %.3g rad",
                      compared, worst[0], worst[1])
        self.assertGreater(compared, len(raw) // 2, "odom -> base_footprint missing for most frames")
        self.assertLess(max(worst), TOLERANCE, "odom -> base_footprint is not the raw odometry")

        # map -> odom is the correction of each frame's keyframe at the frame's revision.
        map_odom = {us(s): m for s, m in tf.transforms("map", "odom").items()}
        by_revision = {}
        for g in graphs.snapshot():
            self.assertEqual(g.header.frame_id, "map")
            self.assertEqual(g.fixed_frame, "odom")
            index = by_revision.setdefault(g.revision, {})
            for i, kf in enumerate(g.ids):
                index[kf] = (g.stamps[i], pose_matrix(g.poses[i]))
        checked = before_keyframes = 0
        worst = (0.0, 0.0)
        largest_correction = 0.0
        unexplained = []
        for status in messages:
            stamp = us(status.header.stamp.to_nsec())
            if stamp not in map_odom:
                continue
            correction = map_odom[stamp]
            largest_correction = max(largest_correction, max(pose_difference(correction, np.eye(4))))
            if status.keyframe_id < 0:
                d = pose_difference(correction, np.eye(4))
                before_keyframes += 1
            else:
                keyframe = by_revision.get(status.graph_revision, {}).get(status.keyframe_id)
                keyframe_raw = None if keyframe is None else at_stamp(raw, keyframe[0])
                if keyframe_raw is None:
                    unexplained.append("%.6f: keyframe %d at revision %d (graphs with it: revisions %s)" % (
                        stamp * 1e-6, status.keyframe_id, status.graph_revision,
                        sorted(r for r, index in by_revision.items() if status.keyframe_id in index)))
                    continue
                expected_correction = keyframe[1] @ np.linalg.inv(keyframe_raw)
                d = pose_difference(correction, expected_correction)
            worst = max(worst[0], d[0]), max(worst[1], d[1])
            checked += 1
        last = messages[-1]
        rospy.loginfo("backend map -> odom: %d frames checked (%d before the first keyframe), %d without their graph; "
                      "worst %.3g m, %.3g rad; largest correction %.4f (m or rad); %d keyframes, loops found %d, "
                      "accepted %d, rejected %d, revision %d", checked, before_keyframes, len(unexplained), worst[0],
                      worst[1], largest_correction, last.backend_keyframes, last.loops_found, last.loops_accepted,
                      last.loops_rejected, last.graph_revision)
        self.assertEqual(unexplained, [], "frames whose keyframe is in no vo/keyframe_graph of their revision")
        self.assertGreater(checked, len(messages) // 2, "map -> odom missing for most frames")
        self.assertLess(max(worst), TOLERANCE, "map -> odom is not the back-end's correction")
        self.assertGreater(last.loops_accepted, 0, "no loop accepted on a sequence that shows the same frames again")
        self.assertGreater(largest_correction, 1e-4, "map -> odom never moved: nothing was tested")


if __name__ == "__main__":
    rospy.init_node("backend_map_to_odom_check")
    rostest.rosrun("kinect_vo_bringup", "backend_map_to_odom", BackendMapToOdom, sys.argv)
