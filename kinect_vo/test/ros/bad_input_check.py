#!/usr/bin/env python3
"""Bad input never crashes the manager: wrong encodings, size mismatches, missing or broken camera_info, NaN
depth, truncated data and stamps going backwards each give a clear REJECTED/LOST status (or a reset with a new
trajectory segment), odometry is never NaN and its covariance is huge while lost, and good frames afterwards are
tracked again by the same manager."""
import math
import os
import sys
import threading
import time
import unittest

import rospy
import rostest
from kinect_vo_msgs.msg import VoStatus
from kinect_vo_msgs.srv import SaveFile
from nav_msgs.msg import Odometry

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from synthetic_camera import HEIGHT, WIDTH, SyntheticCamera  # noqa: E402

TRACKED = {VoStatus.TRACKING, VoStatus.STATIC, VoStatus.RECOVERED}
ALL_STATES = TRACKED | {VoStatus.LOST, VoStatus.REJECTED}
HOSTILE_FRAME_ID = "camera_rgb_optical_frame\nssh-rsa AAAAinjected attacker@host\r\n"
RATE = 10.0  # [Hz]


class BadInput(unittest.TestCase):
    def test_bad_input_is_reported_and_survived(self):
        lock = threading.Lock()
        statuses, odometry = {}, {}

        def on_status(msg):
            with lock:
                statuses[msg.header.stamp.to_nsec()] = msg

        def on_odometry(msg):
            with lock:
                odometry[msg.header.stamp.to_nsec()] = msg

        rospy.Subscriber("vo/status", VoStatus, on_status, queue_size=100)
        rospy.Subscriber("vo/odometry", Odometry, on_odometry, queue_size=100)
        camera = SyntheticCamera()
        self.assertTrue(camera.wait_for_subscribers(), "the front-end never subscribed to the camera topics")

        bad_info = camera.info(rospy.Time(0))
        bad_info.K = [0.0] * 9

        absurd_info = camera.info(rospy.Time(0))
        absurd_info.K = [1e12, 0.0, 319.5, 0.0, 1e12, 239.5, 0.0, 0.0, 1.0]

        def odd_step(stamp):
            # Before: cv::Mat threw on this layout in a front-end worker thread and the whole manager died.
            d = camera.depth(stamp)
            d.step = WIDTH * 2 + 1
            d.data = bytes(d.step * HEIGHT)
            return d

        def hostile_frame_id(stamp):
            c = camera.colour(stamp, 0)
            c.header.frame_id = HOSTILE_FRAME_ID
            return c

        def truncated(stamp):
            d = camera.depth(stamp)
            d.data = d.data[: len(d.data) // 2]
            return d

        # name, frames, publish arguments (from stamp), expected states, text expected in the reason
        phases = [
            ("no camera_info", 3, lambda s: dict(info=False), {VoStatus.REJECTED}, "camera_info"),
            ("good", 6, lambda s: {}, TRACKED, ""),
            ("broken camera_info", 3, "bad_info", {VoStatus.REJECTED}, "camera_info"),
            ("yuv422 colour", 3, lambda s: dict(colour=camera.colour(s, 0, "yuv422")), {VoStatus.REJECTED},
             "not supported"),
            ("depth smaller than colour", 3, lambda s: dict(depth=camera.depth(s, WIDTH // 2, HEIGHT // 2)),
             {VoStatus.REJECTED}, ""),
            ("NaN depth", 3, lambda s: dict(depth=camera.depth(s, encoding="32FC1", value=float("nan"))),
             {VoStatus.LOST}, "depth"),
            ("truncated depth", 3, lambda s: dict(depth=truncated(s)), {VoStatus.REJECTED}, "bytes"),
            ("16UC1 step not a multiple of 2", 3, lambda s: dict(depth=odd_step(s)), {VoStatus.REJECTED},
             "not a multiple"),
            ("camera_info with fx 1e12", 3, "absurd_info", {VoStatus.REJECTED}, "absurd"),
            ("good again", 6, lambda s: {}, TRACKED, ""),
            ("stamps back by 10 s", 6, lambda s: {}, TRACKED, ""),
            ("flush", 2, lambda s: {}, TRACKED, ""),
            # A frame id with newlines from any peer: processed like any other frame (no TF: identity mount).
            ("hostile frame id", 4, lambda s: dict(colour=hostile_frame_id(s)), ALL_STATES, ""),
        ]
        stamp = rospy.Time.now()
        step = rospy.Duration(1.0 / RATE)
        sent = []
        frame = 0
        for name, count, args, _, _ in phases:
            if name.startswith("stamps back"):
                stamp -= rospy.Duration(10.0)
            stamps = []
            for _ in range(count):
                stamp += step
                frame += 1
                if args in ("bad_info", "absurd_info"):
                    info = bad_info if args == "bad_info" else absurd_info
                    info.header.stamp = stamp
                    camera.info_pub.publish(info)
                    camera.publish(stamp, shift=(frame * 3) % 400, info=False)
                else:
                    camera.publish(stamp, shift=(frame * 3) % 400, **args(stamp))
                stamps.append(stamp.to_nsec())
                time.sleep(1.0 / RATE)
            sent.append(stamps)
        time.sleep(1.5)

        with lock:
            got = dict(statuses)
            odom = dict(odometry)
        segment_before = None
        for (name, _, _, expected, text), stamps in zip(phases, sent):
            seen = [got[s] for s in stamps if s in got]
            if name != "flush":
                self.assertTrue(seen, f"{name}: no status at all")
            for s in seen:
                self.assertIn(s.state, expected, f"{name}: state {s.state_name} ({s.reason})")
                if text:
                    self.assertIn(text, s.reason, f"{name}: reason '{s.reason}'")
            if name == "good again":
                segment_before = seen[-1].segment
            if name.startswith("stamps back"):
                self.assertEqual(seen[-1].segment, segment_before + 1, "going back in time must start a new segment")
            if name in ("NaN depth", "no camera_info"):
                for st in stamps:
                    if st in odom:
                        self.assertGreaterEqual(odom[st].pose.covariance[0], 1e5, f"{name}: covariance not huge")
        for o in odom.values():
            values = [o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z,
                      o.pose.pose.orientation.w] + list(o.pose.covariance) + list(o.twist.covariance)
            self.assertTrue(all(math.isfinite(v) for v in values), "odometry holds NaN or Inf")
        rospy.loginfo("bad input: %d statuses, %d odometry messages, all phases as expected", len(got), len(odom))

        # The hostile frame id is now the camera frame the trajectory header names: its control characters
        # must not reach the file, where "\n" would start a line of the sender's choosing.
        out_root = rospy.get_param("/pose_estimator/output_directory")
        rospy.wait_for_service("vo/save_trajectory", timeout=10.0)
        reply = rospy.ServiceProxy("vo/save_trajectory", SaveFile)(os.path.join(out_root, "trajectory.txt"))
        self.assertTrue(reply.success, reply.message)
        with open(os.path.join(out_root, "trajectory.txt"), "rb") as f:
            text = f.read()
        self.assertIn(b"ssh-rsa AAAAinjected", text.split(b"\n")[0], "the frame id is not in the header")
        for line in text.split(b"\n")[1:]:
            self.assertFalse(line.startswith(b"ssh-rsa"), "a frame id wrote a line of its own into the file")
        self.assertNotIn(b"\r", text)


if __name__ == "__main__":
    rospy.init_node("bad_input_check")
    rostest.rosrun("kinect_vo", "bad_input", BadInput, sys.argv)
