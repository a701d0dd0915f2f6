#include <octomap_sink/map_params.h>

#include <cmath>
#include <sstream>

namespace octomap_sink {
std::string MapParams::validate() const {
  std::ostringstream why;
  // OctoMap's keys are 16 bit, so the map spans 65536 voxels per axis; below 1 mm that is a
  // 65 m cube and almost certainly a unit mistake.
  if (!(std::isfinite(resolution) && resolution >= 0.001))
    why << "resolution must be >= 0.001 m, got " << resolution;
  else if (!std::isfinite(max_range))
    why << "max_range must be finite (<= 0 for no limit), got " << max_range;
  else if (!(std::isfinite(min_range) && min_range >= 0.0))
    why << "min_range must be >= 0 m, got " << min_range;
  else if (max_range > 0.0 && min_range >= max_range)
    why << "min_range (" << min_range << " m) must be below max_range (" << max_range << " m)";
  else if (!(prob_hit > 0.5 && prob_hit < 1.0))
    why << "prob_hit must be in (0.5, 1), got " << prob_hit;
  else if (!(prob_miss > 0.0 && prob_miss < 0.5))
    why << "prob_miss must be in (0, 0.5), got " << prob_miss;
  else if (!(clamping_thres_min > 0.0 && clamping_thres_min < 0.5))
    why << "clamping_thres_min must be in (0, 0.5), got " << clamping_thres_min;
  else if (!(clamping_thres_max > 0.5 && clamping_thres_max < 1.0))
    why << "clamping_thres_max must be in (0.5, 1), got " << clamping_thres_max;
  return why.str();
}

}  // namespace octomap_sink
