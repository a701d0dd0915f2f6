#include "kinect_vo/staged_pipeline.h"

#include <time.h>

#include <chrono>

namespace kinect_vo {

double StagedPipeline::now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double StagedPipeline::threadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

StagedPipeline::StagedPipeline(Tracker tracker, bool drop_when_busy, PoseCallback on_pose, MapCallback on_map)
    : tracker_(std::move(tracker)),
      frontend_(tracker_.config()),
      drop_when_busy_(drop_when_busy),
      on_pose_(std::move(on_pose)),
      on_map_(std::move(on_map)) {
  frontend_.warmUp();
  frontend_thread_ = std::thread(&StagedPipeline::frontendLoop, this);
  estimator_thread_ = std::thread(&StagedPipeline::estimatorLoop, this);
  map_thread_ = std::thread(&StagedPipeline::mapLoop, this);
}

StagedPipeline::~StagedPipeline() { finish(); }

bool StagedPipeline::submit(std::int64_t index, RgbdFrame&& frame) {
  if (failed_) return false;
  PipelineItem item;
  item.index = index;
  item.arrival = now();
  item.frame = std::move(frame);
  ++submitted_;
  handOver(to_frontend_, std::move(item), dropped_frontend_);
  return !failed_;
}

void StagedPipeline::fail(const char* stage) {
  {
    std::lock_guard<std::mutex> lock(error_mutex_);
    if (error_.empty()) error_ = std::string(stage) + " stage failed: " + describeCurrentException();
  }
  failed_ = true;
  // Every hand-over wakes up: the stages before stop waiting for room, the ones after drain and end.
  to_frontend_.close();
  to_estimator_.close();
  to_map_.close();
}

std::string StagedPipeline::error() const {
  std::lock_guard<std::mutex> lock(error_mutex_);
  return error_;
}

void StagedPipeline::handOver(HandoverSlot<PipelineItem>& slot, PipelineItem&& item, std::atomic<std::int64_t>& drops) {
  if (!drop_when_busy_) {
    slot.putWait(std::move(item));
  } else if (slot.putReplace(std::move(item))) {
    ++drops;
  }
}

// Each stage's thread catches whatever escapes it (an exception leaving a thread ends the process): the
// pipeline then stops with the reason in error(), and the caller keeps what was done so far.
void StagedPipeline::frontendLoop() {
  try {
    PipelineItem item;
    while (to_frontend_.take(item)) {
      const double cpu_start = threadCpuMs();
      frontend_.process(item.frame, item.features);
      item.frontend_cpu_ms = threadCpuMs() - cpu_start;
      item.frame = RgbdFrame();  // the images are not needed downstream
      item.frontend_done = now();
      handOver(to_estimator_, std::move(item), dropped_estimator_);
    }
  } catch (...) {
    fail("front-end");
  }
  to_estimator_.close();
}

void StagedPipeline::estimatorLoop() {
  try {
    PipelineItem item;
    while (to_estimator_.take(item)) {
      const double cpu_start = threadCpuMs();
      item.tracked = tracker_.track(item.features);
      item.result = item.tracked.result;
      item.estimator_cpu_ms = threadCpuMs() - cpu_start;
      item.pose_done = now();
      ++estimated_;
      if (on_pose_) on_pose_(item);
      handOver(to_map_, std::move(item), dropped_map_);
    }
  } catch (...) {
    fail("motion");
  }
  to_map_.close();
}

void StagedPipeline::mapLoop() {
  try {
    PipelineItem item;
    while (to_map_.take(item))
      if (on_map_) on_map_(item);
  } catch (...) {
    fail("map");
  }
}

void StagedPipeline::finish() {
  if (finished_) return;
  finished_ = true;
  to_frontend_.close();  // each stage closes the next one when it has drained its input
  if (frontend_thread_.joinable()) frontend_thread_.join();
  if (estimator_thread_.joinable()) estimator_thread_.join();
  if (map_thread_.joinable()) map_thread_.join();
}

PipelineCounts StagedPipeline::counts() const {
  PipelineCounts c;
  c.submitted = submitted_;
  c.dropped_before_frontend = dropped_frontend_;
  c.dropped_before_estimator = dropped_estimator_;
  c.dropped_before_map = dropped_map_;
  c.estimated = estimated_;
  return c;
}

}  // namespace kinect_vo
