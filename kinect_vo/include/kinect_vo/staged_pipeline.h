#pragma once
// The thesis's concurrency (METHOD.md 11.8): grab -> filter + features -> motion -> map, each stage in its
// own thread, handing over through single-slot buffers. A stage that is still busy when the next item comes
// makes the stale item be dropped (paced mode) instead of queueing it; unpaced mode waits instead, to
// measure throughput. No ROS.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/handover_slot.h"
#include "kinect_vo/pose_estimator.h"
#include "kinect_vo/rgbd_frame.h"
#include "kinect_vo/tracker.h"
#include "kinect_vo/tracking_types.h"

namespace kinect_vo {

/// One frame travelling through the stages.
struct PipelineItem {
  std::int64_t index = -1;     ///< position in the input sequence
  double arrival = 0.0;        ///< when the grabber handed it in [s, steady clock]
  RgbdFrame frame;             ///< stage 1 -> 2
  FrameFeatures features;      ///< stage 2 -> 3 -> 4
  FrameResult result;          ///< stage 3 -> 4 (the estimator's, as tracked.result)
  TrackedFrame tracked;        ///< stage 3 -> 4: the tracker's output (poses in the fixed frame)
  double frontend_done = 0.0;  ///< [s, steady clock]
  double pose_done = 0.0;      ///< [s, steady clock]
  /// CPU time the front-end / the estimator thread spent on this frame [ms]: unlike the wall-clock stage
  /// times it does not grow when other processes take the cores, so it shows the work itself.
  double frontend_cpu_ms = 0.0;
  double estimator_cpu_ms = 0.0;
};

/// Counts of what the pipeline did [-].
struct PipelineCounts {
  std::int64_t submitted = 0;
  std::int64_t dropped_before_frontend = 0;
  std::int64_t dropped_before_estimator = 0;
  std::int64_t dropped_before_map = 0;  ///< pose computed, map stage skipped it
  std::int64_t estimated = 0;
};

class StagedPipeline {
 public:
  /// Called in the motion thread for every estimated frame, in order (`item.result` filled).
  using PoseCallback = std::function<void(const PipelineItem& item)>;
  /// Called in the map thread for estimated frames the map stage gets to (some may be dropped).
  using MapCallback = std::function<void(const PipelineItem& item)>;

  /// `drop_when_busy`: paced mode (a busy stage drops stale input); false: every hand-over waits.
  /// Warms the front-end up (FeatureFrontend::warmUp) before the threads start (no first-frame spike).
  /// The motion stage drives `tracker` (its mount and parameters as the caller set them).
  StagedPipeline(Tracker tracker, bool drop_when_busy, PoseCallback on_pose, MapCallback on_map);
  /// A tracker with `config`, default parameters and no mount (planarMountFromParams(config.planar)).
  StagedPipeline(const VoConfig& config, bool drop_when_busy, PoseCallback on_pose, MapCallback on_map)
      : StagedPipeline(Tracker(config), drop_when_busy, std::move(on_pose), std::move(on_map)) {}
  ~StagedPipeline();  // finish() then join

  /// Hands a frame to stage 2 (from the caller's thread, stage 1). Thread-compatible with itself only.
  /// Returns false once a stage has failed (see error()): the frame is not processed.
  bool submit(std::int64_t index, RgbdFrame&& frame);
  /// Empty while every stage runs; else the first exception that escaped a stage (or its callback), e.g.
  /// "motion stage failed: ...". The failed pipeline stops: the other stages drain and end.
  std::string error() const;
  /// Lets every stage finish what it holds and joins the threads. Idempotent.
  void finish();

  PipelineCounts counts() const;
  /// The motion stage's tracker and its estimator (map, pose, record); read them only after finish() or in the
  /// pose callback.
  const Tracker& tracker() const { return tracker_; }
  /// The same, to change (Tracker::finishBackend): only after finish().
  Tracker& tracker() { return tracker_; }
  const PoseEstimator& estimator() const { return tracker_.estimator(); }
  /// Seconds on the pipeline's steady clock (same origin as PipelineItem's times).
  static double now();
  /// CPU time the calling thread has used [ms] (CLOCK_THREAD_CPUTIME_ID).
  static double threadCpuMs();

 private:
  // Paced: replace a waiting item (counting the drop); unpaced: wait for the slot.
  void handOver(HandoverSlot<PipelineItem>& slot, PipelineItem&& item, std::atomic<std::int64_t>& drops);
  void frontendLoop();
  void estimatorLoop();
  void mapLoop();
  // Records the exception being handled as the pipeline's error and wakes every stage to stop.
  void fail(const char* stage);

  Tracker tracker_;
  FeatureFrontend frontend_;
  const bool drop_when_busy_;
  PoseCallback on_pose_;
  MapCallback on_map_;
  HandoverSlot<PipelineItem> to_frontend_, to_estimator_, to_map_;
  std::atomic<std::int64_t> submitted_{0}, dropped_frontend_{0}, dropped_estimator_{0}, dropped_map_{0}, estimated_{0};
  std::thread frontend_thread_, estimator_thread_, map_thread_;
  bool finished_ = false;
  std::atomic<bool> failed_{false};
  mutable std::mutex error_mutex_;
  std::string error_;
};

}  // namespace kinect_vo
