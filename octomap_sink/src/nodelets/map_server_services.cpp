// octomap_sink/MapServer: the services (save_map, reset, get_map), reconfigure, diagnostics and the input
// watchdog (see map_server_nodelet.h).
#include "map_server_nodelet.h"

namespace octomap_sink {
namespace {
bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
}  // namespace

std::string MapServerNodelet::saveTo(const OccupancyMap& map, const std::string& path) {
  if (path.empty()) return "no path given";
  if (endsWith(path, ".bt")) return map.saveBt(path);
  if (endsWith(path, ".ot")) return map.saveOt(path);
  return "unknown map file type (expected .bt or .ot): " + path;
}

std::string MapServerNodelet::saveCurrentMap(const std::string& path, std::string& what) {
  if (follower_ && follower_->hasGraph()) {
    // Not the live map: rebuilt here from the keyframe clouds at the latest graph's poses, which depends on
    // nothing but the keyframes and their poses (not on when rebuilds ran or which live frames came between), so
    // it is what kinect_vo_offline --backend on writes for the same frames.
    MapParams params;
    {
      std::shared_lock<std::shared_mutex> read(map_mutex_);
      params = map_->params();
    }
    OccupancyMap rebuilt(params);
    RebuildStats stats;
    std::uint64_t revision = 0;
    follower_->rebuildNow(rebuilt, &stats, &revision);
    const LeafCounts counts = rebuilt.leafCounts();
    what = std::to_string(counts.occupied) + " occupied leaves, rebuilt from " +
           std::to_string(stats.keyframes_inserted) + " keyframe clouds at the keyframe graph's revision " +
           std::to_string(revision);
    return saveTo(rebuilt, path);
  }
  std::shared_lock<std::shared_mutex> read(map_mutex_);
  what = std::to_string(map_->leafCounts().occupied) + " occupied leaves";
  return saveTo(*map_, path);
}

void MapServerNodelet::setUpOutputDirectory() {
  std::error_code error;
  std::filesystem::create_directories(settings_.output_directory, error);
  if (error)
    output_directory_problem_ =
        "cannot create the output directory " + settings_.output_directory + ": " + error.message();
  else if (!std::filesystem::is_directory(settings_.output_directory, error))
    output_directory_problem_ = "the output directory " + settings_.output_directory + " is not a directory";
  if (!output_directory_problem_.empty())
    NODELET_ERROR("%s: save_map and save_on_shutdown will refuse to save", output_directory_problem_.c_str());
}

std::string MapServerNodelet::resolveOutputPath(const std::string& requested, std::string& resolved) const {
  if (!output_directory_problem_.empty()) return output_directory_problem_;
  return resolveInsideDirectory(settings_.output_directory, requested, resolved);
}

namespace {
constexpr const char* kStillLoading = "the map is still being loaded from map_file: try again";
}  // namespace

bool MapServerNodelet::saveMap(kinect_vo_msgs::SaveFile::Request& request,
                               kinect_vo_msgs::SaveFile::Response& response) {
  if (!map_ready_) {
    response.success = false;
    response.message = kStillLoading;
    return true;
  }
  // Any peer may call this service: it writes only inside output_directory (a relative path is
  // relative to it; "..", an absolute path elsewhere or a symlink that leads out are refused).
  std::string path, what;
  std::string why = resolveOutputPath(expandHome(request.path), path);
  if (why.empty()) why = saveCurrentMap(path, what);
  response.success = why.empty();
  if (response.success) {
    response.message = "saved " + path + " (" + what + ")";
    NODELET_INFO("%s", response.message.c_str());
  } else {
    response.message = withoutControlCharacters(why);
    NODELET_WARN("save_map refused: %s", response.message.c_str());
  }
  return true;
}

bool MapServerNodelet::resetMap(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) {
  if (!map_ready_) {
    response.success = false;
    response.message = kStillLoading;
    return true;
  }
  // The keyframe clouds go too (a rebuild would bring the old map back), and a rebuild still running is not
  // swapped in. Before the map's lock: the follower takes it for a swap.
  follower_->clear();
  std::size_t occupied = 0;
  {
    std::unique_lock<std::shared_mutex> write(map_mutex_);
    occupied = map_->leafCounts().occupied;
    map_->reset();
    map_frame_ = settings_.frame_id;
    last_stamp_ = ros::Time();
    ++map_revision_;
  }
  requestPublish();
  response.success = true;
  response.message = "map cleared (it had " + std::to_string(occupied) + " occupied leaves)";
  NODELET_INFO("%s", response.message.c_str());
  return true;
}

bool MapServerNodelet::getMap(kinect_vo_msgs::GetOctomap::Request& request,
                              kinect_vo_msgs::GetOctomap::Response& response) {
  const unsigned depth = request.depth;
  if (!map_ready_) {
    response.success = false;
    response.message = kStillLoading;
    return true;
  }
  if (depth > OccupancyMap::kMaxDepth) {
    response.success = false;
    response.message = "depth must be 0 (full resolution) .. 16, got " + std::to_string(depth);
    return true;
  }
  std::shared_lock<std::shared_mutex> read(map_mutex_);
  const std_msgs::Header header = mapHeader();
  if (depth == 0 || depth == OccupancyMap::kMaxDepth)
    response.map = std::move(*convert::toOctomapMsg(*map_, true, header));
  else
    response.map = std::move(*convert::toOctomapMsg(map_->coarserCopy(depth), true, header));
  response.success = true;
  const unsigned cut = depth == 0 ? OccupancyMap::kMaxDepth : depth;
  response.message =
      "binary map, depth " + std::to_string(cut) + ", " + std::to_string(response.map.data.size()) + " bytes";
  return true;
}

void MapServerNodelet::reconfigure(MapServerConfig& config, uint32_t) {
  {
    std::unique_lock<std::shared_mutex> write(map_mutex_);
    const MapParams& current = map_->params();
    if (config.prob_hit != current.prob_hit || config.prob_miss != current.prob_miss) {
      const std::string why = map_->setProbabilities(config.prob_hit, config.prob_miss);
      if (why.empty()) {
        NODELET_INFO("prob_hit %.3f, prob_miss %.3f from now on", config.prob_hit, config.prob_miss);
      } else {
        NODELET_WARN("%s: keeping prob_hit %.3f, prob_miss %.3f", why.c_str(), current.prob_hit, current.prob_miss);
        config.prob_hit = current.prob_hit;
        config.prob_miss = current.prob_miss;
      }
    }
  }
  if (config.projected_min_z == projected_min_z_ && config.projected_max_z == projected_max_z_) return;
  if (!(config.projected_min_z <= config.projected_max_z)) {
    NODELET_WARN("projected_min_z (%g m) is above projected_max_z (%g m): keeping %g..%g m", config.projected_min_z,
                 config.projected_max_z, projected_min_z_.load(), projected_max_z_.load());
    config.projected_min_z = projected_min_z_;
    config.projected_max_z = projected_max_z_;
    return;
  }
  projected_min_z_ = config.projected_min_z;
  projected_max_z_ = config.projected_max_z;
  ++window_revision_;
  NODELET_INFO("projected_map z window %.2f..%.2f m", config.projected_min_z, config.projected_max_z);
  requestPublish();
}

void MapServerNodelet::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  const MapStatistics::Window w = stats_.takeWindow(ros::WallTime::now().toSec());
  const std::uint64_t new_clouds = w.new_clouds, new_inserted = w.new_inserted, new_rejected = w.new_rejected;

  if (new_rejected > 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN, "frames skipped for bad input (see the log)");
  else if (new_clouds > 0 && new_inserted == 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::WARN,
                   "clouds arrive but none has a pose of the same stamp (tracking lost?)");
  else if (new_inserted > 0)
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "inserting");
  else
    status.summary(diagnostic_msgs::DiagnosticStatus::OK, "idle: no clouds");

  status.add("insertion frequency [Hz]", w.insert_hz);
  status.add("median insertion time [ms]", stats_.medianInsertMs());
  status.add("map memory [MiB]", double(stats_.memoryBytes()) / (1024.0 * 1024.0));
  status.add("occupied voxels", stats_.leafCounts().occupied_voxels);
  status.add("occupied leaves", stats_.leafCounts().occupied);
  status.add("free leaves", stats_.leafCounts().free);
  status.add("clouds received", stats_.cloudsReceived());
  status.add("frames inserted", stats_.framesInserted());
  status.add("frames skipped (bad input)", stats_.framesRejected());
  status.add("frames dropped (worker busy)", stats_.framesDropped());
  status.add("clouds without a pose",
             stats_.cloudsReceived() - std::min(stats_.cloudsReceived(), stats_.framesSynced()));
  status.add("input", cloud_topic_ + " + " + pose_topic_);

  const MapFollower::Status f = follower_->status();
  status.add("keyframe graphs received", graphs_received_.load());
  status.add("keyframe graphs refused (bad input)", graphs_refused_.load());
  status.add("keyframe graph revision", f.graph_revision);
  status.add("map rebuilt at revision", f.map_revision);
  status.add("keyframe clouds kept", f.keyframes);
  status.add("keyframe clouds [MiB]", double(f.keyframe_bytes) / (1024.0 * 1024.0));
  status.add("recent frame clouds kept", f.recent_frames);
  status.add("recent frame clouds [MiB]", double(f.recent_bytes) / (1024.0 * 1024.0));
  status.add("keyframes waiting for their cloud", f.keyframes_waiting);
  status.add("keyframes whose cloud never came", f.keyframes_missed);
  status.add("rebuilds done", f.rebuilds_done);
  status.add("rebuilds cancelled", f.rebuilds_cancelled);
  status.add("rebuilds failed", f.rebuilds_failed);
  status.add("last rebuild time [ms]", f.last_rebuild_ms);
  status.add("last rebuild keyframes", f.last_rebuild_keyframes);
  status.add("frames re-inserted after rebuilds", f.frames_reinserted);
  status.add("frames lost to rebuilds (ring full)", f.held_frames_lost);
  status.add("rebuild thread", f.priority);
  if (!f.last_failure.empty()) status.add("last rebuild failure", f.last_failure);
  if (f.rebuilds_failed > 0 || f.held_frames_lost > 0)
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "map rebuilds failed or lost frames");
  else if (settings_.rebuild && f.priority.rfind("nice", 0) != 0 && f.priority != "starting")
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "the rebuild thread's priority could not be lowered");
}

void MapServerNodelet::checkInput(const ros::WallTimerEvent&) {
  std::uint64_t clouds = 0, synced = 0;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.takeInputCounts(clouds, synced);
  }
  if (clouds == 0)
    NODELET_WARN_THROTTLE(30.0, "no cloud on %s for %.0f s", cloud_topic_.c_str(), kInputTimeout);
  else if (synced == 0)
    NODELET_WARN_THROTTLE(30.0,
                          "clouds arrive on %s but none had a pose of the same stamp on %s for %.0f s "
                          "(tracking lost, or the pose estimator is not running): nothing is inserted",
                          cloud_topic_.c_str(), pose_topic_.c_str(), kInputTimeout);
}

}  // namespace octomap_sink
