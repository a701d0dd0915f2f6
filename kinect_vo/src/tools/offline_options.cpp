#include "offline_options.h"

#include <stdexcept>

namespace kinect_vo {
namespace offline {

const char* const kUsage =
    "usage: kinect_vo_offline --dataset DIR --out DIR [options]\n"
    "  --dataset DIR     TUM-format directory: associations.txt, rgb/, depth/, dataset.yaml\n"
    "  --out DIR         output directory (created): trajectory.txt, frames.csv, rss.csv, summary.json,\n"
    "                    map.bt (OctoMap of the tracked frames), all in the fixed frame odom: the base\n"
    "                    (--base-frame) starts at its origin, the first camera pose is the camera mount\n"
    "  --config YAML     configuration file (see config/*.yaml); default: the 'default' configuration\n"
    "  --preset NAME     named configuration instead of a file: default | thesis\n"
    "  --urdf FILE       the camera mount --base-frame -> --camera-frame from this URDF (e.g.\n"
    "                    launch/turtlebot2_kinect.urdf), as the graph gets it from TF; without it: a level camera\n"
    "                    planar.camera_height above the base (0 by default), so the fixed frame is z up\n"
    "  --base-frame F    the URDF's base link (default base_footprint)\n"
    "  --camera-frame F  the URDF's camera optical frame (default: its one *rgb_optical_frame link)\n"
    "  --seed N          RANSAC random seed (overrides the configuration)\n"
    "  --backend on|off  the back-end (keyframe pose graph, loop closure), overriding backend/enabled; on:\n"
    "                    trajectory.txt is the corrected trajectory (in map), trajectory_vo.txt the raw VO,\n"
    "                    and pose_graph.g2o, pose_graph_landmarks.txt, loops.csv, keyframes.txt are written;\n"
    "                    map.bt is rebuilt from the keyframes' clouds at their corrected poses. Runs inline with\n"
    "                    --sequential (deterministic), on its own lower-priority thread otherwise\n"
    "  --frames N        process at most N frames\n"
    "  --preload         decode every frame before timing starts (measures the VO alone)\n"
    "  --loops N         play the sequence N times with time running forward (a revisit, not a reset)\n"
    "  --realtime HZ     pace input like a sensor at HZ; a busy stage drops frames (default: unpaced, every\n"
    "                    frame waits for the stages, which measures throughput)\n"
    "  --threads N       OpenCV worker threads (default: all cores)\n"
    "  --map-resolution M  voxel edge of the occupancy map [m] (default 0.10)\n"
    "  --no-map          no map stage (no map.bt)\n"
    "  --sequential      one thread: each frame goes through the front-end, the estimator and the map before\n"
    "                    the next one is read (the reference the staged path must equal when nothing drops)\n"
    "  --rss-every N     record the resident memory every N estimated frames in rss.csv (default 100)\n"
    "  --registration M  auto (default): depth not registered to colour is registered with dataset.yaml's\n"
    "                    depth_to_rgb or a mapping estimated from the frames; off: treat it as registered\n"
    "  --quiet           no progress bar\n"
    "  --inject-failure STAGE:N  for tests of the failure path: the motion or map stage throws at frame N\n"
    "                    (the run then stops, writes what it has and exits 3 with the reason)\n"
    "exit status: 0 done, 1 map.bt not written, 2 unusable arguments or dataset, 3 a stage failed (outputs\n"
    "hold the frames before the failure; summary.json's \"error\" says why)\n";

bool parseArgs(int argc, char** argv, Options& o, std::string& error) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& into) {
      if (i + 1 >= argc) {
        error = a + " needs a value";
        return false;
      }
      into = argv[++i];
      return true;
    };
    std::string v;
    try {
      if (a == "--dataset") {
        if (!value(o.dataset)) return false;
      } else if (a == "--out") {
        if (!value(o.out)) return false;
      } else if (a == "--config") {
        if (!value(o.config)) return false;
      } else if (a == "--preset") {
        if (!value(o.preset)) return false;
      } else if (a == "--urdf") {
        if (!value(o.urdf)) return false;
      } else if (a == "--base-frame") {
        if (!value(o.base_frame)) return false;
      } else if (a == "--camera-frame") {
        if (!value(o.camera_frame)) return false;
      } else if (a == "--backend") {
        if (!value(o.backend)) return false;
        if (o.backend != "on" && o.backend != "off") {
          error = "--backend takes on or off";
          return false;
        }
      } else if (a == "--seed") {
        if (!value(v)) return false;
        o.seed = std::stol(v);
      } else if (a == "--frames") {
        if (!value(v)) return false;
        o.max_frames = std::stol(v);
        if (o.max_frames < 1) {
          error = "--frames takes a count >= 1";
          return false;
        }
      } else if (a == "--inject-failure") {
        if (!value(v)) return false;
        const std::size_t colon = v.find(':');
        o.inject_stage = v.substr(0, colon);
        if (colon == std::string::npos || (o.inject_stage != "motion" && o.inject_stage != "map")) {
          error = "--inject-failure takes motion:N or map:N";
          return false;
        }
        o.inject_frame = std::stol(v.substr(colon + 1));
      } else if (a == "--threads") {
        if (!value(v)) return false;
        o.threads = std::stoi(v);
      } else if (a == "--loops") {
        if (!value(v)) return false;
        o.loops = std::stoi(v);
        if (o.loops < 1 || o.loops > 100000) {
          error = "--loops takes a count 1 .. 100000";
          return false;
        }
      } else if (a == "--realtime") {
        if (!value(v)) return false;
        o.realtime_hz = std::stod(v);
        if (!(o.realtime_hz > 0.0 && o.realtime_hz <= 1000.0)) {
          error = "--realtime takes a rate in Hz (0 < rate <= 1000)";
          return false;
        }
      } else if (a == "--registration") {
        if (!value(o.registration)) return false;
        if (o.registration != "auto" && o.registration != "off") {
          error = "--registration takes auto or off";
          return false;
        }
      } else if (a == "--map-resolution") {
        if (!value(v)) return false;
        o.map_resolution = std::stod(v);
        if (!(o.map_resolution >= 0.01 && o.map_resolution <= 10.0)) {
          error = "--map-resolution takes a voxel edge in metres (0.01 .. 10)";
          return false;
        }
      } else if (a == "--rss-every") {
        if (!value(v)) return false;
        o.rss_every = std::stol(v);
        if (o.rss_every < 1) {
          error = "--rss-every takes a count >= 1";
          return false;
        }
      } else if (a == "--no-map")
        o.map = false;
      else if (a == "--sequential")
        o.sequential = true;
      else if (a == "--preload")
        o.preload = true;
      else if (a == "--quiet")
        o.quiet = true;
      else if (a == "-h" || a == "--help") {
        error = "help";
        return false;
      } else {
        error = "unknown option " + a;
        return false;
      }
    } catch (const std::exception&) {
      error = a + " needs a number, got '" + v + "'";
      return false;
    }
  }
  if (o.dataset.empty() || o.out.empty()) {
    error = "--dataset and --out are required";
    return false;
  }
  if (!o.config.empty() && !o.preset.empty()) {
    error = "--config and --preset exclude each other (a config file can say base: NAME)";
    return false;
  }
  if (o.sequential && o.realtime_hz > 0.0) {
    error = "--sequential and --realtime exclude each other (one thread cannot drop frames)";
    return false;
  }
  if (o.urdf.empty() && !o.camera_frame.empty()) {
    error = "--camera-frame names a link of --urdf: give the URDF too";
    return false;
  }
  return true;
}

}  // namespace offline
}  // namespace kinect_vo
