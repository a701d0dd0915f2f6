// kinect_vo_offline: runs the visual odometry over a TUM-format RGB-D directory without ROS and writes
// trajectory.txt (TUM format), frames.csv (one row per frame), rss.csv (memory over time), summary.json and the
// occupancy map map.bt (octomap_sink's core, no ROS) into the output directory; with the back-end (--backend on
// or backend/enabled) trajectory.txt is corrected and the raw VO goes to trajectory_vo.txt, beside the pose graph
// (pose_graph.g2o, pose_graph_landmarks.txt), loops.csv and keyframes.txt. Poses and map are in the fixed
// frame of the graph (tracker.h): the base starts at its origin, the first camera pose is the camera mount
// (--urdf, or a level camera at planar.camera_height without one).
//
// offline_options: the command line; offline_run: the frames through front-end, tracker and map;
// offline_outputs: the files.

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "kinect_vo/tracker.h"
#include "kinect_vo/tum_dataset.h"
#include "kinect_vo/urdf_mount.h"
#include "map_stage.h"
#include "offline_options.h"
#include "offline_outputs.h"
#include "offline_run.h"

int main(int argc, char** argv) {
  using namespace kinect_vo;
  offline::Options opt;
  std::string error;
  if (!offline::parseArgs(argc, argv, opt, error)) {
    if (error == "help") {
      std::cout << offline::kUsage;
      return 0;
    }
    std::cerr << "kinect_vo_offline: " << error << "\n" << offline::kUsage;
    return 2;
  }
  if (opt.threads > 0) cv::setNumThreads(opt.threads);

  VoConfig config = VoConfig::defaults();
  if (!opt.preset.empty() && !VoConfig::byName(opt.preset, config)) {
    std::cerr << "kinect_vo_offline: unknown preset '" << opt.preset << "' (default, thesis)\n";
    return 2;
  }
  if (!opt.config.empty()) {
    error = loadVoConfig(opt.config, config);
    if (!error.empty()) {
      std::cerr << "kinect_vo_offline: " << error << "\n";
      return 2;
    }
  }
  if (opt.seed >= 0) config.ransac.seed = static_cast<std::uint32_t>(opt.seed);
  if (!opt.backend.empty()) config.backend.enabled = opt.backend == "on";

  // The mount as the graph gets it from TF, or the same fallback the graph uses without one.
  offline::FrameNames names;
  names.base_frame = opt.base_frame;
  Eigen::Isometry3d mount = planarMountFromParams(config.planar);
  names.camera_frame = "camera_rgb_optical_frame";
  names.mount_source = "planar.camera_height / camera_pitch_deg (no --urdf)";
  if (!opt.urdf.empty()) {
    std::string camera_frame = opt.camera_frame;
    error = cameraMountFromUrdf(opt.urdf, opt.base_frame, camera_frame, mount);
    if (!error.empty()) {
      std::cerr << "kinect_vo_offline: --urdf: " << error << "\n";
      return 2;
    }
    names.camera_frame = camera_frame;
    names.mount_source = "the URDF";
  }

  TumDataset dataset;
  error = dataset.open(opt.dataset, opt.registration == "off" ? RegistrationMode::kOff : RegistrationMode::kAuto);
  if (!error.empty()) {
    std::cerr << "kinect_vo_offline: " << error << "\n";
    return 2;
  }
  if (!dataset.registrationNote().empty() && !opt.quiet)
    std::cerr << "kinect_vo_offline: " << dataset.registrationNote() << "\n";
  if (dataset.skippedLines() > 0)
    std::cerr << "kinect_vo_offline: skipped " << dataset.skippedLines()
              << " malformed lines in associations.txt (first: " << dataset.firstSkipReason() << ")\n";
  if (!offline::makeDirs(opt.out)) {
    std::cerr << "kinect_vo_offline: cannot create output directory '" << opt.out << "': " << std::strerror(errno)
              << "\n";
    return 2;
  }
  if (!std::ofstream(opt.out + "/trajectory.txt") || !std::ofstream(opt.out + "/frames.csv")) {
    std::cerr << "kinect_vo_offline: cannot write into '" << opt.out << "'\n";
    return 2;
  }

  std::unique_ptr<MapStage> map_stage;
  if (opt.map) {
    octomap_sink::MapParams map_params;
    map_params.resolution = opt.map_resolution;
    map_stage = std::make_unique<MapStage>(map_params);
    // With the back-end the map is rebuilt at the end from per-keyframe clouds at the corrected poses.
    if (config.backend.enabled)
      map_stage->keepKeyframeClouds(config.backend.cloud_voxel, config.backend.cloud_max_points);
  }

  TrackerParams params;
  params.fixed_frame = names.fixed_frame;
  params.restart_when_stamps_go_back = false;  // the dataset's order is the truth (see TrackerParams)
  // --sequential is deterministic: the back-end processes each keyframe inside track().
  params.backend_inline = opt.sequential;
  params.default_vocabulary_file = std::string(KINECT_VO_CONFIG_DIR) + "/loop_vocabulary.voc";
  // The record keeps every frame of the run (the graph's cap guards a node that runs for days).
  const std::size_t frames = dataset.size() * static_cast<std::size_t>(opt.loops);
  params.trajectory_max_poses =
      static_cast<int>(std::min<std::size_t>(std::max<std::size_t>(frames, 1000000), 1u << 30));
  const bool quiet = opt.quiet;
  Tracker tracker(config, params, [quiet](Tracker::Severity severity, const std::string& text) {
    if (severity != Tracker::Severity::kInfo || !quiet) std::cerr << "kinect_vo_offline: " << text << "\n";
  });
  tracker.setMount(mount, names.camera_frame);

  const offline::RunOutcome outcome = offline::run(opt, dataset, std::move(tracker), map_stage.get());
  return offline::writeOutputs(opt, config, dataset, names, outcome, map_stage.get());
}
