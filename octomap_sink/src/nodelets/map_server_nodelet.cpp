// octomap_sink/MapServer: organised clouds (vo/cloud) and camera poses (vo/camera_pose) of the same
// stamp -> OccupancyMap -> octomap_binary, octomap_full, occupied_cells_vis_array and projected_map
// (latched), plus services to save, reset and fetch the map. Each synchronised pair is acknowledged on
// map_server/frame_taken (std_msgs/Header with the cloud's stamp) once it is handled or dropped, so a lock-step
// player (DatasetPlayer lockstep) can wait for the map as well as for the pose.
//
// The pose estimator publishes a pose only for tracked frames, so pairing by exact stamp is what
// keeps frames taken while tracking was lost out of the map. The synchroniser callback only queues
// the pair; a worker thread inserts it and, once per publish_period, publishes the outputs that
// have subscribers and are older than the map. Readers of the map (publishing, save_map, get_map)
// share it; writers (insertion, reset, new probabilities, loading) take it alone.
//
// The map follows the back-end (vo/keyframe_graph, kinect_vo_msgs/KeyframeGraph): each inserted frame's cloud is
// kept voxel-filtered for a few seconds, those the graph names as keyframes are kept for good, and when the graph's
// revision changes (its poses moved) a MapFollower (keyframe_map.h) rebuilds the map from the keyframe clouds at
// the corrected poses in a thread of its own at nice 19 and swaps it in whole. Once a graph came the map is in its
// header.frame_id and live frames go in at its correction (map_T_fixed x the pose on vo/camera_pose).

#include "map_server_nodelet.h"

#include <pluginlib/class_list_macros.hpp>

namespace octomap_sink {
namespace {
// Synchronised pairs waiting for the worker; beyond this the oldest is dropped (and counted), so
// a slow insertion never builds a backlog of stale frames.
// Why a short queue and not the latest-frame HandoverSlot the tracker's stages use: a tracker wants
// the newest frame (a stale one only adds latency), but every frame the map misses is evidence lost
// (its occupied and free cells), and the map should be the one the offline runner builds from the
// same frames, not one that depends on thread timing. A frame at 30 Hz arrives every 33 ms; one
// insertion of a 640x480 cloud at 0.10 m takes 2.1 ms of CPU (median, octomap_sink_benchmark on TUM
// fr1), but on a shared machine 14 ms of wall time median and 50 ms at the 95th percentile, and a
// publish (serialising the map under the shared lock), save_map or get_map holds the map longer
// still. Three places absorb such bursts without a loss; a slot of one would drop the frame that
// arrives during each of them.
constexpr std::size_t kMaxPendingFrames = 3;
}  // namespace

MapServerNodelet::~MapServerNodelet() {
  // Inputs first, so nothing new arrives while the worker stops.
  graph_sub_.shutdown();
  cloud_sub_.unsubscribe();
  pose_sub_.unsubscribe();
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (worker_.joinable()) worker_.join();

  if (!settings_.save_on_shutdown.empty() && map_) {
    std::string path, what;
    std::string why = resolveOutputPath(settings_.save_on_shutdown, path);
    if (why.empty()) why = saveCurrentMap(path, what);
    if (why.empty())
      NODELET_INFO("saved the map to %s (save_on_shutdown; %s)", path.c_str(), what.c_str());
    else
      NODELET_ERROR("save_on_shutdown: could not save the map to %s: %s", settings_.save_on_shutdown.c_str(),
                    why.c_str());
  }
  // Its rebuild thread swaps into *map_: it goes before the map does.
  follower_.reset();
}

void MapServerNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  std::vector<std::string> warnings, errors;
  settings_ = loadMapServerSettings(pnh, warnings, errors);
  for (const std::string& error : errors) NODELET_ERROR("%s", error.c_str());
  for (const std::string& warning : warnings) NODELET_WARN("%s", warning.c_str());
  projected_min_z_ = settings_.projected_min_z;
  projected_max_z_ = settings_.projected_max_z;
  setUpOutputDirectory();
  map_ = std::make_unique<OccupancyMap>(settings_.map);
  map_frame_ = settings_.frame_id;
  // Called with the map's write lock held, right after a rebuilt map was swapped in.
  follower_ = std::make_unique<MapFollower>(*map_, map_mutex_, settings_.keyframes, settings_.rebuild, [this] {
    ++map_revision_;
    requestPublish();
  });
  stats_.takeWindow(ros::WallTime::now().toSec());  // the first diagnostics window starts now

  reconfigure_server_ = std::make_unique<dynamic_reconfigure::Server<MapServerConfig>>(reconfigure_mutex_, pnh);
  MapServerConfig initial;
  initial.prob_hit = settings_.map.prob_hit;
  initial.prob_miss = settings_.map.prob_miss;
  initial.projected_min_z = projected_min_z_;
  initial.projected_max_z = projected_max_z_;
  reconfigure_server_->updateConfig(initial);
  reconfigure_server_->setCallback([this](MapServerConfig& config, uint32_t level) { reconfigure(config, level); });

  outputs_ = std::make_unique<MapOutputs>(nh);
  if (settings_.debug_addresses)
    address_pub_ = nh.advertise<kinect_vo_msgs::MessageAddress>("map_server/debug/received_address", 10);
  save_srv_ = nh.advertiseService("map_server/save_map", &MapServerNodelet::saveMap, this);
  reset_srv_ = nh.advertiseService("map_server/reset", &MapServerNodelet::resetMap, this);
  get_srv_ = nh.advertiseService("map_server/get_map", &MapServerNodelet::getMap, this);
  // One message per synchronised pair once it is handled (inserted, refused or dropped): the DatasetPlayer's
  // lock-step waits for it, so no frame is lost on the way into the map.
  taken_pub_ = nh.advertise<std_msgs::Header>("map_server/frame_taken", 10);

  updater_ = std::make_unique<diagnostic_updater::Updater>(nh, pnh, getName());
  updater_->setHardwareID("none");
  updater_->add("map", this, &MapServerNodelet::diagnose);
  diagnostics_timer_ =
      nh.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { updater_->update(); });
  input_timer_ = nh.createWallTimer(ros::WallDuration(kInputTimeout), &MapServerNodelet::checkInput, this);

  // The worker loads map_file, so a large file does not hold up onInit.
  worker_ = std::thread(&MapServerNodelet::workerLoop, this);

  cloud_topic_ = nh.resolveName("vo/cloud");
  pose_topic_ = nh.resolveName("vo/camera_pose");
  const ros::TransportHints hints = ros::TransportHints().tcpNoDelay();
  cloud_sub_.subscribe(nh, "vo/cloud", settings_.queue_size, hints);
  pose_sub_.subscribe(nh, "vo/camera_pose", settings_.queue_size, hints);
  namespace ph = boost::placeholders;
  cloud_sub_.registerCallback(boost::bind(&MapServerNodelet::countCloud, this, ph::_1));
  sync_ = std::make_unique<message_filters::Synchronizer<SyncPolicy>>(SyncPolicy(settings_.queue_size), cloud_sub_,
                                                                      pose_sub_);
  sync_->registerCallback(boost::bind(&MapServerNodelet::frameCallback, this, ph::_1, ph::_2));
  // Each graph names every keyframe: one that is missed names them again, so a short queue loses nothing.
  graph_topic_ = nh.resolveName("vo/keyframe_graph");
  graph_sub_ = nh.subscribe("vo/keyframe_graph", 2, &MapServerNodelet::graphCallback, this, hints);

  NODELET_INFO(
      "subscribes %s + %s (ExactTime, queue %d) and %s; publishes (latched, every %.2f s while subscribed) "
      "%s; services %s, %s, %s",
      cloud_topic_.c_str(), pose_topic_.c_str(), settings_.queue_size, graph_topic_.c_str(), settings_.publish_period,
      outputs_->topics().c_str(), save_srv_.getService().c_str(), reset_srv_.getService().c_str(),
      get_srv_.getService().c_str());
  NODELET_INFO("%s", describe(settings_).c_str());
}

void MapServerNodelet::countCloud(const sensor_msgs::PointCloud2ConstPtr& cloud) {
  if (settings_.debug_addresses) {
    // The same address as the publisher's message proves the cloud came without a copy.
    kinect_vo_msgs::MessageAddress address;
    address.header = cloud->header;
    address.topic = cloud_topic_;
    address.address = reinterpret_cast<std::uintptr_t>(cloud.get());
    address_pub_.publish(address);
  }
  std::lock_guard<std::mutex> lock(stats_mutex_);
  stats_.cloudReceived();
}

void MapServerNodelet::frameCallback(const sensor_msgs::PointCloud2ConstPtr& cloud,
                                     const geometry_msgs::PoseStampedConstPtr& pose) {
  bool dropped = false;
  ros::Time dropped_stamp;
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    if (pending_.size() >= kMaxPendingFrames) {
      dropped_stamp = pending_.front().cloud->header.stamp;
      pending_.pop_front();
      dropped = true;
    }
    pending_.push_back({cloud, pose});
  }
  wake_.notify_one();
  if (dropped) acknowledge(dropped_stamp);
  std::lock_guard<std::mutex> lock(stats_mutex_);
  stats_.frameSynced(dropped);
}

void MapServerNodelet::graphCallback(const kinect_vo_msgs::KeyframeGraphConstPtr& msg) {
  const std::string corrected_frame = convert::normaliseFrameId(msg->header.frame_id);
  const std::string fixed_frame = convert::normaliseFrameId(msg->fixed_frame);
  std::string problem;
  KeyframePoses graph;
  if (corrected_frame.empty())
    problem = "it has no header.frame_id (the corrected frame its poses are in)";
  else if (fixed_frame != settings_.frame_id)
    problem = "its fixed_frame '" + withoutControlCharacters(fixed_frame) + "' is not frame_id '" + settings_.frame_id +
              "' (the frame of " + pose_topic_ + ")";
  else
    problem = convert::toKeyframePoses(*msg, graph);
  if (!problem.empty()) {
    ++graphs_refused_;
    // The graph's text comes from a peer; the throttle keys on it, so a flood of different ones stays throttled.
    if (graph_throttle_.shouldReport(problem, std::chrono::steady_clock::now()))
      NODELET_WARN("keyframe graph of revision %llu ignored (the map and its keyframes are unchanged): %s",
                   static_cast<unsigned long long>(msg->revision), withoutControlCharacters(problem).c_str());
    return;
  }
  ++graphs_received_;
  const KeyframeStore::GraphChange change = follower_->setGraph(std::move(graph));
  bool frame_changed = false;
  {
    std::unique_lock<std::shared_mutex> write(map_mutex_);
    if (map_frame_ != corrected_frame) {
      map_frame_ = corrected_frame;
      ++map_revision_;
      frame_changed = true;
    }
  }
  if (frame_changed) {
    NODELET_INFO("keyframe graph received: the map is in %s from now on (live frames at its correction)",
                 corrected_frame.c_str());
    requestPublish();
  }
  if (change.moved && !settings_.rebuild)
    NODELET_INFO_THROTTLE(30.0, "keyframe poses moved (revision %llu); rebuild/enabled is off: only save_map rebuilds",
                          static_cast<unsigned long long>(msg->revision));
}

void MapServerNodelet::acknowledge(const ros::Time& stamp) {
  std_msgs::Header taken;
  taken.stamp = stamp;
  taken.frame_id = settings_.frame_id;
  taken_pub_.publish(taken);
}

void MapServerNodelet::requestPublish() {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    publish_requested_ = true;
  }
  wake_.notify_one();
}

void MapServerNodelet::workerLoop() {
  if (!settings_.map_file.empty()) {
    try {
      loadMapFile();
    } catch (const std::exception& e) {
      NODELET_ERROR("cannot load map_file %s: %s; starting with an empty map", settings_.map_file.c_str(), e.what());
    }
  }
  map_ready_ = true;

  using Clock = std::chrono::steady_clock;
  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(settings_.publish_period));
  auto next_publish = Clock::now();
  std::unique_lock<std::mutex> lock(queue_mutex_);
  while (!stop_) {
    wake_.wait_until(lock, next_publish, [this] { return stop_ || !pending_.empty() || publish_requested_; });
    if (stop_) break;
    if (!pending_.empty()) {
      const Frame frame = std::move(pending_.front());
      pending_.pop_front();
      lock.unlock();
      // Whatever escapes one frame (OctoMap's bad_alloc, a check this code lacks) costs that frame,
      // never the worker: without it the manager and every nodelet in it would terminate.
      try {
        insertFrame(frame);
      } catch (const std::exception& e) {
        refuseFrame(frame.cloud->header.stamp, std::string("failed: ") + e.what());
      } catch (...) {
        refuseFrame(frame.cloud->header.stamp, "failed: unknown exception");
      }
      acknowledge(frame.cloud->header.stamp);
      lock.lock();
    }
    const auto now = Clock::now();
    if (publish_requested_ || now >= next_publish) {
      publish_requested_ = false;
      lock.unlock();
      try {
        publishOutdated();
      } catch (const std::exception& e) {
        NODELET_ERROR_THROTTLE(5.0, "publishing the map failed: %s", e.what());
      } catch (...) {
        NODELET_ERROR_THROTTLE(5.0, "publishing the map failed: unknown exception");
      }
      lock.lock();
      next_publish = now + period;
    }
  }
}

void MapServerNodelet::loadMapFile() {
  std::unique_lock<std::shared_mutex> write(map_mutex_);
  const std::string why = map_->load(settings_.map_file);
  if (!why.empty()) {
    NODELET_ERROR("cannot load map_file: %s; starting with an empty map", why.c_str());
    return;
  }
  ++map_revision_;
  const LeafCounts counts = map_->leafCounts();
  NODELET_INFO("loaded %s: resolution %.3f m, %zu occupied and %zu free leaves", settings_.map_file.c_str(),
               map_->resolution(), counts.occupied, counts.free);
  if (std::abs(map_->resolution() - settings_.map.resolution) > 1e-9)
    NODELET_WARN("map_file has resolution %.3f m, parameter resolution is %.3f m: the file's is used",
                 map_->resolution(), settings_.map.resolution);
}

void MapServerNodelet::insertFrame(const Frame& frame) {
  const sensor_msgs::PointCloud2& cloud = *frame.cloud;
  std::string problem;
  const std::string pose_frame = convert::normaliseFrameId(frame.pose->header.frame_id);
  const std::string cloud_frame = convert::normaliseFrameId(cloud.header.frame_id);
  convert::CloudView view;
  Eigen::Isometry3d fixed_T_sensor, world_T_sensor;
  // Frame ids come from any peer: without control characters they cannot forge log lines.
  if (pose_frame != settings_.frame_id)
    problem = "the pose is in frame '" + withoutControlCharacters(pose_frame) + "', not in the fixed frame '" +
              settings_.frame_id + "' (frame_id)";
  else if (!settings_.sensor_frame_id.empty() && cloud_frame != settings_.sensor_frame_id)
    problem = "the cloud is in frame '" + withoutControlCharacters(cloud_frame) + "', not in '" +
              settings_.sensor_frame_id + "' (sensor_frame_id)";
  else
    problem = convert::toIsometry(frame.pose->pose, fixed_T_sensor);
  // With a keyframe graph the map is in its corrected frame: the frame goes in at the latest correction.
  if (problem.empty()) world_T_sensor = follower_->toMap(fixed_T_sensor);
  if (problem.empty()) {
    std::shared_lock<std::shared_mutex> read(map_mutex_);
    problem = map_->checkSensorPose(world_T_sensor);
  }
  if (problem.empty()) problem = convert::viewXyz(cloud, view);
  if (!problem.empty()) {
    refuseFrame(cloud.header.stamp, "skipped: " + problem);
    return;
  }

  // Filtered before the lock: the kept cloud is what a rebuild inserts for this frame if it becomes a keyframe
  // or arrives while a rebuild runs.
  std::vector<float> kept = follower_->filter(view.xyz, view.count, view.stride_floats);
  InsertStats stats;
  double elapsed_ms = 0.0;
  {
    std::unique_lock<std::shared_mutex> write(map_mutex_);
    const auto start = std::chrono::steady_clock::now();
    stats = map_->insertCloud(view.xyz, view.count, view.stride_floats, world_T_sensor);
    const auto elapsed = std::chrono::steady_clock::now() - start;
    elapsed_ms = std::chrono::duration<double, std::milli>(elapsed).count();
    // Under the same lock: the order of the kept frames is the order they went into the map.
    follower_->frameInserted(cloud.header.stamp.toSec(), fixed_T_sensor, std::move(kept));
    last_stamp_ = cloud.header.stamp;
    ++map_revision_;
  }
  if (stats.points_in > 0 && stats.points_inserted == 0)
    warnAboutFrame(cloud.header.stamp, "inserted nothing: every point is invalid or nearer than min_range");

  std::lock_guard<std::mutex> lock(stats_mutex_);
  stats_.frameInserted(elapsed_ms);
}

void MapServerNodelet::refuseFrame(const ros::Time& stamp, const std::string& problem) {
  warnAboutFrame(stamp, problem);
  std::lock_guard<std::mutex> lock(stats_mutex_);
  stats_.frameRejected();
}

void MapServerNodelet::warnAboutFrame(const ros::Time& stamp, const std::string& problem) {
  if (!problem_throttle_.shouldReport(problem, std::chrono::steady_clock::now())) return;
  NODELET_WARN("frame of %.3f s %s", stamp.toSec(), problem.c_str());
}

std_msgs::Header MapServerNodelet::mapHeader() const {
  std_msgs::Header header;
  header.frame_id = map_frame_;
  // The map is current as of the last inserted cloud; that stamp also works when a bag is replayed.
  header.stamp = last_stamp_.isZero() ? ros::Time::now() : last_stamp_;
  return header;
}

void MapServerNodelet::publishOutdated() {
  MapOutputs::Built built;
  {
    std::shared_lock<std::shared_mutex> read(map_mutex_);
    const std::uint64_t revision = map_revision_;
    built = outputs_->build(*map_, revision, window_revision_, projected_min_z_, projected_max_z_, mapHeader());
    if (counted_revision_ != revision) {
      const LeafCounts counts = map_->leafCounts();
      const std::size_t memory = map_->memoryUsage();
      counted_revision_ = revision;
      std::lock_guard<std::mutex> lock(stats_mutex_);
      stats_.setMapSize(counts, memory);
    }
  }
  if (!built.grid_problem.empty())
    NODELET_WARN_THROTTLE(30.0, "projected_map: %s (an empty grid is published)", built.grid_problem.c_str());
  outputs_->publish(built);
}

}  // namespace octomap_sink

PLUGINLIB_EXPORT_CLASS(octomap_sink::MapServerNodelet, nodelet::Nodelet)
