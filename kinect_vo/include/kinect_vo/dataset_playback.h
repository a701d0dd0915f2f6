#pragma once
// The DatasetPlayer's order of play, without ROS: which frame comes next, with which stamp, and which base
// odometry poses (odometry.txt) are due before it. Loops keep time running forward: each pass starts one frame
// period after the previous one ended, so stamps only ever increase (a revisit, not a reset).

#include <string>
#include <vector>

#include "kinect_vo/tum_dataset.h"

namespace kinect_vo {

struct PlaybackOptions {
  int start = 0;              ///< first frame index [-]
  int end = -1;               ///< one past the last frame index; -1: to the end [-]
  bool loop = false;          ///< start over at the end
  int loop_count = 0;         ///< passes with loop; 0: without end [-]
  double stamp_offset = 0.0;  ///< added to every stamp [s]
  bool preload = false;       ///< decode every frame in open()
  double rate = 30.0;         ///< [Hz] frame rate of a one-frame dataset (its pass length is one period)
};

class DatasetPlayback {
 public:
  /// One frame in play order. `frame` points into the playback (valid until the next next()); when `error` is
  /// not empty the frame could not be read and is to be skipped.
  struct Item {
    int index = 0;       ///< frame index in the dataset [-]
    int pass = 0;        ///< 0 on the first pass [-]
    double stamp = 0.0;  ///< dataset stamp + passes + offset [s]
    const RgbdFrame* frame = nullptr;
    std::string error;
    std::vector<BaseOdometry> odometry;  ///< base poses due up to this frame, stamps shifted like the frame's
  };

  /// Opens `dir` (and its odometry.txt when there is one); the reason when it cannot. `notes` says what was
  /// skipped on the way (malformed lines, unreadable preloaded frames), one per line.
  std::string open(const std::string& dir, const PlaybackOptions& options, std::string& notes);
  /// The next frame; false when playback is over.
  bool next(Item& item);

  double firstStamp() const;  ///< stamp of the first frame played [s]
  int first() const { return first_; }
  int last() const { return last_; }  ///< one past the last frame index
  std::size_t odometryCount() const { return odometry_.size(); }
  int passes() const { return passes_; }  ///< passes begun [-]

 private:
  TumDataset dataset_;
  PlaybackOptions options_;
  std::vector<BaseOdometry> odometry_;
  std::vector<RgbdFrame> preloaded_;
  std::vector<std::string> preload_errors_;
  RgbdFrame frame_;
  int first_ = 0, last_ = 0, next_index_ = 0, pass_ = 0, passes_ = 0;
  std::size_t next_odometry_ = 0;
  double pass_length_ = 0.0;  // [s]
};

}  // namespace kinect_vo
