#pragma once
// kinect_vo_offline's outputs: trajectory.txt (the tracker's record, TUM format), frames.csv (one row per
// input frame), rss.csv (memory over time), summary.json, config_effective.yaml and map.bt. No ROS.

#include <string>

#include "kinect_vo/tum_dataset.h"
#include "kinect_vo/vo_config.h"
#include "map_stage.h"
#include "offline_options.h"
#include "offline_run.h"

namespace kinect_vo {
namespace offline {

/// Creates `path` and its parents; false when it is not a directory afterwards.
bool makeDirs(const std::string& path);

/// What the outputs say about the frames of the mount (for trajectory.txt's comment).
struct FrameNames {
  std::string fixed_frame = "odom", base_frame, camera_frame, mount_source;
};

/// Writes every output into opt.out and prints the one-line result. Returns the exit status: 0 done, 1 map.bt
/// not written, 3 a stage failed (the outputs hold the frames before it).
int writeOutputs(const Options& opt, const VoConfig& config, const TumDataset& dataset, const FrameNames& names,
                 const RunOutcome& run, MapStage* map_stage);

}  // namespace offline
}  // namespace kinect_vo
