#pragma once
// kinect_vo_offline's run: the dataset's frames through the front-end, the tracker and the map stage, in one
// thread (--sequential) or in the staged pipeline, recording what happened to every frame. No ROS.

#include <cstdint>
#include <string>
#include <vector>

#include "kinect_vo/backend.h"
#include "kinect_vo/staged_pipeline.h"
#include "kinect_vo/tracker.h"
#include "kinect_vo/tum_dataset.h"
#include "map_stage.h"
#include "offline_options.h"

namespace kinect_vo {
namespace offline {

/// What happened to one input frame.
struct FrameRecord {
  enum Kind { kPending, kSkipped, kEstimated } kind = kPending;
  double stamp = 0.0;
  std::string error;
  FrameResult result;
  double latency_ms = 0.0;
  double map_ms = 0.0;  // the map stage's insertion [ms]; 0 when the frame did not enter the map
  double cpu_frontend_ms = 0.0, cpu_estimator_ms = 0.0, cpu_map_ms = 0.0;  // thread CPU time [ms]
};

/// Resident memory at one moment of the run.
struct RssSample {
  std::int64_t frame;
  double wall_s, rss_mb;
  std::size_t landmarks, map_poses;
  bool finished;  // taken after the stages stopped (their buffers and the preloaded frames may be gone)
};

struct RunOutcome {
  std::vector<FrameRecord> records;  // one per input frame (loops included)
  std::vector<double> load_ms;       // decoding time per input frame [ms]
  std::vector<RssSample> rss;
  std::string error;  // empty, or "stopped: <why>" when a stage failed
  double wall_s = 0.0;
  PipelineCounts counts;  // zero in sequential mode
  std::size_t landmarks = 0, map_poses = 0;
  std::vector<TumPose> trajectory;  // the tracker's record (fixed_T_camera)
  std::uint64_t trajectory_dropped = 0;
  // The back-end (when the configuration has it on), after it drained its queue.
  bool backend = false;
  std::vector<TumPose> corrected_trajectory;  // the record re-expressed at the corrected keyframes (map_T_camera)
  BackendSnapshot backend_snapshot;
  BackendStatus backend_status;
  std::vector<LoopRecord> loops;
  std::string pose_graph_g2o, landmark_references;
  double backend_finish_s = 0.0;  // waiting for the back-end's queue at the end [s]
};

/// Resident memory now [MB].
double currentRssMb();

/// Runs the frames of `dataset` (per the options: frames, loops, preload, pacing, sequential or staged)
/// through `tracker` and `map_stage` (may be null: no map). Never throws: a failing stage ends the run with
/// its reason in RunOutcome::error and what was done so far.
RunOutcome run(const Options& opt, const TumDataset& dataset, Tracker tracker, MapStage* map_stage);

}  // namespace offline
}  // namespace kinect_vo
