#include "octomap_sink/ros/map_server_settings.h"

#include <cstdarg>
#include <cstdio>
#include <cstdlib>

#include "octomap_sink/safe_files.h"
#include "octomap_sink/ros/conversions.h"

namespace octomap_sink {
namespace {
__attribute__((format(printf, 2, 3))) void warn(std::vector<std::string>& warnings, const char* format, ...) {
  char line[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(line, sizeof(line), format, args);
  va_end(args);
  warnings.emplace_back(line);
}

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The defaults are MapServerSettings' own (one place).
const MapServerSettings kDefaults;
}  // namespace

std::string expandHome(const std::string& path) {
  const char* home = std::getenv("HOME");
  if (home != nullptr && path.size() >= 2 && path[0] == '~' && path[1] == '/') return home + path.substr(1);
  return path;
}

MapServerSettings loadMapServerSettings(const ros::NodeHandle& pnh, std::vector<std::string>& warnings,
                                        std::vector<std::string>& errors) {
  MapServerSettings s;
  MapParams p;
  pnh.param("resolution", p.resolution, p.resolution);
  pnh.param("max_range", p.max_range, p.max_range);
  pnh.param("min_range", p.min_range, p.min_range);
  pnh.param("prob_hit", p.prob_hit, p.prob_hit);
  pnh.param("prob_miss", p.prob_miss, p.prob_miss);
  pnh.param("clamping_thres_min", p.clamping_thres_min, p.clamping_thres_min);
  pnh.param("clamping_thres_max", p.clamping_thres_max, p.clamping_thres_max);
  pnh.param("discretize", p.discretize, p.discretize);
  pnh.param("downsample", p.downsample, p.downsample);
  const std::string why = p.validate();
  if (why.empty())
    s.map = p;
  else
    errors.push_back("map parameters rejected (" + why + "): using the defaults for all of them");

  KeyframeStoreParams k;
  pnh.param("keyframes/voxel", k.voxel, k.voxel);
  int max_points = int(k.max_points);
  pnh.param("keyframes/max_points", max_points, max_points);
  k.max_points = max_points < 1 ? 0 : std::size_t(max_points);
  pnh.param("keyframes/ring_seconds", k.ring_seconds, k.ring_seconds);
  const std::string keyframes_why = k.validate();
  if (keyframes_why.empty())
    s.keyframes = k;
  else
    errors.push_back("keyframe parameters rejected (" + keyframes_why + "): using the defaults for all of them");
  pnh.param("rebuild/enabled", s.rebuild, s.rebuild);

  pnh.param("frame_id", s.frame_id, s.frame_id);
  s.frame_id = convert::normaliseFrameId(s.frame_id);
  if (s.frame_id.empty()) {
    warn(warnings, "frame_id is empty: using odom");
    s.frame_id = "odom";
  }
  pnh.param("sensor_frame_id", s.sensor_frame_id, s.sensor_frame_id);
  s.sensor_frame_id = convert::normaliseFrameId(s.sensor_frame_id);

  pnh.param("publish_period", s.publish_period, s.publish_period);
  if (!(s.publish_period > 0.0)) {
    warn(warnings, "publish_period must be > 0 s, got %g: using %g s", s.publish_period, kDefaults.publish_period);
    s.publish_period = kDefaults.publish_period;
  }
  pnh.param("queue_size", s.queue_size, s.queue_size);
  if (s.queue_size < 1) {
    warn(warnings, "queue_size must be >= 1, got %d: using 1", s.queue_size);
    s.queue_size = 1;
  }

  double min_z = kDefaults.projected_min_z, max_z = kDefaults.projected_max_z;
  pnh.param("projected_min_z", min_z, min_z);
  pnh.param("projected_max_z", max_z, max_z);
  if (!(min_z <= max_z)) {
    warn(warnings, "projected_min_z (%g m) is above projected_max_z (%g m): using %g..%g m", min_z, max_z,
         kDefaults.projected_min_z, kDefaults.projected_max_z);
    min_z = kDefaults.projected_min_z;
    max_z = kDefaults.projected_max_z;
  }
  s.projected_min_z = min_z;
  s.projected_max_z = max_z;
  if (s.map.max_range > 0.0 && min_z > s.map.max_range)
    warn(warnings, "projected_min_z (%g m) is beyond max_range (%g m): projected_map may stay empty", min_z,
         s.map.max_range);

  pnh.param("debug/publish_addresses", s.debug_addresses, s.debug_addresses);

  pnh.param("map_file", s.map_file, s.map_file);
  s.map_file = expandHome(s.map_file);
  pnh.param("save_on_shutdown", s.save_on_shutdown, s.save_on_shutdown);
  s.save_on_shutdown = expandHome(s.save_on_shutdown);
  pnh.param("output_directory", s.output_directory, std::string());
  s.output_directory = expandHome(s.output_directory);
  if (s.output_directory.empty()) s.output_directory = defaultOutputDirectory();
  const bool known_type = endsWith(s.save_on_shutdown, ".bt") || endsWith(s.save_on_shutdown, ".ot");
  if (!s.save_on_shutdown.empty() && !known_type)
    warn(warnings, "save_on_shutdown %s does not end in .bt or .ot: nothing will be saved", s.save_on_shutdown.c_str());
  return s;
}

std::string describe(const MapServerSettings& s) {
  char line[1024];
  std::snprintf(line, sizeof(line),
                "resolution %.3f m, range %.2f..%.2f m, prob_hit %.2f, prob_miss %.2f, clamping %.2f..%.2f, "
                "discretize %s, downsample %s; frame_id %s, sensor_frame_id %s; projected_map z %.2f..%.2f m; "
                "map_file %s; save_on_shutdown %s; output_directory %s; keyframe clouds at %.3f m, at most %zu "
                "points, ring %.1f s, background rebuild %s%s",
                s.map.resolution, s.map.min_range, s.map.max_range, s.map.prob_hit, s.map.prob_miss,
                s.map.clamping_thres_min, s.map.clamping_thres_max, s.map.discretize ? "on" : "off",
                s.map.downsample ? "on" : "off", s.frame_id.c_str(),
                s.sensor_frame_id.empty() ? "(any)" : s.sensor_frame_id.c_str(), s.projected_min_z, s.projected_max_z,
                s.map_file.empty() ? "(none)" : s.map_file.c_str(),
                s.save_on_shutdown.empty() ? "(off)" : s.save_on_shutdown.c_str(), s.output_directory.c_str(),
                s.keyframes.voxel, s.keyframes.max_points, s.keyframes.ring_seconds, s.rebuild ? "on" : "off",
                s.debug_addresses ? "; debug: publishing received cloud addresses" : "");
  return line;
}
}  // namespace octomap_sink
