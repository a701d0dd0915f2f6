#include "kinect_vo/dataset_playback.h"

#include <sys/stat.h>

#include <algorithm>
#include <fstream>

namespace kinect_vo {

std::string DatasetPlayback::open(const std::string& dir, const PlaybackOptions& options, std::string& notes) {
  notes.clear();
  if (dir.empty()) return "no dataset directory given";
  const std::string error = dataset_.open(dir);
  if (!error.empty()) return error;
  options_ = options;
  if (dataset_.skippedLines() > 0)
    notes += "associations.txt: " + std::to_string(dataset_.skippedLines()) +
             " lines skipped (first: " + dataset_.firstSkipReason() + ")\n";
  const int size = static_cast<int>(dataset_.size());
  first_ = std::max(0, std::min(options.start, size - 1));
  last_ = options.end < 0 ? size : std::max(first_ + 1, std::min(options.end, size));
  const double t_first = dataset_.entries()[first_].rgb_stamp, t_last = dataset_.entries()[last_ - 1].rgb_stamp;
  // One frame period (the mean over the frames played) between the last frame of a pass and the next pass.
  const double period = last_ - first_ > 1 ? (t_last - t_first) / (last_ - first_ - 1) : 1.0 / options.rate;
  pass_length_ = t_last - t_first + period;

  odometry_.clear();
  struct stat st;
  const std::string odometry_path = dir + "/odometry.txt";
  if (::stat(odometry_path.c_str(), &st) == 0) {
    std::ifstream in(odometry_path);
    std::string first_problem;
    const int bad = parseBaseOdometry(in, odometry_, first_problem);
    if (bad > 0) notes += "odometry.txt: " + std::to_string(bad) + " lines skipped (first: " + first_problem + ")\n";
  }
  preloaded_.clear();
  preload_errors_.clear();
  if (options.preload) {
    preloaded_.resize(last_ - first_);
    preload_errors_.resize(last_ - first_);
    for (int i = first_; i < last_; ++i) {
      preload_errors_[i - first_] = dataset_.load(i, preloaded_[i - first_]);
      if (!preload_errors_[i - first_].empty())
        notes += "frame " + std::to_string(i) + ": " + preload_errors_[i - first_] + "\n";
    }
  }
  next_index_ = first_;
  pass_ = passes_ = 0;
  next_odometry_ = 0;
  return {};
}

double DatasetPlayback::firstStamp() const {
  return dataset_.size() > 0 ? dataset_.entries()[first_].rgb_stamp + options_.stamp_offset : 0.0;
}

bool DatasetPlayback::next(Item& item) {
  if (dataset_.size() == 0) return false;
  if (next_index_ >= last_) {
    // The pass is over: another one only with loop, and only up to loop_count passes.
    if (!options_.loop || (options_.loop_count > 0 && pass_ + 1 >= options_.loop_count)) return false;
    ++pass_;
    next_index_ = first_;
    next_odometry_ = 0;
  }
  if (next_index_ == first_) passes_ = pass_ + 1;
  const int i = next_index_++;
  item.index = i;
  item.pass = pass_;
  const double shift = pass_ * pass_length_ + options_.stamp_offset;
  if (options_.preload) {
    item.frame = &preloaded_[i - first_];
    item.error = preload_errors_[i - first_];
  } else {
    item.frame = &frame_;
    item.error = dataset_.load(i, frame_);
  }
  // The association's stamp, not the frame's: an unreadable frame has one too.
  const double stamp = dataset_.entries()[i].rgb_stamp;
  item.stamp = stamp + shift;
  item.odometry.clear();
  for (; next_odometry_ < odometry_.size() && odometry_[next_odometry_].stamp <= stamp; ++next_odometry_) {
    BaseOdometry o = odometry_[next_odometry_];
    o.stamp += shift;
    item.odometry.push_back(o);
  }
  return true;
}

}  // namespace kinect_vo
