#pragma once
// The camera input of a node that works on RGB-D frames (the front-end nodelet): colour + registered depth paired
// by ApproximateTime, raw or compressed, with the latest camera_info; subscribed only while the node is wanted.

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/synchronizer.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include "kinect_vo/rgbd_frame.h"

namespace kinect_vo {

class RgbdInput {
 public:
  /// One synchronised colour/depth pair (raw or compressed) and the camera_info current when it arrived.
  struct Pair {
    sensor_msgs::ImageConstPtr rgb, depth;                                  ///< raw input, else null
    sensor_msgs::CompressedImageConstPtr rgb_compressed, depth_compressed;  ///< compressed input, else null
    sensor_msgs::CameraInfoConstPtr info;                                   ///< null before the first
    std_msgs::Header header;                                                ///< the colour image's
  };
  using Callback = std::function<void(Pair&&)>;

  /// Resolves camera/rgb/image_raw and camera/depth_registered/image_raw (with /compressed and
  /// /compressedDepth when `compressed`) and camera/rgb/camera_info in `nh`; subscribes only in setWanted.
  /// `on_pair` runs in the subscriptions' callback thread.
  RgbdInput(ros::NodeHandle nh, bool compressed, int queue_size, Callback on_pair);

  /// Subscribes while `wanted`, unsubscribes otherwise. One caller at a time (e.g. under a connect lock).
  void setWanted(bool wanted);
  bool subscribed() const { return subscribed_; }
  /// Pairs lost before they reached us: the forward jumps of the colour image's header.seq (drivers and bags
  /// number frames consecutively; a jump back or an unnumbered stream counts nothing).
  uint32_t sequenceGaps() const { return sequence_gaps_; }
  /// Wall time since the last pair, or since subscribing [s].
  double silentFor() const { return ros::WallTime::now().toSec() - last_input_wall_.load(); }
  bool haveInfo() const;
  /// `pair` -> `frame` (camera, BGR colour, depth [m], stamp) through the conversions; empty on success, else
  /// why not. `frame.bgr` may alias the colour message's buffer: release it before the pair goes.
  std::string toFrame(const Pair& pair, RgbdFrame& frame) const;
  const std::string& rgbTopic() const { return rgb_topic_; }
  const std::string& depthTopic() const { return depth_topic_; }
  const std::string& infoTopic() const { return info_topic_; }

 private:
  using RawPolicy = message_filters::sync_policies::ApproximateTime<sensor_msgs::Image, sensor_msgs::Image>;
  using CompressedPolicy =
      message_filters::sync_policies::ApproximateTime<sensor_msgs::CompressedImage, sensor_msgs::CompressedImage>;

  void rawCallback(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth);
  void compressedCallback(const sensor_msgs::CompressedImageConstPtr& rgb,
                          const sensor_msgs::CompressedImageConstPtr& depth);
  void deliver(Pair&& pair);

  ros::NodeHandle nh_;
  bool compressed_;
  int queue_size_;
  Callback on_pair_;
  std::string rgb_topic_, depth_topic_, info_topic_;
  message_filters::Subscriber<sensor_msgs::Image> rgb_sub_, depth_sub_;
  message_filters::Subscriber<sensor_msgs::CompressedImage> rgb_compressed_sub_, depth_compressed_sub_;
  std::unique_ptr<message_filters::Synchronizer<RawPolicy>> raw_sync_;
  std::unique_ptr<message_filters::Synchronizer<CompressedPolicy>> compressed_sync_;
  ros::Subscriber info_sub_;
  std::atomic<bool> subscribed_{false};

  mutable std::mutex info_mutex_;
  sensor_msgs::CameraInfoConstPtr info_;
  std::atomic<uint32_t> sequence_gaps_{0};
  std::atomic<double> last_input_wall_{0.0};
  bool have_seq_ = false;  // callback thread only
  uint32_t last_seq_ = 0;
};

}  // namespace kinect_vo
