// kinect_vo/FeatureFrontend: colour + registered depth (+ camera_info) -> the core front-end (depth mask, CLAHE,
// organised cloud, ORB) -> vo/feature_frame (kinect_vo_msgs/FeatureFrame), vo/cloud (sensor_msgs/PointCloud2) and,
// for viewers, vo/features_image (the colour image with the features drawn; also for compressed input).
//
// Subscription callbacks only hand the newest synchronised pair to the worker threads: a pair that arrives while
// every worker is busy replaces the waiting one (counted as dropped), so the stage never queues stale input.
// With more than one worker, frames are processed in parallel (the front-end keeps no state between frames but
// the CLAHE auto switch) and published in the order they arrived, so stamps never go backwards downstream.

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include <boost/bind/bind.hpp>
#include <boost/make_shared.hpp>
#include <dynamic_reconfigure/server.h>
#include <kinect_vo/FeatureFrontendConfig.h>
#include <kinect_vo_msgs/FeatureFrame.h>
#include <kinect_vo_msgs/MessageAddress.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/synchronizer.h>
#include <nodelet/nodelet.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>

#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/ros/conversions.h"
#include "kinect_vo/ros/stream_diagnostics.h"
#include "kinect_vo/ros/vo_params.h"

namespace kinect_vo {

class FeatureFrontendNodelet : public nodelet::Nodelet {
 public:
  ~FeatureFrontendNodelet() override;

 private:
  // One synchronised colour/depth pair (raw or compressed) and the camera_info current when it arrived.
  struct Input {
    sensor_msgs::ImageConstPtr rgb, depth;
    sensor_msgs::CompressedImageConstPtr rgb_compressed, depth_compressed;
    sensor_msgs::CameraInfoConstPtr info;
    ros::Time stamp;
    std::string frame_id;
  };
  using RawPolicy = message_filters::sync_policies::ApproximateTime<sensor_msgs::Image, sensor_msgs::Image>;
  using CompressedPolicy =
      message_filters::sync_policies::ApproximateTime<sensor_msgs::CompressedImage, sensor_msgs::CompressedImage>;

  void onInit() override;
  void connectCallback();
  void rawCallback(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth);
  void compressedCallback(const sensor_msgs::CompressedImageConstPtr& rgb,
                          const sensor_msgs::CompressedImageConstPtr& depth);
  void infoCallback(const sensor_msgs::CameraInfoConstPtr& info);
  void countSequenceGap(uint32_t seq);
  void offer(std::unique_ptr<Input> input);
  struct Worker;
  void workerLoop(Worker* worker);
  kinect_vo_msgs::FeatureFramePtr process(Worker& worker, const Input& input, sensor_msgs::PointCloud2Ptr& cloud,
                                          sensor_msgs::ImagePtr& image);
  // A REJECTED frame with `why`, for when processing itself failed.
  kinect_vo_msgs::FeatureFramePtr rejectedFrame(const Input& input, const std::string& why);
  void reconfigure(FeatureFrontendConfig& values, uint32_t level);
  void checkInput(const ros::WallTimerEvent&);

  // Parameters (fixed after onInit).
  bool compressed_ = false;
  int queue_size_ = 2;
  std::string frame_id_;
  bool debug_addresses_ = false;
  int worker_count_ = 2;
  std::string rgb_topic_, depth_topic_, info_topic_;

  ros::Publisher frame_pub_, cloud_pub_, image_pub_, address_pub_;
  std::mutex connect_mutex_;
  bool subscribed_ = false;
  std::atomic<int> warming_up_{0};  // workers still warming up; upstream is subscribed only once this is 0
  message_filters::Subscriber<sensor_msgs::Image> rgb_sub_, depth_sub_;
  message_filters::Subscriber<sensor_msgs::CompressedImage> rgb_compressed_sub_, depth_compressed_sub_;
  std::unique_ptr<message_filters::Synchronizer<RawPolicy>> raw_sync_;
  std::unique_ptr<message_filters::Synchronizer<CompressedPolicy>> compressed_sync_;
  ros::Subscriber info_sub_;
  ros::WallTimer input_watchdog_;
  StreamDiagnostics diagnostics_;
  boost::recursive_mutex reconfigure_mutex_;
  std::unique_ptr<dynamic_reconfigure::Server<FeatureFrontendConfig>> reconfigure_server_;

  // Shared between the callbacks and the worker, guarded by mutex_.
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::unique_ptr<Input> pending_;
  sensor_msgs::CameraInfoConstPtr info_;
  VoConfig config_;
  uint64_t config_generation_ = 0;   // +1 per accepted reconfigure; workers rebuild when theirs is older
  uint64_t tickets_issued_ = 0;      // inputs taken by workers, in arrival order
  uint64_t tickets_published_ = 0;   // results published; a worker publishes when this reaches its ticket
  std::condition_variable published_turn_;

  std::atomic<uint32_t> dropped_{0};         // input pairs dropped (busy worker, sequence gaps) [-]
  std::atomic<uint32_t> published_{0};       // feature frames published [-]
  std::atomic<double> last_input_wall_{0.0}; // wall time of the last synchronised pair [s]
  bool have_seq_ = false;                    // callback thread only
  uint32_t last_seq_ = 0;

  // One per worker thread; touched only by its thread (and joined in the destructor).
  struct Worker {
    std::unique_ptr<FeatureFrontend> frontend;
    uint64_t config_generation = 0;
    RgbdFrame frame;
    FrameFeatures features;
    std::thread thread;
  };
  std::vector<std::unique_ptr<Worker>> workers_;
};

FeatureFrontendNodelet::~FeatureFrontendNodelet() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  published_turn_.notify_all();
  for (const std::unique_ptr<Worker>& w : workers_)
    if (w->thread.joinable()) w->thread.join();
}

void FeatureFrontendNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();

  std::string transport = "raw";
  pnh.param("image_transport", transport, transport);
  if (transport != "raw" && transport != "compressed") {
    NODELET_WARN("image_transport '%s' is not raw or compressed: using raw", transport.c_str());
    transport = "raw";
  }
  compressed_ = transport == "compressed";
  pnh.param("queue_size", queue_size_, queue_size_);
  if (queue_size_ < 1) queue_size_ = 1;
  pnh.param("frame_id", frame_id_, std::string());
  while (!frame_id_.empty() && frame_id_[0] == '/') frame_id_.erase(0, 1);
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

  const std::string rgb = "camera/rgb/image_raw", depth = "camera/depth_registered/image_raw";
  rgb_topic_ = nh.resolveName(compressed_ ? rgb + "/compressed" : rgb);
  depth_topic_ = nh.resolveName(compressed_ ? depth + "/compressedDepth" : depth);
  info_topic_ = nh.resolveName("camera/rgb/camera_info");

  if (compressed_) {
    compressed_sync_.reset(new message_filters::Synchronizer<CompressedPolicy>(
        CompressedPolicy(queue_size_), rgb_compressed_sub_, depth_compressed_sub_));
    compressed_sync_->registerCallback(boost::bind(&FeatureFrontendNodelet::compressedCallback, this, boost::placeholders::_1, boost::placeholders::_2));
  } else {
    raw_sync_.reset(new message_filters::Synchronizer<RawPolicy>(RawPolicy(queue_size_), rgb_sub_, depth_sub_));
    raw_sync_->registerCallback(boost::bind(&FeatureFrontendNodelet::rawCallback, this, boost::placeholders::_1, boost::placeholders::_2));
  }

  diagnostics_.start(nh, pnh, getName(), nh.resolveName("vo/feature_frame"), min_rate, max_rate, max_delay);
  diagnostics_.add("front-end", [this](diagnostic_updater::DiagnosticStatusWrapper& s) {
    s.summary(diagnostic_msgs::DiagnosticStatus::OK, subscribed_ ? "subscribed" : "idle (no subscriber)");
    s.add("frames published", published_.load());
    s.add("input frames dropped", dropped_.load());
    s.add("input", rgb_topic_ + " + " + depth_topic_ + " + " + info_topic_);
  });

  reconfigure_server_.reset(new dynamic_reconfigure::Server<FeatureFrontendConfig>(reconfigure_mutex_, pnh));
  FeatureFrontendConfig initial = FeatureFrontendConfig::__getDefault__();
  toReconfigure(config_, initial);  // the start values are the parameters', not the .cfg's defaults
  reconfigure_server_->updateConfig(initial);
  reconfigure_server_->setCallback(boost::bind(&FeatureFrontendNodelet::reconfigure, this, boost::placeholders::_1, boost::placeholders::_2));

  warming_up_ = worker_count_;
  for (int i = 0; i < worker_count_; ++i) {
    workers_.emplace_back(new Worker);
    workers_.back()->frontend.reset(new FeatureFrontend(config_));
  }
  for (const std::unique_ptr<Worker>& w : workers_) w->thread = std::thread(&FeatureFrontendNodelet::workerLoop, this, w.get());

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

  NODELET_INFO("subscribes (while an output has subscribers) %s + %s (ApproximateTime, queue %d) "
               "and %s; publishes %s, %s, %s; image_transport %s; frame_id %s; %d worker threads",
               rgb_topic_.c_str(), depth_topic_.c_str(), queue_size_, info_topic_.c_str(),
               frame_pub_.getTopic().c_str(), cloud_pub_.getTopic().c_str(), image_pub_.getTopic().c_str(), transport.c_str(),
               frame_id_.empty() ? "(from the colour image)" : frame_id_.c_str(), worker_count_);
  NODELET_INFO("front-end configuration '%s': mask %.2f..%.2f m erode %d px, CLAHE %s clip %.1f, %s max %d features "
               "FAST %d, undistort keypoints %s%s",
               config_.name.c_str(), config_.mask.min_depth, config_.mask.max_depth, config_.mask.erode_radius,
               claheModeName(config_.contrast.mode), config_.contrast.clip_limit,
               toString(config_.features.detector).c_str(), config_.features.max_features,
               config_.features.orb_fast_threshold, config_.features.undistort_keypoints ? "yes" : "no",
               debug_addresses_ ? "; debug: publishing message addresses" : "");
}

void FeatureFrontendNodelet::connectCallback() {
  std::lock_guard<std::mutex> lock(connect_mutex_);
  // Not before every worker is warm: a source waiting for subscribers (DatasetPlayer, a bag with a delay) would
  // otherwise start while no worker can take its frames.
  const bool wanted = warming_up_ == 0 && (frame_pub_.getNumSubscribers() > 0 || cloud_pub_.getNumSubscribers() > 0 ||
                                           image_pub_.getNumSubscribers() > 0);
  if (wanted == subscribed_) return;
  ros::NodeHandle& nh = getNodeHandle();
  if (wanted) {
    const ros::TransportHints hints = ros::TransportHints().tcpNoDelay();
    if (compressed_) {
      rgb_compressed_sub_.subscribe(nh, rgb_topic_, queue_size_, hints);
      depth_compressed_sub_.subscribe(nh, depth_topic_, queue_size_, hints);
    } else {
      rgb_sub_.subscribe(nh, rgb_topic_, queue_size_, hints);
      depth_sub_.subscribe(nh, depth_topic_, queue_size_, hints);
    }
    info_sub_ = nh.subscribe(info_topic_, 1, &FeatureFrontendNodelet::infoCallback, this);
    last_input_wall_ = ros::WallTime::now().toSec();
    NODELET_DEBUG("subscribed to the camera topics");
  } else {
    rgb_sub_.unsubscribe();
    depth_sub_.unsubscribe();
    rgb_compressed_sub_.unsubscribe();
    depth_compressed_sub_.unsubscribe();
    info_sub_.shutdown();
    NODELET_DEBUG("no subscribers left: unsubscribed from the camera topics");
  }
  subscribed_ = wanted;
}

void FeatureFrontendNodelet::infoCallback(const sensor_msgs::CameraInfoConstPtr& info) {
  std::lock_guard<std::mutex> lock(mutex_);
  info_ = info;
}

void FeatureFrontendNodelet::countSequenceGap(uint32_t seq) {
  // Drivers and bags number frames consecutively; a jump forward is frames lost before we saw them. A jump back
  // (bag loop, restarted driver) or an unnumbered stream (always 0) counts nothing.
  if (have_seq_ && seq > last_seq_ + 1 && seq - last_seq_ < 1000) dropped_ += seq - last_seq_ - 1;
  have_seq_ = true;
  last_seq_ = seq;
}

void FeatureFrontendNodelet::rawCallback(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth) {
  countSequenceGap(rgb->header.seq);
  std::unique_ptr<Input> input(new Input);
  input->rgb = rgb;
  input->depth = depth;
  input->stamp = rgb->header.stamp;
  input->frame_id = rgb->header.frame_id;
  offer(std::move(input));
}

void FeatureFrontendNodelet::compressedCallback(const sensor_msgs::CompressedImageConstPtr& rgb,
                                                const sensor_msgs::CompressedImageConstPtr& depth) {
  countSequenceGap(rgb->header.seq);
  std::unique_ptr<Input> input(new Input);
  input->rgb_compressed = rgb;
  input->depth_compressed = depth;
  input->stamp = rgb->header.stamp;
  input->frame_id = rgb->header.frame_id;
  offer(std::move(input));
}

void FeatureFrontendNodelet::offer(std::unique_ptr<Input> input) {
  last_input_wall_ = ros::WallTime::now().toSec();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    input->info = info_;
    if (pending_) ++dropped_;  // the worker is still busy: the older pair is stale
    pending_ = std::move(input);
  }
  wake_.notify_one();
}

void FeatureFrontendNodelet::workerLoop(Worker* worker) {
  {
    worker->frontend->warmUp();
    if (--warming_up_ == 0) connectCallback();  // subscribe now if someone is already listening
  }
  while (true) {
    std::unique_ptr<Input> input;
    uint64_t ticket = 0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return stop_ || pending_; });
      if (stop_) return;
      input = std::move(pending_);
      ticket = tickets_issued_++;
      if (worker->config_generation != config_generation_) {
        // Between frames, so no frame sees half of a change.
        worker->frontend.reset(new FeatureFrontend(config_));
        worker->config_generation = config_generation_;
      }
    }
    sensor_msgs::PointCloud2Ptr cloud;
    sensor_msgs::ImagePtr image;
    kinect_vo_msgs::FeatureFramePtr msg;
    try {
      msg = process(*worker, *input, cloud, image);
    } catch (...) {
      // An exception escaping a worker thread would end the whole manager, and a worker that stops would
      // hold up every later ticket: the frame goes out REJECTED with the reason instead.
      try {
        msg = rejectedFrame(*input, "front-end failed: " + describeCurrentException());
      } catch (...) {
        msg.reset();  // not even the rejection could be built (out of memory): this frame is not published
      }
      cloud.reset();
      image.reset();
      worker->frame = RgbdFrame();
      worker->features = FrameFeatures();
    }
    {
      // In arrival order: wait for the workers that took earlier frames.
      std::unique_lock<std::mutex> lock(mutex_);
      published_turn_.wait(lock, [&] { return stop_ || tickets_published_ == ticket; });
      if (stop_) return;
    }
    try {
      if (!msg) throw std::runtime_error("no frame message could be built");
      msg->frame_index = published_.load();
      msg->dropped_input = dropped_.load();
      // Shared pointer in, never touched again: subscribers in this manager get this very object.
      frame_pub_.publish(msg);
      ++published_;
      diagnostics_.tick(msg->header.stamp);
      if (debug_addresses_) {
        kinect_vo_msgs::MessageAddress address;
        address.header = msg->header;
        address.topic = frame_pub_.getTopic();
        address.address = reinterpret_cast<uintptr_t>(msg.get());
        address_pub_.publish(address);
      }
      if (cloud) cloud_pub_.publish(cloud);
      if (image) image_pub_.publish(image);
    } catch (...) {
      NODELET_ERROR_THROTTLE(5.0, "publishing the frame at %.3f failed: %s",
                             msg ? msg->header.stamp.toSec() : 0.0, describeCurrentException().c_str());
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++tickets_published_;
    }
    published_turn_.notify_all();
  }
}

kinect_vo_msgs::FeatureFramePtr FeatureFrontendNodelet::rejectedFrame(const Input& input, const std::string& why) {
  NODELET_ERROR_THROTTLE(5.0, "frame at %.3f rejected: %s", input.stamp.toSec(), why.c_str());
  const kinect_vo_msgs::FeatureFramePtr msg = boost::make_shared<kinect_vo_msgs::FeatureFrame>();
  msg->header.stamp = input.stamp;
  msg->header.frame_id = frame_id_.empty() ? input.frame_id : frame_id_;
  while (!msg->header.frame_id.empty() && msg->header.frame_id[0] == '/') msg->header.frame_id.erase(0, 1);
  if (msg->header.frame_id.empty()) msg->header.frame_id = "camera_rgb_optical_frame";
  msg->problem = why;
  msg->rejected = true;
  return msg;
}

kinect_vo_msgs::FeatureFramePtr FeatureFrontendNodelet::process(Worker& worker, const Input& input,
                                                                sensor_msgs::PointCloud2Ptr& cloud,
                                                                sensor_msgs::ImagePtr& image) {
  RgbdFrame& frame = worker.frame;
  FrameFeatures& features = worker.features;
  std::string problem;
  if (!input.info) {
    problem = "no camera_info received on " + info_topic_ + " yet";
  } else {
    problem = convert::cameraInfoToModel(*input.info, frame.camera);
  }
  if (problem.empty()) {
    problem = input.rgb ? convert::colourToBgr(*input.rgb, frame.bgr)
                        : convert::compressedColourToBgr(*input.rgb_compressed, frame.bgr);
  }
  if (problem.empty()) {
    problem = input.depth ? convert::depthToMetres(*input.depth, frame.depth)
                          : convert::compressedDepthToMetres(*input.depth_compressed, frame.depth);
  }
  frame.stamp = input.stamp.toSec();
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
  header.stamp = input.stamp;
  header.frame_id = frame_id_.empty() ? input.frame_id : frame_id_;
  while (!header.frame_id.empty() && header.frame_id[0] == '/') header.frame_id.erase(0, 1);
  if (header.frame_id.empty()) header.frame_id = "camera_rgb_optical_frame";

  if (!frame.bgr.empty() && image_pub_.getNumSubscribers() > 0) {
    // For people: features with depth in green (radius from the keypoint size); only while someone looks.
    image = boost::make_shared<sensor_msgs::Image>();
    image->header = header;
    image->height = frame.bgr.rows;
    image->width = frame.bgr.cols;
    image->encoding = "bgr8";
    image->step = image->width * 3;
    image->data.resize(image->step * image->height);
    cv::Mat view(frame.bgr.rows, frame.bgr.cols, CV_8UC3, image->data.data(), image->step);
    frame.bgr.copyTo(view);
    if (problem.empty())
      for (const cv::KeyPoint& k : features.features.keypoints)
        cv::circle(view, k.pt, std::max(2, cvRound(k.size / 4)), cv::Scalar(0, 255, 0), 1, cv::LINE_AA);
  }
  frame.bgr.release();  // may alias the message's buffer, which must not outlive the input
  if (!features.problem.empty())
    NODELET_WARN_THROTTLE(5.0, "frame at %.3f %s: %s", frame.stamp, features.rejected ? "rejected" : "unusable",
                          features.problem.c_str());

  const kinect_vo_msgs::FeatureFramePtr msg = boost::make_shared<kinect_vo_msgs::FeatureFrame>();
  msg->header = header;
  convert::toMsg(features, *msg);
  if (!features.cloud.empty() && cloud_pub_.getNumSubscribers() > 0) {
    cloud = boost::make_shared<sensor_msgs::PointCloud2>();
    cloud->header = header;
    convert::cloudToMsg(features.cloud, *cloud);
  }
  return msg;
}

void FeatureFrontendNodelet::reconfigure(FeatureFrontendConfig& values, uint32_t /*level*/) {
  std::lock_guard<std::mutex> lock(mutex_);
  VoConfig next = config_;
  const std::string refused = applyReconfigure(values, next);
  if (!refused.empty()) {
    NODELET_WARN("reconfigure refused (%s): keeping the current settings", refused.c_str());
    toReconfigure(config_, values);
    return;
  }
  const std::string changes = describeChanges(config_, next);
  if (changes.empty()) return;
  config_ = next;
  ++config_generation_;
  NODELET_INFO("reconfigured: %s", changes.c_str());
}

void FeatureFrontendNodelet::checkInput(const ros::WallTimerEvent&) {
  if (!subscribed_) return;
  const double silent = ros::WallTime::now().toSec() - last_input_wall_.load();
  if (silent < 5.0) return;
  bool have_info;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    have_info = static_cast<bool>(info_);
  }
  NODELET_WARN("no synchronised frames for %.0f s on %s and %s (camera_info on %s: %s)", silent, rgb_topic_.c_str(),
               depth_topic_.c_str(), info_topic_.c_str(), have_info ? "received" : "none yet");
}

}  // namespace kinect_vo

PLUGINLIB_EXPORT_CLASS(kinect_vo::FeatureFrontendNodelet, nodelet::Nodelet)
