#!/usr/bin/env python3
"""A short simulated TurtleBot run meets the control experiments' tolerances (test/sim/): the scenario is rendered
(cached in the temp dir), run through robot.launch with the stand-in Kinect and kobuki_sim following the same
trajectory (test/sim/sim_robot.launch, launched into this rostest's master), and evaluated against the exact ground
truth. Tolerances (private parameters, any subset): max_drift_m, max_drift_deg (static: deviation from the start
pose at any time of the run), max_heading_error_per_turn_deg (rotation), max_end_error_m (translation: where the
base ends vs where it truly ends). The gyro odometry is checked to follow the same motion (max_odometry_end_error_m,
max_odometry_heading_error_deg), which shows the simulator was in step with the camera. Every colour/depth pair
the driver published must be of one frame (the recorder tells both images apart). colour_lag_ms, depth_lag_ms
(double [ms], 0) make the stand-in hand over that stream's frames up to that much late, as a loaded host does
(KINECT_STANDIN_COLOUR_LAG_MS, KINECT_STANDIN_DEPTH_LAG_MS)."""
import json
import math
import os
import shutil
import sys
import tempfile
import unittest

import rospy
import rostest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "sim"))
import render_scenario  # noqa: E402
import run_experiments  # noqa: E402
import sim_evaluate  # noqa: E402


def limit(name):
    value = rospy.get_param("~" + name, None)
    return None if value is None else float(value)


class SimulatedRun(unittest.TestCase):
    def test_control_experiment(self):
        scenario = rospy.get_param("~scenario")
        cache = os.path.join(tempfile.gettempdir(), "kinect_vo_sim_cache", scenario + "_short")
        info = render_scenario.write_tum(cache, scenario, True, seed=1, log=rospy.loginfo)
        run = tempfile.mkdtemp(prefix=f"sim_{scenario}_")
        # Inherited by roslaunch and so by the stand-in in the nodelet manager.
        os.environ["KINECT_STANDIN_COLOUR_LAG_MS"] = f"{limit('colour_lag_ms') or 0.0:g}"
        os.environ["KINECT_STANDIN_DEPTH_LAG_MS"] = f"{limit('depth_lag_ms') or 0.0:g}"
        try:
            code = run_experiments.run_scenario(cache, run, timeout_s=90.0, log=rospy.loginfo)
            with open(os.path.join(run, "roslaunch.log")) as f:
                launch_log = f.read()[-3000:]
            self.assertEqual(code, 0, f"sim_robot.launch failed ({code}):\n{launch_log}")
            r = sim_evaluate.evaluate_run(cache, run, with_plots=False)
            rospy.loginfo(f"sim {scenario}: " + json.dumps({k: r.get(k) for k in ("sync", "vo", "odometry",
                                                                                   "vo_status")}, default=float))
            self.assertNotIn("error", r, r.get("error"))
            sync = r["sync"]
            lead_in_frames = int(info["lead_in_s"] * info["fps"])
            # kobuki_sim follows the script from time 0: late, and the base skips the start of the motion.
            self.assertLess(sync["origin_sent_after_s"], info["lead_in_s"] - 0.1,
                            "time 0 went out after the robot began to move: the recorder fell behind the frames")
            self.assertIsNotNone(sync["first_vo_frame"], "the VO processed no frame")
            self.assertLess(sync["first_vo_frame"], lead_in_frames - 15,
                            "the VO started after the robot began to move: the graph came up too late")
            # How many frames the VO keeps up with depends on the machine's load; that is not tested here, only
            # that there are poses to measure the motion with.
            self.assertGreaterEqual(r["vo"].get("poses", 0), 10, "the VO published almost no pose in the run")
            # Colour and depth of two moments give the VO wrong 3D points; in a turn that once cost 19.5 deg.
            self.assertGreaterEqual(sync.get("pairs_checked") or 0, 10, "almost no colour/depth pair was checked")
            self.assertEqual(sync["pairs_mispaired"], 0,
                             f"{sync['pairs_mispaired']} of {sync['pairs_checked']} colour/depth pairs are of "
                             f"different frames (colour, depth): {sync['mispaired_examples']}")
            tracked = sum(v for k, v in r["vo_status"].items() if k in ("TRACKING", "STATIC", "RECOVERED"))
            self.assertGreaterEqual(tracked, 0.95 * sync["vo_frames"], f"states {r['vo_status']}")
            vo, odom = r["vo"], r["odometry"]
            for key in ("end_translation_error_m", "max_translation_deviation_m"):
                self.assertTrue(math.isfinite(vo[key]) and math.isfinite(odom[key]))
            checks = []
            if limit("max_drift_m") is not None:
                checks.append(("VO drift [m]", vo["max_translation_deviation_m"], limit("max_drift_m")))
            if limit("max_drift_deg") is not None:
                checks.append(("VO drift [deg]", vo["max_rotation_deviation_deg"], limit("max_drift_deg")))
            if limit("max_heading_error_per_turn_deg") is not None:
                self.assertIn("heading_error_per_turn_deg", vo, "the true motion has no full turn")
                checks.append(("VO heading error per turn [deg]", vo["heading_error_per_turn_deg"],
                               limit("max_heading_error_per_turn_deg")))
            if limit("max_end_error_m") is not None:
                checks.append(("VO end error [m]", vo["end_translation_error_m"], limit("max_end_error_m")))
            if limit("max_odometry_end_error_m") is not None:
                checks.append(("gyro odometry end error [m]", odom["end_translation_error_m"],
                               limit("max_odometry_end_error_m")))
            if limit("max_odometry_heading_error_deg") is not None:
                checks.append(("gyro odometry heading error [deg]", odom["heading_error_deg"],
                               limit("max_odometry_heading_error_deg")))
            self.assertTrue(checks, "no tolerance given")
            for what, value, bound in checks:
                rospy.loginfo(f"sim {scenario}: {what} {value:.5f} (limit {bound})")
            for what, value, bound in checks:
                self.assertLess(value, bound, f"{what} {value:.5f} >= {bound}")
        finally:
            shutil.rmtree(run, ignore_errors=True)


if __name__ == "__main__":
    rospy.init_node("sim_check")
    rostest.rosrun("kinect_vo_bringup", "sim_check", SimulatedRun)
