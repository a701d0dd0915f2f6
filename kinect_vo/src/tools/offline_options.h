#pragma once
// kinect_vo_offline's command line: what a run is asked to do, parsed and checked. No ROS.

#include <string>

namespace kinect_vo {
namespace offline {

extern const char* const kUsage;

struct Options {
  std::string dataset, out, config, preset;
  long seed = -1;
  long max_frames = -1;
  int threads = -1;
  double realtime_hz = 0.0;
  int loops = 1;
  std::string registration = "auto";
  double map_resolution = 0.10;  // [m]
  bool map = true;
  bool sequential = false;
  long rss_every = 100;
  bool preload = false;
  bool quiet = false;
  std::string urdf;  // URDF file for the camera mount; empty: planarMountFromParams
  std::string base_frame = "base_footprint";
  std::string camera_frame;  // empty: the URDF's *rgb_optical_frame link
  std::string backend;       // "on" / "off": overrides the configuration's backend/enabled; empty: as configured
  std::string inject_stage;  // "motion" or "map": that stage throws at frame inject_frame (tests only)
  long inject_frame = -1;
};

/// Fills `o` from the arguments. False with `error` set when they are unusable ("help" for -h / --help).
bool parseArgs(int argc, char** argv, Options& o, std::string& error);

}  // namespace offline
}  // namespace kinect_vo
