// kinect_vo/FeatureFrontend: colour + registered depth (+ camera_info) -> the core front-end (depth mask, CLAHE,
// organised cloud, ORB) -> vo/feature_frame (kinect_vo_msgs/FeatureFrame), vo/cloud (sensor_msgs/PointCloud2) and,
// for viewers, vo/features_image (the colour image with the features drawn; also for compressed input).
//
// Subscription callbacks only hand the newest synchronised pair to the worker threads (OrderedWorkers, one
// HandoverSlot): a pair that arrives while every worker is busy replaces the waiting one (counted as dropped), so
// the stage never queues stale input. With more than one worker, frames are processed in parallel (the front-end
// keeps no state between frames but the CLAHE auto switch) and published in the order they arrived, so stamps
// never go backwards downstream.

#include <atomic>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <vector>

#include <boost/bind/bind.hpp>
#include <boost/make_shared.hpp>
#include <dynamic_reconfigure/server.h>
#include <kinect_vo/FeatureFrontendConfig.h>
#include <kinect_vo_msgs/FeatureFrame.h>
#include <kinect_vo_msgs/MessageAddress.h>
#include <nodelet/nodelet.h>
#include <opencv2/core.hpp>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>

#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/ordered_workers.h"
#include "kinect_vo/ros/conversions.h"
#include "kinect_vo/ros/rgbd_input.h"
#include "kinect_vo/ros/stream_diagnostics.h"
#include "kinect_vo/ros/vo_params.h"

namespace kinect_vo {

class FeatureFrontendNodelet : public nodelet::Nodelet {
 public:
  ~FeatureFrontendNodelet() override { workers_.stop(); }  // before anything the workers use goes

 private:
  using Input = RgbdInput::Pair;
  // What one input publishes (cloud and image only while someone subscribes).
  struct Output {
    kinect_vo_msgs::FeatureFramePtr frame;
    sensor_msgs::PointCloud2Ptr cloud;
    sensor_msgs::ImagePtr image;
  };
  // One per worker thread; touched only by its thread.
  struct WorkerState {
    std::unique_ptr<FeatureFrontend> frontend;
    uint64_t config_generation = 0;
    RgbdFrame frame;
    FrameFeatures features;
  };
  void onInit() override;
  void connectCallback();
  void offer(Input&& input);
  void warmUp(std::size_t worker);
  Output process(std::size_t worker, Input& input);
  void extract(WorkerState& worker, const Input& input, Output& out);
  void publish(Output& out);
  std::string frameId(const Input& input) const;
  // Input pairs lost: before they reached us (sequence gaps) and while every worker was busy [-].
  uint32_t dropped() const { return input_->sequenceGaps() + busy_drops_.load(); }
  void reconfigure(FeatureFrontendConfig& values, uint32_t level);
  void checkInput(const ros::WallTimerEvent&);

  // Parameters (fixed after onInit).
  std::string frame_id_;
  bool debug_addresses_ = false;
  int worker_count_ = 2;

  ros::Publisher frame_pub_, cloud_pub_, image_pub_, address_pub_;
  std::mutex connect_mutex_;
  std::atomic<int> warming_up_{0};  // workers still warming up; upstream is subscribed only once this is 0
  std::unique_ptr<RgbdInput> input_;
  ros::WallTimer input_watchdog_;
  StreamDiagnostics diagnostics_;
  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<FeatureFrontendConfig>> reconfigure_server_;

  // Shared between the reconfigure callback and the workers, guarded by mutex_.
  std::mutex mutex_;
  VoConfig config_;
  uint64_t config_generation_ = 0;  // +1 per accepted reconfigure; workers rebuild when theirs is older

  std::atomic<uint32_t> busy_drops_{0};  // input pairs dropped while every worker was busy [-]
  std::atomic<uint32_t> published_{0};   // feature frames published [-]

  std::vector<std::unique_ptr<WorkerState>> states_;  // one per worker, indexed by the worker's number
  OrderedWorkers<Input, Output> workers_;
};

void FeatureFrontendNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();

  std::string transport = "raw";
  pnh.param("image_transport", transport, transport);
  if (transport != "raw" && transport != "compressed") {
    NODELET_WARN("image_transport '%s' is not raw or compressed: using raw", transport.c_str());
    transport = "raw";
  }
  int queue_size = 2;
  pnh.param("queue_size", queue_size, queue_size);
  if (queue_size < 1) queue_size = 1;
  pnh.param("frame_id", frame_id_, std::string());
  frame_id_ = convert::normaliseFrameId(frame_id_);
  pnh.param("debug/publish_addresses", debug_addresses_, false);
  pnh.param("workers", worker_count_, worker_count_);
  if (worker_count_ < 1 || worker_count_ > 8) {
    NODELET_WARN("workers %d is outside 1..8: using 2", worker_count_);
    worker_count_ = 2;
  }
  int opencv_threads = -1;
  pnh.param("opencv_threads", opencv_threads, opencv_threads);
  if (opencv_threads >= 0) cv::setNumThreads(opencv_threads);
  double min_rate = 5.0, max_rate = 60.0, max_delay = 1.0;
  pnh.param("diagnostics/min_rate", min_rate, min_rate);
  pnh.param("diagnostics/max_rate", max_rate, max_rate);
  pnh.param("diagnostics/max_delay", max_delay, max_delay);

  VoConfig config;
  const std::string error = readVoConfig(pnh, config);
  if (!error.empty()) NODELET_ERROR("%s: using the default configuration", error.c_str());
  config_ = config;

  input_.reset(new RgbdInput(nh, transport == "compressed", queue_size, [this](Input&& in) { offer(std::move(in)); }));
  const RgbdInput& input = *input_;

  diagnostics_.start(nh, pnh, getName(), nh.resolveName("vo/feature_frame"), min_rate, max_rate, max_delay);
  diagnostics_.add("front-end", [this](diagnostic_updater::DiagnosticStatusWrapper& s) {
    s.summary(diagnostic_msgs::DiagnosticStatus::OK, input_->subscribed() ? "subscribed" : "idle (no subscriber)");
    s.add("frames published", published_.load());
    s.add("input frames dropped", dropped());
    s.add("input", input_->rgbTopic() + " + " + input_->depthTopic() + " + " + input_->infoTopic());
  });

  reconfigure_server_.reset(new dynamic_reconfigure::Server<FeatureFrontendConfig>(reconfigure_mutex_, pnh));
  FeatureFrontendConfig initial = FeatureFrontendConfig::__getDefault__();
  toReconfigure(config_, initial);  // the start values are the parameters', not the .cfg's defaults
  reconfigure_server_->updateConfig(initial);
  reconfigure_server_->setCallback(
      boost::bind(&FeatureFrontendNodelet::reconfigure, this, boost::placeholders::_1, boost::placeholders::_2));

  warming_up_ = worker_count_;
  for (int i = 0; i < worker_count_; ++i) {
    states_.emplace_back(new WorkerState);
    states_.back()->frontend.reset(new FeatureFrontend(config_));
  }
  workers_.start(
      static_cast<std::size_t>(worker_count_),
      {[this](std::size_t w) { warmUp(w); }, [this](std::size_t w, Input& input) { return process(w, input); },
       [this](Output& out) { publish(out); }});

  if (debug_addresses_) address_pub_ = nh.advertise<kinect_vo_msgs::MessageAddress>("vo/debug/published_address", 10);
  {
    // The connect callback may fire from another thread as soon as a publisher exists.
    std::lock_guard<std::mutex> lock(connect_mutex_);
    const ros::SubscriberStatusCallback connect = boost::bind(&FeatureFrontendNodelet::connectCallback, this);
    frame_pub_ = nh.advertise<kinect_vo_msgs::FeatureFrame>("vo/feature_frame", 1, connect, connect);
    cloud_pub_ = nh.advertise<sensor_msgs::PointCloud2>("vo/cloud", 1, connect, connect);
    image_pub_ = nh.advertise<sensor_msgs::Image>("vo/features_image", 1, connect, connect);
  }
  input_watchdog_ = nh.createWallTimer(ros::WallDuration(5.0), &FeatureFrontendNodelet::checkInput, this);

  NODELET_INFO(
      "subscribes (while an output has subscribers) %s + %s (ApproximateTime, queue %d) "
      "and %s; publishes %s, %s, %s; image_transport %s; frame_id %s; %d worker threads",
      input.rgbTopic().c_str(), input.depthTopic().c_str(), queue_size, input.infoTopic().c_str(),
      frame_pub_.getTopic().c_str(), cloud_pub_.getTopic().c_str(), image_pub_.getTopic().c_str(), transport.c_str(),
      frame_id_.empty() ? "(from the colour image)" : frame_id_.c_str(), worker_count_);
  NODELET_INFO(
      "front-end configuration '%s': mask %.2f..%.2f m erode %d px, CLAHE %s clip %.1f, %s max %d features "
      "FAST %d, undistort keypoints %s%s",
      config_.name.c_str(), config_.mask.min_depth, config_.mask.max_depth, config_.mask.erode_radius,
      claheModeName(config_.contrast.mode), config_.contrast.clip_limit, toString(config_.features.detector).c_str(),
      config_.features.max_features, config_.features.orb_fast_threshold,
      config_.features.undistort_keypoints ? "yes" : "no",
      debug_addresses_ ? "; debug: publishing message addresses" : "");
}

void FeatureFrontendNodelet::connectCallback() {
  std::lock_guard<std::mutex> lock(connect_mutex_);
  // Not before every worker is warm: a source waiting for subscribers (DatasetPlayer, a bag with a delay) would
  // otherwise start while no worker can take its frames.
  const bool wanted = warming_up_ == 0 && (frame_pub_.getNumSubscribers() > 0 || cloud_pub_.getNumSubscribers() > 0 ||
                                           image_pub_.getNumSubscribers() > 0);
  if (wanted == input_->subscribed()) return;
  input_->setWanted(wanted);
  NODELET_DEBUG(wanted ? "subscribed to the camera topics"
                       : "no subscribers left: unsubscribed from the camera topics");
}

void FeatureFrontendNodelet::offer(Input&& input) {
  if (workers_.offer(std::move(input))) ++busy_drops_;  // every worker was busy: the older pair is stale
}

void FeatureFrontendNodelet::warmUp(std::size_t worker) {
  try {
    states_[worker]->frontend->warmUp();
  } catch (...) {
    // A cold worker still works; one that never counted itself warm would keep the front-end unsubscribed.
    NODELET_ERROR("warm-up of worker %zu failed: %s", worker, describeCurrentException().c_str());
  }
  if (--warming_up_ == 0) connectCallback();  // subscribe now if someone is already listening
}

FeatureFrontendNodelet::Output FeatureFrontendNodelet::process(std::size_t w, Input& input) {
  WorkerState& worker = *states_[w];
  {
    // Between frames, so no frame sees half of a change.
    std::lock_guard<std::mutex> lock(mutex_);
    if (worker.config_generation != config_generation_) {
      worker.frontend.reset(new FeatureFrontend(config_));
      worker.config_generation = config_generation_;
    }
  }
  Output out;
  try {
    extract(worker, input, out);
  } catch (...) {
    // A worker that stops would hold up every later frame: this one goes out REJECTED with the reason instead.
    // Should even that fail (out of memory), OrderedWorkers skips the frame.
    const std::string why = "front-end failed: " + describeCurrentException();
    NODELET_ERROR_THROTTLE(5.0, "frame at %.3f rejected: %s", input.header.stamp.toSec(), why.c_str());
    worker.frame = RgbdFrame();
    worker.features = FrameFeatures();
    out = Output();
    out.frame = boost::make_shared<kinect_vo_msgs::FeatureFrame>();
    out.frame->header.stamp = input.header.stamp;
    out.frame->header.frame_id = frameId(input);
    out.frame->problem = why;
    out.frame->rejected = true;
  }
  return out;
}

std::string FeatureFrontendNodelet::frameId(const Input& input) const {
  const std::string id = convert::normaliseFrameId(frame_id_.empty() ? input.header.frame_id : frame_id_);
  return id.empty() ? "camera_rgb_optical_frame" : id;
}

void FeatureFrontendNodelet::extract(WorkerState& worker, const Input& input, Output& out) {
  RgbdFrame& frame = worker.frame;
  FrameFeatures& features = worker.features;
  std::string problem = input_->toFrame(input, frame);
  if (problem.empty()) {
    try {
      worker.frontend->process(frame, features);  // checks sizes against each other and the camera model
    } catch (const std::exception& ex) {
      // The core does not throw on bad input; should OpenCV still, the frame is rejected, not the manager killed.
      problem = std::string("front-end failed: ") + ex.what();
    }
  }
  if (!problem.empty()) {
    const CameraModel camera = frame.camera;
    features = FrameFeatures();
    features.stamp = frame.stamp;
    features.camera = camera;
    features.problem = problem;
    features.rejected = true;
  }
  std_msgs::Header header;
  header.stamp = input.header.stamp;
  header.frame_id = frameId(input);

  if (!frame.bgr.empty() && image_pub_.getNumSubscribers() > 0) {
    // For people: features with depth in green; only while someone looks.
    out.image = boost::make_shared<sensor_msgs::Image>();
    out.image->header = header;
    if (!convert::featuresImageToMsg(
             frame.bgr, problem.empty() ? features.features.keypoints : std::vector<cv::KeyPoint>(), *out.image)
             .empty())
      out.image.reset();
  }
  frame.bgr.release();  // may alias the message's buffer, which must not outlive the input
  if (!features.problem.empty())
    NODELET_WARN_THROTTLE(5.0, "frame at %.3f %s: %s", frame.stamp, features.rejected ? "rejected" : "unusable",
                          features.problem.c_str());

  out.frame = boost::make_shared<kinect_vo_msgs::FeatureFrame>();
  out.frame->header = header;
  convert::toMsg(features, *out.frame);
  if (!features.cloud.empty() && cloud_pub_.getNumSubscribers() > 0) {
    out.cloud = boost::make_shared<sensor_msgs::PointCloud2>();
    out.cloud->header = header;
    convert::cloudToMsg(features.cloud, *out.cloud);
  }
}

void FeatureFrontendNodelet::publish(Output& out) {
  // In arrival order (OrderedWorkers). Shared pointers in, never touched again: subscribers in this manager get
  // these very objects.
  try {
    out.frame->frame_index = published_.load();
    out.frame->dropped_input = dropped();
    frame_pub_.publish(out.frame);
    ++published_;
    diagnostics_.tick(out.frame->header.stamp);
    if (debug_addresses_) {
      kinect_vo_msgs::MessageAddress address;
      address.header = out.frame->header;
      address.topic = frame_pub_.getTopic();
      address.address = reinterpret_cast<uintptr_t>(out.frame.get());
      address_pub_.publish(address);
    }
    if (out.cloud) cloud_pub_.publish(out.cloud);
    if (out.image) image_pub_.publish(out.image);
  } catch (...) {
    NODELET_ERROR_THROTTLE(5.0, "publishing the frame at %.3f failed: %s", out.frame->header.stamp.toSec(),
                           describeCurrentException().c_str());
  }
}

void FeatureFrontendNodelet::reconfigure(FeatureFrontendConfig& values, uint32_t /*level*/) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::string refused, changes;
  if (!applyLiveChanges(values, config_, refused, changes)) {
    if (!refused.empty()) NODELET_WARN("reconfigure refused (%s): keeping the current settings", refused.c_str());
    return;
  }
  ++config_generation_;
  NODELET_INFO("reconfigured: %s", changes.c_str());
}

void FeatureFrontendNodelet::checkInput(const ros::WallTimerEvent&) {
  const double silent = input_->silentFor();
  if (!input_->subscribed() || silent < 5.0) return;
  NODELET_WARN("no synchronised frames for %.0f s on %s and %s (camera_info on %s: %s)", silent,
               input_->rgbTopic().c_str(), input_->depthTopic().c_str(), input_->infoTopic().c_str(),
               input_->haveInfo() ? "received" : "none yet");
}

}  // namespace kinect_vo

PLUGINLIB_EXPORT_CLASS(kinect_vo::FeatureFrontendNodelet, nodelet::Nodelet)
