#include "kinect_vo/tracking_types.h"

#include <exception>

namespace kinect_vo {

const char* toString(TrackingState state) {
  switch (state) {
    case TrackingState::kTracking:
      return "TRACKING";
    case TrackingState::kStatic:
      return "STATIC";
    case TrackingState::kLost:
      return "LOST";
    case TrackingState::kRecovered:
      return "RECOVERED";
    case TrackingState::kRejected:
      return "REJECTED";
  }
  return "UNKNOWN";
}

const char* stageName(int stage) {
  static const char* const kNames[kStageCount] = {"mask",        "clahe", "cloud",  "features",
                                                  "local_model", "match", "ransac", "integrate"};
  return stage >= 0 && stage < kStageCount ? kNames[stage] : "unknown";
}

std::string describeCurrentException() {
  try {
    const std::exception_ptr current = std::current_exception();
    if (current) std::rethrow_exception(current);
  } catch (const std::exception& ex) {
    return ex.what();
  } catch (...) {
  }
  return "unknown exception";
}

}  // namespace kinect_vo
