#!/usr/bin/env python3
"""Keeps the simulated Kobuki in step with the stand-in Kinect and records a simulated TurtleBot run.

The stand-in serves frame k of the rendered directory k / fps seconds after the driver opened the device, a
moment no other node knows. This node tells which frame it receives by content: the depth values at fixed pixels
(render_scenario.py's frame_signatures.npy; the sensor noise makes every frame's values unique) identify the
frame, and the median of stamp - k / fps over the first frames gives the ROS time of frame 0. It publishes that
time, latched, on sim/script_origin: kobuki_sim (~script) then follows the same trajectory from the same time 0,
so wheel ticks, gyro and camera share one motion. From then on it also tells the colour image's frame
(frame_signatures_rgb.npy) and counts the pairs whose colour and depth are of different frames: the driver pairs
the two streams, and a pair of two moments is wrong 3D for the VO (a loaded host once made it pair neighbours).

It records, from the start: vo/camera_pose -> OUT/vo_camera.txt (camera optical frame in the VO's fixed frame),
vo/odometry -> OUT/vo_base.txt (base_footprint), odom -> OUT/odom_base.txt (the Kobuki bridge's odometry),
sim/true_pose -> OUT/sim_true_base.txt (the simulator's true base pose), all TUM format on ROS time; vo/status ->
OUT/status.csv; OUT/pairs.csv (stamp, colour frame, depth frame of every pair told apart); and OUT/sync.json
(time 0 and how long after it it went out, the frames identified, the first frame the VO processed, pairs checked
and mispaired). When the frames have ended (ROS time past time 0 + the scenario's duration + ~settle) it writes
everything and exits; launch files mark it required, so the run ends with it.

Private parameters: dataset (string, required: the rendered TUM directory), out (string, required: output
directory, created), skip_frames (int, 10: first identified frames left out, their latency is the start-up's),
sync_frames (int, 10: identified frames after those before the first time 0 goes out), max_sync_frames (int, 60:
frames the time 0 is refined over, within the scenario's still lead-in), settle (double [s], 2.0),
startup_timeout (double [s, wall], 90: give up when no frame arrives), check_pairs (bool, true: once time 0 is
known, tell both images of every pair apart until the end; false: stop listening to the images then).
"""
import json
import math
import os
import sys
import threading
import time

import numpy as np
import rospy
from geometry_msgs.msg import PoseStamped
from kinect_vo_msgs.msg import VoStatus
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Image
from std_msgs.msg import Time


def tum_line(stamp, p, q):
    return (f"{stamp:.6f} {p.x:.6f} {p.y:.6f} {p.z:.6f} "
            f"{q.x:.7f} {q.y:.7f} {q.z:.7f} {q.w:.7f}\n")


class SimRecorder:
    def __init__(self):
        self.dataset = rospy.get_param("~dataset")
        self.out = rospy.get_param("~out")
        self.skip_frames = int(rospy.get_param("~skip_frames", 10))
        self.sync_frames = int(rospy.get_param("~sync_frames", 10))
        self.max_sync_frames = int(rospy.get_param("~max_sync_frames", 60))
        self.settle = float(rospy.get_param("~settle", 2.0))
        self.startup_timeout = float(rospy.get_param("~startup_timeout", 90.0))
        self.check_pairs = bool(rospy.get_param("~check_pairs", True))
        os.makedirs(self.out, exist_ok=True)
        with open(os.path.join(self.dataset, "scenario.json")) as f:
            self.scenario = json.load(f)
        self.fps = float(self.scenario.get("fps", 30.0))
        self.signatures = np.load(os.path.join(self.dataset, "frame_signatures.npy")).astype(np.int32)
        self.pixels = np.load(os.path.join(self.dataset, "signature_pixels.npy"))
        rgb_signatures = os.path.join(self.dataset, "frame_signatures_rgb.npy")
        if self.check_pairs and not os.path.exists(rgb_signatures):
            rospy.logwarn("sim_recorder: no frame_signatures_rgb.npy (an old rendering): pairs are not checked")
            self.check_pairs = False
        self.rgb_signatures = np.load(rgb_signatures).astype(np.int32) if self.check_pairs else None
        self.pairs = []            # (stamp, colour frame, depth frame) of every pair with both told apart
        self.pending = {}          # stamp -> (kind, frame) waiting for the other image of its pair
        self.lock = threading.Lock()
        self.rows = {"vo_camera": [], "vo_base": [], "odom_base": [], "sim_true_base": []}
        self.status = []
        self.origins = []
        self.identified = []
        self.unidentified = 0
        self.origin = None
        self.listening_done = False
        self.lead_in = float(self.scenario["lead_in_s"])
        self.origin_pub = rospy.Publisher("sim/script_origin", Time, queue_size=1, latch=True)
        self.image_sub = rospy.Subscriber("camera/depth_registered/image_raw", Image, self.on_depth, queue_size=2,
                                          buff_size=2 ** 24)
        self.colour_sub = None  # subscribed once time 0 is out: until then the depth frames get the CPU
        self.origin_sent_after = None  # [s] from time 0 to when it was first published (ROS time)
        rospy.Subscriber("vo/camera_pose", PoseStamped, self.on_camera_pose, queue_size=100)
        rospy.Subscriber("vo/odometry", Odometry, self.on_odometry("vo_base"), queue_size=100)
        rospy.Subscriber("odom", Odometry, self.on_odometry("odom_base"), queue_size=200)
        rospy.Subscriber("sim/true_pose", Odometry, self.on_odometry("sim_true_base"), queue_size=200)
        rospy.Subscriber("vo/status", VoStatus, self.on_status, queue_size=100)

    def identify(self, image: np.ndarray, signatures: np.ndarray) -> int:
        """Index of the rendered frame whose signature the image's values at the signature pixels are, or -1."""
        values = image.reshape(-1)[self.pixels].astype(np.int32)
        mismatches = (np.abs(signatures - values[None, :]) > 2).sum(axis=1)
        best = int(np.argmin(mismatches))
        # Another frame's noise differs in most pixels; a few mismatches allow for rounding in the conversions.
        return best if mismatches[best] <= 0.05 * len(values) else -1

    def pair_half(self, stamp: float, kind: str, k: int):
        """One image of a pair told apart: with the other one (same stamp, the driver gives both one) the pair is
        checked."""
        with self.lock:
            other = self.pending.pop(stamp, None)
            if other is None or other[0] == kind:
                self.pending[stamp] = (kind, k)
                # Images whose partner never came (dropped on the way) are forgotten after a while.
                for old in [t for t in self.pending if t < stamp - 1.0]:
                    del self.pending[old]
                return
            colour, depth = (k, other[1]) if kind == "colour" else (other[1], k)
            self.pairs.append((stamp, colour, depth))

    def on_colour(self, msg: Image):
        if msg.encoding != "rgb8" or msg.width * msg.height == 0:
            rospy.logwarn_throttle(5.0, f"sim_recorder: colour encoding {msg.encoding}, expected rgb8")
            return
        green = np.frombuffer(msg.data, dtype=np.uint8).reshape(msg.height, msg.width, 3)[:, :, 1]
        k = self.identify(green, self.rgb_signatures)
        if k >= 0:
            self.pair_half(msg.header.stamp.to_sec(), "colour", k)

    def on_depth(self, msg: Image):
        if msg.encoding != "16UC1" or msg.width * msg.height == 0:
            rospy.logwarn_throttle(5.0, f"sim_recorder: depth encoding {msg.encoding}, expected 16UC1")
            return
        depth = np.frombuffer(msg.data, dtype=np.uint16).reshape(msg.height, msg.width)
        k = self.identify(depth, self.signatures)
        if self.check_pairs and k >= 0:
            self.pair_half(msg.header.stamp.to_sec(), "depth", k)
        if self.listening_done:
            return
        if k < 0:
            self.unidentified += 1
            rospy.logwarn_throttle(5.0, "sim_recorder: a depth frame matches no rendered frame")
            return
        stamp = msg.header.stamp.to_sec()
        self.identified.append((stamp, k))
        self.origins.append(stamp - k / self.fps)
        count = len(self.origins)
        skip = self.skip_frames
        if count < self.skip_frames + self.sync_frames:
            # A loaded host hands this node few frames: time 0 must still be out before the robot moves (the
            # simulator follows the script from it), so then it goes with what there is, the first half left out.
            if count < 4 or stamp - float(np.median(self.origins[count // 2:])) < self.lead_in - 2.5:
                return
            skip = count // 2
        # A stamp is the host time the frame arrived: device time plus a latency, largest while the graph starts
        # up. Time 0 is taken at the typical latency (the median after the first frames), so a frame's stamp and
        # the simulated base's odometry stamped at the same time show the same moment of the motion.
        origin = float(np.median(self.origins[skip:]))
        if self.origin is None or abs(origin - self.origin) > 5e-4:
            if self.origin is None:
                self.origin_sent_after = rospy.Time.now().to_sec() - origin
            self.origin = origin
            self.origin_pub.publish(Time(rospy.Time.from_sec(origin)))
        # Refine while the robot still stands (the simulator may take a new time 0 only then).
        if len(self.origins) >= self.max_sync_frames or stamp - self.origin > self.lead_in - 1.5:
            self.listening_done = True
            spread = np.std(self.origins[self.skip_frames:]) * 1e3
            rospy.loginfo(f"sim_recorder: frame 0 at {self.origin:.4f} (frames {self.identified[0][1]}.."
                          f"{self.identified[-1][1]} identified, stamp latency jitter {spread:.1f} ms std)")
            if not self.check_pairs:
                self.image_sub.unregister()
            elif self.colour_sub is None:
                self.colour_sub = rospy.Subscriber("camera/rgb/image_raw", Image, self.on_colour, queue_size=2,
                                                   buff_size=2 ** 24)

    def on_camera_pose(self, msg: PoseStamped):
        with self.lock:
            self.rows["vo_camera"].append(tum_line(msg.header.stamp.to_sec(), msg.pose.position,
                                                   msg.pose.orientation))

    def on_odometry(self, key):
        def callback(msg: Odometry):
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            if not all(math.isfinite(v) for v in (p.x, p.y, p.z, q.x, q.y, q.z, q.w)):
                rospy.logwarn_throttle(5.0, f"sim_recorder: non-finite pose on {key}")
                return
            with self.lock:
                self.rows[key].append(tum_line(msg.header.stamp.to_sec(), p, q))
        return callback

    def on_status(self, s: VoStatus):
        with self.lock:
            self.status.append((s.header.stamp.to_sec(), s.frame_index, s.state_name, s.reason, s.features,
                                s.matches, s.inliers, s.dropped_frames))

    def run(self):
        started = time.time()
        duration = float(self.scenario["duration_s"])
        rate = rospy.Rate(10)
        while not rospy.is_shutdown():
            if self.origin is None and time.time() - started > self.startup_timeout:
                rospy.logerr("sim_recorder: no identifiable camera frame in time; giving up")
                break
            if self.origin is not None and rospy.Time.now().to_sec() > self.origin + duration + self.settle:
                break
            rate.sleep()
        self.save()

    def save(self):
        with self.lock:
            for key, rows in self.rows.items():
                with open(os.path.join(self.out, key + ".txt"), "w") as f:
                    f.write("# timestamp tx ty tz qx qy qz qw\n")
                    f.writelines(rows)
            with open(os.path.join(self.out, "status.csv"), "w") as f:
                f.write("stamp,frame_index,state,reason,features,matches,inliers,dropped_frames\n")
                for row in self.status:
                    f.write(",".join(str(v) for v in row) + "\n")
            with open(os.path.join(self.out, "pairs.csv"), "w") as f:
                f.write("stamp,colour_frame,depth_frame\n")
                for stamp, colour, depth in self.pairs:
                    f.write(f"{stamp:.6f},{colour},{depth}\n")
            mispaired = [(c, d) for _, c, d in self.pairs if c != d]
            first_vo = self.status[0][0] if self.status else None
            sync = {"origin": self.origin, "identified": len(self.identified), "unidentified": self.unidentified,
                    "first_identified_frame": self.identified[0][1] if self.identified else None,
                    "origin_spread_ms": (float(np.std(self.origins[self.skip_frames:])) * 1e3
                                         if len(self.origins) > self.skip_frames else None),
                    "first_vo_frame": (round((first_vo - self.origin) * self.fps)
                                       if first_vo is not None and self.origin is not None else None),
                    "origin_sent_after_s": self.origin_sent_after,
                    "pairs_checked": len(self.pairs) if self.check_pairs else None,
                    "pairs_mispaired": len(mispaired) if self.check_pairs else None,
                    "mispaired_examples": mispaired[:20],
                    "vo_frames": len(self.status), "fps": self.fps, "dataset": self.dataset,
                    "scenario": self.scenario.get("scenario"), "short": self.scenario.get("short")}
            with open(os.path.join(self.out, "sync.json"), "w") as f:
                json.dump(sync, f, indent=1)
        rospy.loginfo(f"sim_recorder: saved {len(self.status)} VO frames, {len(self.rows['odom_base'])} odometry "
                      f"poses to {self.out}")


def main():
    rospy.init_node("sim_recorder")
    SimRecorder().run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
