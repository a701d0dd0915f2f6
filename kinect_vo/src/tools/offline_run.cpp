#include "offline_run.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace kinect_vo {
namespace offline {

namespace {

using Clock = std::chrono::steady_clock;

void progressBar(std::size_t done, std::size_t total, double fps, int lost) {
  const int width = 30;
  const int filled = total ? static_cast<int>(width * done / total) : width;
  std::fprintf(stderr, "\r[%s%s] %zu/%zu  %.1f fps  lost %d ", std::string(filled, '#').c_str(),
               std::string(width - filled, ' ').c_str(), done, total, fps, lost);
  std::fflush(stderr);
}

}  // namespace

double currentRssMb() {
  // /proc/self/statm's second field is in pages.
  std::ifstream statm("/proc/self/statm");
  long size_pages = 0, resident_pages = 0;
  if (!(statm >> size_pages >> resident_pages)) return 0.0;
  return resident_pages * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

RunOutcome run(const Options& opt, const TumDataset& dataset, Tracker tracker, MapStage* map_stage) {
  RunOutcome out;
  const std::size_t per_loop =
      opt.max_frames >= 0 ? std::min<std::size_t>(opt.max_frames, dataset.size()) : dataset.size();
  const std::size_t total = per_loop * static_cast<std::size_t>(opt.loops);
  // Each loop continues the clock: stamps shift by the sequence's span plus one frame period, so the
  // estimator sees the camera come back to where it started, not a time jump.
  const double first_stamp = dataset.entries()[0].rgb_stamp, last_stamp = dataset.entries()[per_loop - 1].rgb_stamp;
  const double loop_span =
      per_loop > 1 ? (last_stamp - first_stamp) * static_cast<double>(per_loop) / (per_loop - 1) : 1.0 / 30.0;
  const bool show_progress = !opt.quiet && ::isatty(STDERR_FILENO);

  // Preloading separates decoding from the VO's own cost.
  std::vector<RgbdFrame> preloaded;
  std::vector<std::string> preload_errors;
  out.load_ms.assign(total, 0.0);
  if (opt.preload) {
    preloaded.resize(per_loop);
    preload_errors.resize(per_loop);
    for (std::size_t i = 0; i < per_loop; ++i) {
      const Clock::time_point t = Clock::now();
      preload_errors[i] = dataset.load(i, preloaded[i]);
      out.load_ms[i] = std::chrono::duration<double, std::milli>(Clock::now() - t).count();
    }
  }

  // What happened to each input frame; filled by the grab loop and the motion stage's callback.
  out.records.resize(total);
  std::mutex records_mutex;
  std::atomic<int> estimated_count{0}, lost_count{0};
  Clock::time_point run_start = Clock::now();

  // The motion stage's result for frame `index` (motion thread, or the caller's with --sequential).
  auto on_pose = [&](std::int64_t index, const TrackedFrame& tracked, double latency_ms, double cpu_frontend_ms,
                     double cpu_estimator_ms, const LandmarkMap& landmarks) {
    if (opt.inject_stage == "motion" && index == opt.inject_frame)
      throw std::runtime_error("injected failure at frame " + std::to_string(index));
    std::lock_guard<std::mutex> lock(records_mutex);
    FrameRecord& rec = out.records[index];
    rec.kind = FrameRecord::kEstimated;
    rec.result = tracked.result;
    rec.latency_ms = latency_ms;
    rec.cpu_frontend_ms = cpu_frontend_ms;
    rec.cpu_estimator_ms = cpu_estimator_ms;
    const int estimated = ++estimated_count;
    if (tracked.result.state == TrackingState::kLost) ++lost_count;
    if ((estimated - 1) % opt.rss_every == 0)
      out.rss.push_back({index, std::chrono::duration<double>(Clock::now() - run_start).count(), currentRssMb(),
                         landmarks.landmarkCount(), landmarks.poseCount(), false});
  };
  // The map stage (map thread, or the caller's with --sequential): only it touches map_stage until finish().
  auto on_map = [&](std::int64_t index, const TrackedFrame& tracked, const cv::Mat& cloud) {
    if (opt.inject_stage == "map" && index == opt.inject_frame)
      throw std::runtime_error("injected failure at frame " + std::to_string(index));
    if (map_stage && tracked.keyframe) map_stage->addKeyframeCloud(tracked.keyframe_id, tracked.stamp, cloud);
    if (!map_stage || !map_stage->add(tracked.result, tracked.fixed_T_camera, cloud)) return;
    std::lock_guard<std::mutex> lock(records_mutex);
    out.records[index].map_ms = map_stage->lastInsertMs();
    out.records[index].cpu_map_ms = map_stage->lastInsertCpuMs();
  };

  const bool paced = opt.realtime_hz > 0.0;
  std::unique_ptr<FeatureFrontend> sequential_frontend;
  std::unique_ptr<StagedPipeline> pipeline;
  if (opt.sequential) {
    sequential_frontend = std::make_unique<FeatureFrontend>(tracker.config());
  } else {
    // The callbacks run only after a submit(), i.e. once `pipeline` is set.
    pipeline = std::make_unique<StagedPipeline>(
        std::move(tracker), /*drop_when_busy=*/paced,
        [&](const PipelineItem& item) {
          on_pose(item.index, item.tracked, (item.pose_done - item.arrival) * 1000.0, item.frontend_cpu_ms,
                  item.estimator_cpu_ms, pipeline->estimator().map());
        },
        [&](const PipelineItem& item) { on_map(item.index, item.tracked, item.features.cloud); });
  }

  RgbdFrame frame;
  FrameFeatures features;
  std::string error;
  run_start = Clock::now();
  // Whatever a stage throws stops the run but not the outputs: the frames before it are written.
  try {
    for (std::size_t i = 0; i < total; ++i) {
      if (paced) {
        // The sensor's clock: frame i is due at i / rate after the start, whatever the stages are doing.
        std::this_thread::sleep_until(run_start + std::chrono::duration_cast<Clock::duration>(
                                                      std::chrono::duration<double>(i / opt.realtime_hz)));
      }
      const Clock::time_point load_start = Clock::now();
      const std::size_t source = i % per_loop;
      if (opt.preload) {
        error = preload_errors[source];
        if (opt.loops > 1)
          frame = preloaded[source];  // shares the pixels; nothing downstream writes them
        else
          frame = std::move(preloaded[source]);  // free the preloaded copy as we go
      } else {
        error = dataset.load(source, frame);
        out.load_ms[i] = std::chrono::duration<double, std::milli>(Clock::now() - load_start).count();
      }
      const double stamp = dataset.entries()[source].rgb_stamp + static_cast<double>(i / per_loop) * loop_span;
      frame.stamp = stamp;
      {
        std::lock_guard<std::mutex> lock(records_mutex);
        out.records[i].stamp = stamp;
        if (!error.empty()) {
          out.records[i].kind = FrameRecord::kSkipped;
          out.records[i].error = error;
        }
      }
      if (!error.empty()) {
        // An unreadable frame has no pose of its own; it is recorded and skipped.
        if (!opt.quiet)
          std::cerr << (show_progress ? "\n" : "") << "kinect_vo_offline: frame " << i << ": " << error << "\n";
        continue;
      }
      if (sequential_frontend) {
        // One thread does both halves: its CPU time is the front-end's and the estimator's together.
        const double arrival = StagedPipeline::now();
        const double cpu_start = StagedPipeline::threadCpuMs();
        sequential_frontend->process(frame, features);
        const TrackedFrame tracked = tracker.track(features);
        on_pose(static_cast<std::int64_t>(i), tracked, (StagedPipeline::now() - arrival) * 1000.0,
                StagedPipeline::threadCpuMs() - cpu_start, 0.0, tracker.map());
        on_map(static_cast<std::int64_t>(i), tracked, features.cloud);
      } else if (!pipeline->submit(static_cast<std::int64_t>(i), std::move(frame))) {
        break;  // a stage failed: its reason is in pipeline->error()
      }
      frame = RgbdFrame();
      if (show_progress && (i % 5 == 0 || i + 1 == total)) {
        const double elapsed = std::chrono::duration<double>(Clock::now() - run_start).count();
        progressBar(i + 1, total, elapsed > 0 ? estimated_count / elapsed : 0.0, lost_count);
      }
    }
  } catch (...) {
    out.error = "stopped: " + describeCurrentException();
  }
  if (pipeline) {
    pipeline->finish();
    if (out.error.empty() && !pipeline->error().empty()) out.error = "stopped: " + pipeline->error();
  }
  if (show_progress) std::fprintf(stderr, "\n");
  if (!out.error.empty()) std::cerr << "kinect_vo_offline: " << out.error << "\n";
  out.wall_s = std::chrono::duration<double>(Clock::now() - run_start).count();
  Tracker& used = pipeline ? pipeline->tracker() : tracker;
  if (used.backend()) {
    const Clock::time_point finish_start = Clock::now();
    used.finishBackend();
    out.backend_finish_s = std::chrono::duration<double>(Clock::now() - finish_start).count();
    out.backend = true;
    out.backend_snapshot = used.backend()->snapshot();
    out.backend_status = used.backend()->status();
    out.loops = used.backend()->loops();
    out.pose_graph_g2o = used.backend()->poseGraphG2o();
    out.landmark_references = used.backend()->landmarkReferences();
  }
  const std::vector<TumPose> corrected = used.correctedTrajectoryPoses();
  if (pipeline) out.counts = pipeline->counts();
  out.landmarks = used.map().landmarkCount();
  out.map_poses = used.map().poseCount();
  // Only frames that completed the motion stage: a stage that failed on a frame after the tracker recorded it
  // leaves that frame out, as frames.csv does. Record and records are in the same (frame) order.
  std::size_t next = 0, k = 0;
  for (const TumPose& pose : used.trajectory()) {
    while (next < out.records.size() &&
           !(out.records[next].kind == FrameRecord::kEstimated && out.records[next].stamp == pose.stamp))
      ++next;
    if (next == out.records.size()) break;
    out.trajectory.push_back(pose);
    if (out.backend && k < corrected.size()) out.corrected_trajectory.push_back(corrected[k]);
    ++next;
    ++k;
  }
  out.trajectory_dropped = used.trajectoryDropped();
  out.rss.push_back(
      {static_cast<std::int64_t>(total) - 1, out.wall_s, currentRssMb(), out.landmarks, out.map_poses, true});
  return out;
}

}  // namespace offline
}  // namespace kinect_vo
