#!/usr/bin/env python3
"""Records a run of the visual odometry graph and saves its results when the input ends.

Writes OUT/status.csv (one row per vo/status message, the back-end's fields last) while the run goes on. The input
has ended when ~done_topic (std_msgs/Bool, e.g. the DatasetPlayer's player/done) says true, or, without it, when no
status arrived for ~idle_timeout wall seconds after the first one. Then it calls vo/save_trajectory
(OUT/trajectory.txt and, beside it, trajectory_vo.txt and with the back-end pose_graph.g2o and
pose_graph_landmarks.txt),
vo/save_landmarks (OUT/landmarks.pcd) and, with ~save_map, map_server/save_map (OUT/map.bt), writes
OUT/summary.json and exits: launch files mark this node required, so the run ends with it.

Private parameters: out (string, required: output directory, created), done_topic (string, "": idle
detection only), idle_timeout (double [s, wall], 5.0), settle (double [s, wall], 1.0: quiet time after done),
startup_timeout (double [s, wall], 120.0: give up when no status arrives), save_map (bool, false),
map_service (string, "map_server/save_map"), expected_frames (int, 0: unknown; for the dropped-frame figure).
"""
import csv
import json
import os
import sys
import threading
import time

import rospy
from kinect_vo_msgs.msg import VoStatus
from kinect_vo_msgs.srv import SaveFile
from std_msgs.msg import Bool

COLUMNS = ["stamp", "frame_index", "segment", "state", "reason", "features", "model_size", "matches", "inliers",
           "iterations", "landmarks", "mask_fraction", "clahe", "ms_mask", "ms_clahe", "ms_cloud", "ms_features",
           "ms_local_model", "ms_match", "ms_ransac", "ms_integrate", "ms_total", "frames_processed",
           "dropped_frames", "keyframe", "keyframe_id", "backend_keyframes", "loops_found", "loops_accepted",
           "loops_rejected", "graph_revision", "ms_loop_query", "ms_optimise"]
STATES = ["TRACKING", "STATIC", "LOST", "RECOVERED", "REJECTED"]


class Recorder:
    def __init__(self, out):
        self.lock = threading.Lock()
        self.out = out
        self.file = open(os.path.join(out, "status.csv"), "w", newline="")
        self.csv = csv.writer(self.file)
        self.csv.writerow(COLUMNS)
        self.count = 0
        self.states = {s: 0 for s in STATES}
        self.segments = set()
        self.last = None
        self.last_wall = None
        self.done = False

    def on_status(self, s):
        with self.lock:
            self.csv.writerow([f"{s.header.stamp.to_sec():.6f}", s.frame_index, s.segment, s.state_name, s.reason,
                               s.features, s.model_size, s.matches, s.inliers, s.iterations, s.landmarks,
                               f"{s.mask_fraction:.4f}", int(s.clahe_applied), f"{s.mask_ms:.3f}",
                               f"{s.contrast_ms:.3f}", f"{s.cloud_ms:.3f}", f"{s.features_ms:.3f}",
                               f"{s.local_model_ms:.3f}", f"{s.match_ms:.3f}", f"{s.ransac_ms:.3f}",
                               f"{s.integrate_ms:.3f}", f"{s.total_ms:.3f}", s.frames_processed, s.dropped_frames,
                               int(s.keyframe), s.keyframe_id, s.backend_keyframes, s.loops_found, s.loops_accepted,
                               s.loops_rejected, s.graph_revision, f"{s.loop_query_ms:.3f}", f"{s.optimise_ms:.3f}"])
            self.count += 1
            if s.state_name in self.states:
                self.states[s.state_name] += 1
            self.segments.add(s.segment)
            self.last = s
            self.last_wall = time.time()

    def on_done(self, msg):
        if msg.data:
            with self.lock:
                self.done = True

    def close(self):
        with self.lock:
            self.file.close()


def call_save(name, path, timeout=10.0):
    """Calls a kinect_vo_msgs/SaveFile service; returns (success, message)."""
    try:
        rospy.wait_for_service(name, timeout=timeout)
        reply = rospy.ServiceProxy(name, SaveFile)(path)
        return reply.success, reply.message
    except (rospy.ROSException, rospy.ServiceException) as e:
        return False, f"{name}: {e}"


def main():
    rospy.init_node("run_recorder")
    out = os.path.abspath(os.path.expanduser(rospy.get_param("~out", "")))
    if not rospy.get_param("~out", ""):
        rospy.logfatal("run_recorder: ~out is not set")
        return 2
    os.makedirs(out, exist_ok=True)
    done_topic = rospy.get_param("~done_topic", "")
    idle_timeout = float(rospy.get_param("~idle_timeout", 5.0))
    settle = float(rospy.get_param("~settle", 1.0))
    startup_timeout = float(rospy.get_param("~startup_timeout", 120.0))
    save_map = bool(rospy.get_param("~save_map", False))
    map_service = rospy.get_param("~map_service", "map_server/save_map")
    expected = int(rospy.get_param("~expected_frames", 0))

    rec = Recorder(out)
    rospy.Subscriber("vo/status", VoStatus, rec.on_status, queue_size=100)
    if done_topic:
        rospy.Subscriber(done_topic, Bool, rec.on_done, queue_size=1)
    rospy.loginfo("run_recorder: recording %s into %s; the run ends on %s", rospy.resolve_name("vo/status"),
                  out, f"{rospy.resolve_name(done_topic)} or {idle_timeout:.0f} s without status" if done_topic
                  else f"{idle_timeout:.0f} s without status")

    start = time.time()
    reason = ""
    while not rospy.is_shutdown():
        time.sleep(0.1)  # wall time: the bag's clock stops when the bag ends
        with rec.lock:
            quiet = time.time() - rec.last_wall if rec.last_wall else None
            done = rec.done
        if done and (quiet is None or quiet >= settle):
            reason = "the player is done"
            break
        if quiet is not None and quiet >= idle_timeout:
            reason = f"no status for {idle_timeout:.0f} s"
            break
        if quiet is None and time.time() - start > startup_timeout:
            reason = f"no status at all in {startup_timeout:.0f} s"
            break
    if rospy.is_shutdown():
        rec.close()
        return 1
    rospy.loginfo("run_recorder: %s: saving", reason)

    results = {}
    ok, msg = call_save("vo/save_trajectory", os.path.join(out, "trajectory.txt"))
    results["trajectory"] = {"success": ok, "message": msg}
    ok, msg = call_save("vo/save_landmarks", os.path.join(out, "landmarks.pcd"))
    results["landmarks"] = {"success": ok, "message": msg}
    if save_map:
        ok, msg = call_save(map_service, os.path.join(out, "map.bt"), timeout=5.0)
        results["map"] = {"success": ok, "message": msg}
    for what, r in results.items():
        (rospy.loginfo if r["success"] else rospy.logwarn)("run_recorder: %s: %s", what, r["message"])
    rec.close()

    last = rec.last
    summary = {
        "end": reason,
        "status_messages": rec.count,
        "states": rec.states,
        "segments": sorted(rec.segments),
        "frames_processed": last.frames_processed if last else 0,
        "dropped_frames_reported": last.dropped_frames if last else 0,
        "expected_frames": expected or None,
        "dropped_percent": round(100.0 * (expected - rec.count) / expected, 2) if expected else None,
        # The back-end's counts at the last frame (all 0 when the configuration has it off).
        "backend": {name: getattr(last, name) if last else 0 for name in
                    ("backend_keyframes", "loops_found", "loops_accepted", "loops_rejected", "graph_revision")},
        "saved": results,
    }
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
    rospy.loginfo("run_recorder: %d frames (%s), %d dropped on the way; results in %s", rec.count,
                  ", ".join(f"{v} {k}" for k, v in rec.states.items() if v), summary["dropped_frames_reported"], out)
    return 0 if results["trajectory"]["success"] else 1


if __name__ == "__main__":
    sys.exit(main())
