#!/usr/bin/python3
"""The fault-injection run through the nodelet graph (rostest node, see test/rostest/fault_injection.test): plays
every kind of the corpus as camera messages (colour, registered depth, camera_info), frame by frame, into
FeatureFrontend -> PoseEstimator -> MapServer, and waits for each frame's vo/status. The ROS-only faults are made
here: unknown colour and depth encodings, camera_info with K = 0, stamps that go back, a looping bag's restarting
stamps, and unreadable files become messages whose data is shorter than their size says.

Checks: the graph survives every kind (no crash), no NaN or Inf in vo/odometry, vo/camera_pose, vo/landmarks, and
vo/cloud only as the organised cloud's marker of invalid pixels (all three coordinates NaN, is_dense false); no
corrupted frame that must not enter the map gets a vo/camera_pose (the map server integrates a cloud only with
the camera pose of its stamp); every frame gets a vo/status (none: a failure); every corrupted frame gets a state
its kind allows and tracking resumes within the frames its kind allows (fault_report.LIMITS); no kind is missing.
Prints the table.

Parameters: ~frames (int, 30: source frames per kind), ~spacing (int, 12), ~source (string, the sample sequence in
bags/), ~kinds (string, "": all), ~frame_timeout (double [s, wall], 3.0: wait this long for a frame's status),
~table_out (string, "": also write the markdown table to this file)."""
import math
import os
import shutil
import sys
import tempfile
import threading
import time
import unittest

import cv2
import numpy as np
import rosnode
import rospy
import rostest
from geometry_msgs.msg import PoseStamped
from kinect_vo_msgs.msg import VoStatus
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from std_srvs.srv import Trigger

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import fault_report  # noqa: E402
import make_corpus  # noqa: E402

FRAME_ID = "camera_rgb_optical_frame"


def yaml_numbers(text):
    values = {}
    for line in text.splitlines():
        if ":" in line and not line.startswith("#"):
            key, value = line.split(":", 1)
            value = value.split("#")[0].strip()
            try:
                values[key.strip()] = [float(v) for v in value.strip("[]").split(",")] if value.startswith("[") \
                    else float(value)
            except ValueError:
                pass
    return values


class Outputs:
    """Everything the graph publishes, by stamp, plus the count of non-finite numbers seen."""

    def __init__(self):
        self.lock = threading.Lock()
        self.status = {}
        self.camera_pose_stamps = set()
        self.non_finite = 0
        self.non_finite_where = []
        rospy.Subscriber("vo/status", VoStatus, self.on_status, queue_size=100)
        rospy.Subscriber("vo/odometry", Odometry, self.on_odometry, queue_size=100)
        rospy.Subscriber("vo/camera_pose", PoseStamped, self.on_camera_pose, queue_size=100)
        rospy.Subscriber("vo/landmarks", PointCloud2, self.on_landmarks, queue_size=5)
        rospy.Subscriber("vo/cloud", PointCloud2, self.on_cloud, queue_size=5)

    def _bad(self, where, count):
        if count:
            with self.lock:
                self.non_finite += count
                self.non_finite_where.append(where)

    def on_status(self, msg):
        with self.lock:
            self.status[msg.header.stamp.to_nsec()] = msg

    def on_odometry(self, msg):
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        t = msg.twist.twist
        values = [p.x, p.y, p.z, q.x, q.y, q.z, q.w, t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y,
                  t.angular.z] + list(msg.pose.covariance) + list(msg.twist.covariance)
        self._bad("vo/odometry", sum(1 for v in values if not math.isfinite(v)))

    def on_camera_pose(self, msg):
        p, q = msg.pose.position, msg.pose.orientation
        self._bad("vo/camera_pose", sum(1 for v in (p.x, p.y, p.z, q.x, q.y, q.z, q.w) if not math.isfinite(v)))
        with self.lock:
            self.camera_pose_stamps.add(msg.header.stamp.to_nsec())

    @staticmethod
    def xyz(msg):
        offsets = {f.name: f.offset for f in msg.fields}
        n = msg.width * msg.height
        if n == 0:
            return np.zeros((0, 3), np.float32)
        raw = np.frombuffer(bytes(msg.data), np.uint8).reshape(n, msg.point_step)
        return np.stack([raw[:, offsets[c]:offsets[c] + 4].copy().view(np.float32)[:, 0] for c in "xyz"], axis=1)

    def on_landmarks(self, msg):
        self._bad("vo/landmarks", int(np.count_nonzero(~np.isfinite(self.xyz(msg)))))

    def on_cloud(self, msg):
        pts = self.xyz(msg)
        nan = np.isnan(pts)
        # An organised cloud marks an invalid pixel with NaN in x, y and z (REP-118 style, is_dense false);
        # anything else (Inf, a partly NaN point, NaN in a dense cloud) is a bad output.
        partial = np.count_nonzero(nan.any(axis=1) & ~nan.all(axis=1))
        inf = np.count_nonzero(np.isinf(pts))
        dense_lie = int(msg.is_dense and nan.any())
        self._bad("vo/cloud", int(partial + inf + dense_lie))


class Player:
    def __init__(self, corpus_root):
        self.root = corpus_root
        self.rgb_pub = rospy.Publisher("camera/rgb/image_raw", Image, queue_size=2)
        self.depth_pub = rospy.Publisher("camera/depth_registered/image_raw", Image, queue_size=2)
        self.info_pub = rospy.Publisher("camera/rgb/camera_info", CameraInfo, queue_size=2, latch=True)

    def connected(self):
        return self.rgb_pub.get_num_connections() > 0 and self.depth_pub.get_num_connections() > 0

    @staticmethod
    def image(path, stamp, kind):
        msg = Image()
        msg.header.stamp, msg.header.frame_id = stamp, FRAME_ID
        data = cv2.imread(path, cv2.IMREAD_COLOR if kind == "rgb" else cv2.IMREAD_ANYDEPTH)
        if data is None:
            # An unreadable file becomes a message that is cut short: its data holds fewer bytes than it claims.
            msg.height, msg.width = 480, 640
            msg.encoding = "bgr8" if kind == "rgb" else "16UC1"
            msg.step = 640 * (3 if kind == "rgb" else 2)
            msg.data = b"\0" * 2000
            return msg
        if kind == "rgb":
            msg.encoding = "bgr8"
        elif data.dtype == np.float32:
            msg.encoding = "32FC1"
        elif data.dtype == np.uint8:
            msg.encoding = "8UC1"
        else:
            msg.encoding = "16UC1"
        msg.height, msg.width = data.shape[:2]
        msg.step = data.strides[0]
        msg.data = data.tobytes()
        return msg

    def info(self, meta_yaml, stamp, k_zero):
        v = yaml_numbers(meta_yaml)
        msg = CameraInfo()
        msg.header.stamp, msg.header.frame_id = stamp, FRAME_ID
        msg.width, msg.height = int(v.get("width", 640)), int(v.get("height", 480))
        msg.distortion_model = "plumb_bob"
        msg.D = list(v.get("distortion", [0.0] * 5))
        fx, fy, cx, cy = (0.0, 0.0, 0.0, 0.0) if k_zero else (v["fx"], v["fy"], v["cx"], v["cy"])
        msg.K = [fx, 0, cx, 0, fy, cy, 0, 0, 1 if not k_zero else 0]
        msg.R = [1, 0, 0, 0, 1, 0, 0, 0, 1]
        msg.P = [fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0]
        return msg

    def publish(self, kind_dir, frame, stamp, yaml_text, scale):
        ros = frame["ros"]
        self.info_pub.publish(self.info(yaml_text, stamp, ros.get("k_zero", False)))
        time.sleep(0.03)  # the front-end takes the newest camera_info: let this one arrive before the images
        rgb = self.image(os.path.join(kind_dir, frame["rgb"]), stamp, "rgb")
        depth = self.image(os.path.join(kind_dir, frame["depth"]), stamp, "depth")
        if depth.encoding == "16UC1" and len(depth.data) == depth.step * depth.height:
            # TUM PNGs are in 1/scale m; REP-118 16UC1 is millimetres.
            mm = np.frombuffer(depth.data, np.uint16).astype(np.float64) * (1000.0 / scale)
            depth.data = np.clip(np.round(mm), 0, 65535).astype(np.uint16).tobytes()
        if "rgb_encoding" in ros:
            rgb.encoding = ros["rgb_encoding"]
        if "depth_encoding" in ros:
            depth.encoding = ros["depth_encoding"]
        self.rgb_pub.publish(rgb)
        self.depth_pub.publish(depth)


class FaultInjection(unittest.TestCase):
    rows = None

    @classmethod
    def setUpClass(cls):
        rospy.init_node("fault_injection_check")
        frames = int(rospy.get_param("~frames", 30))
        spacing = int(rospy.get_param("~spacing", 12))
        source = rospy.get_param("~source", "") or make_corpus.SAMPLE_SEQUENCE
        wanted = [k for k in rospy.get_param("~kinds", "").split(",") if k]
        timeout = float(rospy.get_param("~frame_timeout", 3.0))
        table_out = rospy.get_param("~table_out", "")
        work = tempfile.mkdtemp(prefix="fault_injection_ros_")
        try:
            src = make_corpus.Source(source, frames)
            builders = make_corpus.build_kinds(src, spacing)
            # The offline runner's own refusal (dataset.yaml with fx = 0) has no ROS form: camera_info_k_zero is it.
            kinds = [k for k in (wanted or builders) if k != "intrinsics_zero"]
            cls.expected = [k for k in kinds if k in fault_report.expected_kinds(True)] if wanted else None
            outputs = Outputs()
            player = Player(work)
            cls.rows = cls.play(builders, kinds, work, player, outputs, timeout, src.depth_scale)
            cls.non_finite_where = outputs.non_finite_where
        finally:
            shutil.rmtree(work, ignore_errors=True)
        table = fault_report.table(cls.rows)
        print("\n" + table, flush=True)
        if table_out:
            with open(table_out, "w") as f:
                f.write(table)

    @classmethod
    def play(cls, builders, kinds, work, player, outputs, timeout, scale):
        deadline = time.time() + 60.0
        while not player.connected() and time.time() < deadline:
            time.sleep(0.2)
        reset = rospy.ServiceProxy("vo/reset", Trigger)
        rospy.wait_for_service("vo/reset", timeout=60.0)
        base = rospy.Time.now().to_sec()
        clean = builders["depth_all_zero"](work)  # any kind's first good frames warm the graph up
        clean.write()
        yaml_text = clean.yaml
        # Warm-up: until the mount transform is known and a frame is tracked.
        t = base
        warm_deadline = time.time() + 60.0
        while time.time() < warm_deadline:
            stamp = rospy.Time.from_sec(t)
            player.publish(clean.dir, clean.meta["frames"][0], stamp, yaml_text, scale)
            status = cls.wait(outputs, stamp, timeout)
            t += 1.0 / 30
            if status is not None and status.state_name in fault_report.TRACKED:
                break
        rows = []
        for kind in kinds:
            writer = builders[kind](work)
            writer.write()
            reset()
            start = t + 1.0
            states, integrated, nan_before, missing_reason = [], [], outputs.non_finite, 0
            last = start
            for frame in writer.meta["frames"]:
                offset = frame["ros"].get("stamp", frame["stamp"])
                stamp = rospy.Time.from_sec(start + offset)
                last = max(last, start + offset)
                player.publish(writer.dir, frame, stamp, writer.yaml, scale)
                status = cls.wait(outputs, stamp, timeout)
                states.append(status.state_name if status is not None else "NO_ANSWER")
                if status is not None and status.state_name in ("LOST", "REJECTED") and not status.reason:
                    missing_reason += 1
                with outputs.lock:
                    integrated.append(stamp.to_nsec() in outputs.camera_pose_stamps)
            t = last + 1.0
            time.sleep(0.2)  # late landmark / cloud messages of this kind
            n = len(states)
            crashed = not any(s != "NO_ANSWER" for s in states[-3:]) or not cls.manager_alive()
            row = fault_report.judge(writer.meta, states, [None] * n, integrated, None,
                                     outputs.non_finite - nan_before, crashed)
            row["missing_reason"] = missing_reason
            rows.append(row)
            rospy.loginfo("%s: %s", kind, row)
        return rows

    @staticmethod
    def manager_alive():
        try:
            return any(name.endswith("vo_manager") for name in rosnode.get_node_names())
        except rosnode.ROSNodeIOException:
            return False

    @staticmethod
    def wait(outputs, stamp, timeout):
        key = stamp.to_nsec()
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            with outputs.lock:
                if key in outputs.status:
                    return outputs.status[key]
            time.sleep(0.005)
        return None

    def test_at_least_20_kinds(self):
        self.assertGreaterEqual(len(self.rows), 20)

    def test_no_crash_no_nan_nothing_wrong_in_the_map(self):
        for r in self.rows:
            self.assertEqual(r["crashes"], 0, r)
            self.assertEqual(r["nan_outputs"], 0, (r, self.non_finite_where[:5]))
            self.assertEqual(r["wrongly_integrated"], 0, r)
            self.assertEqual(r["missing_reason"], 0, r)  # LOST and REJECTED always say why

    def test_states_and_recovery(self):
        # fault_report.LIMITS: allowed states, frames to recover; a frame without vo/status is a failure, and so
        # is a kind that did not run.
        bad = fault_report.all_problems(self.rows, ros=True, expected=self.expected)
        self.assertFalse(bad, bad)

    def test_every_frame_was_answered(self):
        for r in self.rows:
            self.assertEqual(r["no_answer"], 0, f"{r['kind']}: {r['no_answer']} frames without vo/status")

    def test_ros_only_faults_are_rejected_with_a_reason(self):
        by_kind = {r["kind"]: r for r in self.rows}
        for kind in ("rgb_unknown_encoding", "depth_unknown_encoding", "camera_info_k_zero", "size_mismatch"):
            if kind in by_kind:
                self.assertEqual(set(by_kind[kind]["bad_states"]), {"REJECTED"}, by_kind[kind])


if __name__ == "__main__":
    rostest.rosrun("kinect_vo_bringup", "fault_injection", FaultInjection, sys.argv)
