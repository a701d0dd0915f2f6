#include "kinect_vo/ros/rgbd_input.h"

#include <utility>

#include <boost/bind/bind.hpp>

#include "kinect_vo/ros/conversions.h"

namespace kinect_vo {

RgbdInput::RgbdInput(ros::NodeHandle nh, bool compressed, int queue_size, Callback on_pair)
    : nh_(nh), compressed_(compressed), queue_size_(queue_size < 1 ? 1 : queue_size), on_pair_(std::move(on_pair)) {
  const std::string rgb = "camera/rgb/image_raw", depth = "camera/depth_registered/image_raw";
  rgb_topic_ = nh_.resolveName(compressed_ ? rgb + "/compressed" : rgb);
  depth_topic_ = nh_.resolveName(compressed_ ? depth + "/compressedDepth" : depth);
  info_topic_ = nh_.resolveName("camera/rgb/camera_info");
  using boost::placeholders::_1;
  using boost::placeholders::_2;
  if (compressed_) {
    compressed_sync_.reset(new message_filters::Synchronizer<CompressedPolicy>(
        CompressedPolicy(queue_size_), rgb_compressed_sub_, depth_compressed_sub_));
    compressed_sync_->registerCallback(boost::bind(&RgbdInput::compressedCallback, this, _1, _2));
  } else {
    raw_sync_.reset(new message_filters::Synchronizer<RawPolicy>(RawPolicy(queue_size_), rgb_sub_, depth_sub_));
    raw_sync_->registerCallback(boost::bind(&RgbdInput::rawCallback, this, _1, _2));
  }
}

void RgbdInput::rawCallback(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth) {
  deliver(Pair{rgb, depth, nullptr, nullptr, nullptr, rgb->header});
}

void RgbdInput::compressedCallback(const sensor_msgs::CompressedImageConstPtr& rgb,
                                   const sensor_msgs::CompressedImageConstPtr& depth) {
  deliver(Pair{nullptr, nullptr, rgb, depth, nullptr, rgb->header});
}

void RgbdInput::setWanted(bool wanted) {
  if (wanted == subscribed_) return;
  if (wanted) {
    const ros::TransportHints hints = ros::TransportHints().tcpNoDelay();
    if (compressed_) {
      rgb_compressed_sub_.subscribe(nh_, rgb_topic_, queue_size_, hints);
      depth_compressed_sub_.subscribe(nh_, depth_topic_, queue_size_, hints);
    } else {
      rgb_sub_.subscribe(nh_, rgb_topic_, queue_size_, hints);
      depth_sub_.subscribe(nh_, depth_topic_, queue_size_, hints);
    }
    info_sub_ =
        nh_.subscribe<sensor_msgs::CameraInfo>(info_topic_, 1, [this](const sensor_msgs::CameraInfoConstPtr& info) {
          std::lock_guard<std::mutex> lock(info_mutex_);
          info_ = info;
        });
    last_input_wall_ = ros::WallTime::now().toSec();
  } else {
    rgb_sub_.unsubscribe();
    depth_sub_.unsubscribe();
    rgb_compressed_sub_.unsubscribe();
    depth_compressed_sub_.unsubscribe();
    info_sub_.shutdown();
  }
  subscribed_ = wanted;
}

bool RgbdInput::haveInfo() const {
  std::lock_guard<std::mutex> lock(info_mutex_);
  return static_cast<bool>(info_);
}

std::string RgbdInput::toFrame(const Pair& pair, RgbdFrame& frame) const {
  frame.stamp = pair.header.stamp.toSec();
  if (!pair.info) return "no camera_info received on " + info_topic_ + " yet";
  std::string problem = convert::cameraInfoToModel(*pair.info, frame.camera);
  if (problem.empty()) {
    problem = pair.rgb ? convert::colourToBgr(*pair.rgb, frame.bgr)
                       : convert::compressedColourToBgr(*pair.rgb_compressed, frame.bgr);
  }
  if (problem.empty()) {
    problem = pair.depth ? convert::depthToMetres(*pair.depth, frame.depth)
                         : convert::compressedDepthToMetres(*pair.depth_compressed, frame.depth);
  }
  return problem;
}

void RgbdInput::deliver(Pair&& pair) {
  const uint32_t seq = pair.header.seq;
  if (have_seq_ && seq > last_seq_ + 1 && seq - last_seq_ < 1000) sequence_gaps_ += seq - last_seq_ - 1;
  have_seq_ = true;
  last_seq_ = seq;
  last_input_wall_ = ros::WallTime::now().toSec();
  {
    std::lock_guard<std::mutex> lock(info_mutex_);
    pair.info = info_;
  }
  on_pair_(std::move(pair));
}

}  // namespace kinect_vo
