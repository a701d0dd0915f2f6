#include "kinect_vo/depth_registration.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace kinect_vo {
namespace {

// A neighbour pair whose depths differ by more than this fraction of the nearer one is an object outline.
constexpr float kDiscontinuity = 0.04f;
// Distances to colour edges are clipped here [px], so a depth edge without a colour twin cannot dominate.
constexpr float kClip = 10.0f;
constexpr int kPointsPerSample = 1500;
// The mapping must shrink the mean edge distance by at least this factor to count as found.
constexpr double kMinImprovement = 0.85;

struct PreparedSample {
  std::vector<cv::Point2f> edges;  // depth-edge pixels [px]
  cv::Mat distance;                // CV_32F distance to the nearest colour edge, clipped [px]
};

PreparedSample prepare(const RegistrationSample& s) {
  PreparedSample out;
  cv::Mat grey;
  if (s.colour.channels() == 3)
    cv::cvtColor(s.colour, grey, cv::COLOR_BGR2GRAY);
  else
    grey = s.colour;
  cv::Mat blurred, edges;
  cv::GaussianBlur(grey, blurred, cv::Size(5, 5), 1.2);
  cv::Canny(blurred, edges, 30, 90);
  cv::distanceTransform(255 - edges, out.distance, cv::DIST_L2, 3);
  cv::min(out.distance, kClip, out.distance);

  std::vector<cv::Point2f> all;
  const cv::Mat& d = s.depth_m;
  for (int r = 0; r + 1 < d.rows; ++r) {
    const float* row = d.ptr<float>(r);
    const float* below = d.ptr<float>(r + 1);
    for (int c = 0; c + 1 < d.cols; ++c) {
      const float a = row[c], right = row[c + 1], down = below[c];
      if (!(a > 0.0f)) continue;
      const bool jump_right = right > 0.0f && std::abs(right - a) > kDiscontinuity * std::min(a, right);
      const bool jump_down = down > 0.0f && std::abs(down - a) > kDiscontinuity * std::min(a, down);
      if (jump_right || jump_down) all.emplace_back(static_cast<float>(c), static_cast<float>(r));
    }
  }
  // An even subsample keeps the cost bounded and the result deterministic.
  const std::size_t step = std::max<std::size_t>(1, all.size() / kPointsPerSample);
  for (std::size_t i = 0; i < all.size(); i += step) out.edges.push_back(all[i]);
  return out;
}

double meanEdgeDistance(const std::vector<PreparedSample>& samples, const DepthToColourMapping& m, int stride = 1) {
  double total = 0.0;
  long count = 0;
  for (const PreparedSample& s : samples) {
    const int w = s.distance.cols, h = s.distance.rows;
    for (std::size_t i = 0; i < s.edges.size(); i += stride) {
      const cv::Point2f& p = s.edges[i];
      const int u = static_cast<int>(std::lround(m.centre_u + (p.x - m.centre_u) / m.scale + m.shift_u));
      const int v = static_cast<int>(std::lround(m.centre_v + (p.y - m.centre_v) / m.scale + m.shift_v));
      if (u < 0 || v < 0 || u >= w || v >= h) continue;
      total += s.distance.at<float>(v, u);
      ++count;
    }
  }
  // Mappings that push most edges out of the image must not win by having few samples.
  long total_points = 0;
  for (const PreparedSample& s : samples) total_points += static_cast<long>((s.edges.size() + stride - 1) / stride);
  if (count < total_points / 2) return kClip;
  return count ? total / count : kClip;
}

void search(const std::vector<PreparedSample>& samples, double scale_lo, double scale_hi, double scale_step,
            double shift_range, double shift_step, int stride, const DepthToColourMapping& centre_of_search,
            DepthToColourMapping& best, double& best_cost) {
  for (double scale = scale_lo; scale <= scale_hi + 1e-9; scale += scale_step)
    for (double du = -shift_range; du <= shift_range + 1e-9; du += shift_step)
      for (double dv = -shift_range; dv <= shift_range + 1e-9; dv += shift_step) {
        DepthToColourMapping m = centre_of_search;
        m.scale = scale;
        m.shift_u = centre_of_search.shift_u + du;
        m.shift_v = centre_of_search.shift_v + dv;
        const double cost = meanEdgeDistance(samples, m, stride);
        if (cost < best_cost) {
          best_cost = cost;
          best = m;
        }
      }
}

}  // namespace

std::string estimateDepthToColour(const std::vector<RegistrationSample>& samples, double centre_u, double centre_v,
                                  RegistrationEstimate& estimate) {
  std::vector<PreparedSample> prepared;
  int points = 0;
  for (const RegistrationSample& s : samples) {
    if (s.colour.empty() || s.depth_m.type() != CV_32FC1 || s.colour.size() != s.depth_m.size()) continue;
    prepared.push_back(prepare(s));
    points += static_cast<int>(prepared.back().edges.size());
  }
  if (points < 500) return "too few depth edges (" + std::to_string(points) + ") to estimate the registration";

  DepthToColourMapping identity;
  identity.centre_u = centre_u;
  identity.centre_v = centre_v;
  const double identity_cost = meanEdgeDistance(prepared, identity);
  // Coarse over a quarter of the points, then fine over all of them around the coarse optimum.
  DepthToColourMapping coarse = identity;
  double coarse_cost = meanEdgeDistance(prepared, identity, 4);
  search(prepared, 0.85, 1.30, 0.01, 24.0, 2.0, 4, identity, coarse, coarse_cost);
  DepthToColourMapping best = coarse;
  double best_cost = meanEdgeDistance(prepared, coarse);
  search(prepared, coarse.scale - 0.015, coarse.scale + 0.015, 0.0025, 2.0, 0.5, 1, coarse, best, best_cost);
  if (identity_cost <= best_cost) {
    best = identity;
    best_cost = identity_cost;
  }

  estimate.mapping = best;
  estimate.edge_distance = best_cost;
  estimate.edge_distance_identity = identity_cost;
  estimate.edge_points = points;
  if (!(best_cost < kMinImprovement * identity_cost))
    return "no mapping fits the depth edges clearly better than none (" + std::to_string(best_cost) + " vs " +
           std::to_string(identity_cost) + " px)";
  return {};
}

void DepthRegistrar::configure(const DepthToColourMapping& m, cv::Size size) {
  mapping_ = m;
  map_u_.create(size, CV_32FC1);
  map_v_.create(size, CV_32FC1);
  for (int v = 0; v < size.height; ++v) {
    float* mu = map_u_.ptr<float>(v);
    float* mv = map_v_.ptr<float>(v);
    for (int u = 0; u < size.width; ++u) {
      // Inverse of colour = centre + (depth - centre) / scale + shift.
      mu[u] = static_cast<float>(m.centre_u + (u - m.shift_u - m.centre_u) * m.scale);
      mv[u] = static_cast<float>(m.centre_v + (v - m.shift_v - m.centre_v) * m.scale);
    }
  }
}

void DepthRegistrar::apply(const cv::Mat& depth_m, cv::Mat& registered) const {
  CV_Assert(depth_m.type() == CV_32FC1 && depth_m.size() == map_u_.size());
  cv::remap(depth_m, registered, map_u_, map_v_, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
}

}  // namespace kinect_vo
