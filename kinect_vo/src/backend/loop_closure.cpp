#include "kinect_vo/loop_closure.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <limits>
#include <random>
#include <string>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <opencv2/core/hal/hal.hpp>

#include "kinect_vo/rigid_ransac.h"

namespace kinect_vo {
namespace {

struct RatioMatch {
  int query = -1, train = -1, distance = 0;
};

// Nearest candidate descriptor for every query descriptor, kept when it beats the second nearest by `ratio` and
// is within max_distance; a candidate descriptor claimed by several queries goes to the closest (ties: none).
// matching.h's matchers keep the nearest only: between frames far apart in time, a descriptor whose second
// nearest is almost as close (repeated texture) is as likely a wrong match as a right one.
// The two nearest train descriptors' distances (first <= second) and the first's index, over 256-bit descriptors as
// four 64-bit words (hardware popcount), or any width through OpenCV's kernel.
__attribute__((target("popcnt"))) void twoNearest256(const cv::Mat& train, const std::uint64_t* qd, int& first,
                                                     int& second, int& first_train) {
  for (int t = 0; t < train.rows; ++t) {
    const std::uint64_t* td = train.ptr<std::uint64_t>(t);
    const int d = __builtin_popcountll(qd[0] ^ td[0]) + __builtin_popcountll(qd[1] ^ td[1]) +
                  __builtin_popcountll(qd[2] ^ td[2]) + __builtin_popcountll(qd[3] ^ td[3]);
    if (d < first) {
      second = first;
      first = d;
      first_train = t;
    } else if (d < second) {
      second = d;
    }
  }
}

void twoNearestGeneric(const cv::Mat& train, const uchar* qd, int cols, int& first, int& second, int& first_train) {
  for (int t = 0; t < train.rows; ++t) {
    const int d = cv::hal::normHamming(qd, train.ptr<uchar>(t), cols);
    if (d < first) {
      second = first;
      first = d;
      first_train = t;
    } else if (d < second) {
      second = d;
    }
  }
}

std::vector<RatioMatch> matchWithRatio(const cv::Mat& query, const cv::Mat& train, int max_distance, double ratio) {
  std::vector<RatioMatch> best(static_cast<std::size_t>(query.rows));
  // Rows of a continuous CV_8U matrix of 32 columns are 8-byte aligned whenever the data pointer is.
  const bool fast = query.cols == 32 && train.cols == 32 && query.isContinuous() && train.isContinuous() &&
                    reinterpret_cast<std::uintptr_t>(query.data) % 8 == 0 &&
                    reinterpret_cast<std::uintptr_t>(train.data) % 8 == 0 && __builtin_cpu_supports("popcnt");
  for (int q = 0; q < query.rows; ++q) {
    int first = std::numeric_limits<int>::max(), second = first, first_train = -1;
    if (fast)
      twoNearest256(train, query.ptr<std::uint64_t>(q), first, second, first_train);
    else
      twoNearestGeneric(train, query.ptr<uchar>(q), query.cols, first, second, first_train);
    const bool distinct = ratio <= 0.0 || second == std::numeric_limits<int>::max() ||
                          static_cast<double>(first) < ratio * static_cast<double>(second);
    if (first_train >= 0 && first <= max_distance && distinct) best[q] = {q, first_train, first};
  }
  // One query per candidate descriptor.
  std::vector<int> owner(static_cast<std::size_t>(train.rows), -1);
  std::vector<bool> tied(static_cast<std::size_t>(train.rows), false);
  for (const RatioMatch& m : best) {
    if (m.train < 0) continue;
    int& o = owner[m.train];
    if (o < 0 || m.distance < best[o].distance) {
      o = m.query;
      tied[m.train] = false;
    } else if (m.distance == best[o].distance) {
      tied[m.train] = true;
    }
  }
  std::vector<RatioMatch> out;
  for (const RatioMatch& m : best)
    if (m.train >= 0 && owner[m.train] == m.query && !tied[m.train]) out.push_back(m);
  return out;
}

std::string checkFeatures(const LoopKeyframe& k, const char* which) {
  const FeatureSet& f = k.features;
  if (f.points.size() != f.keypoints.size() || f.descriptors.rows != static_cast<int>(f.keypoints.size()))
    return std::string(which) + "'s feature arrays disagree in length";
  if (f.size() > 0 && f.descriptors.depth() != CV_8U) return std::string(which) + "'s descriptors are not binary";
  for (std::size_t i = 0; i < f.points.size(); ++i)
    if (!f.points[i].allFinite() || !(f.points[i].z() > 0.0f))
      return std::string(which) + "'s point " + std::to_string(i) + " has no positive finite depth";
  return "";
}

// Standard deviations along the principal axes of the points, largest first [m].
Eigen::Vector3d principalExtent(const std::vector<Eigen::Vector3f>& points, const std::vector<int>& indices) {
  if (indices.size() < 3) return Eigen::Vector3d::Zero();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : indices) mean += points[i].cast<double>();
  mean /= static_cast<double>(indices.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (int i : indices) {
    const Eigen::Vector3d d = points[i].cast<double>() - mean;
    covariance.noalias() += d * d.transpose();
  }
  covariance /= static_cast<double>(indices.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d ascending = solver.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return {ascending[2], ascending[1], ascending[0]};
}

// The fraction of the points (indices into `points`) farther from their dominant plane than the depth noise allows:
// the best-supported of `hypotheses` 3-point planes, refit on its support by least squares, then counted again.
double offPlaneFraction(const std::vector<Eigen::Vector3f>& points, const std::vector<int>& indices,
                        double depth_sigma_at_1m, int hypotheses, std::uint32_t seed) {
  const int n = static_cast<int>(indices.size());
  if (n < 4) return 0.0;
  std::vector<double> tolerance(indices.size());
  for (int k = 0; k < n; ++k) {
    const double z = points[indices[k]].z();
    tolerance[k] = std::max(0.01, 3.0 * depth_sigma_at_1m * z * z);
  }
  auto support = [&](const Eigen::Vector3d& normal, const Eigen::Vector3d& origin, std::vector<int>* on) {
    int count = 0;
    for (int k = 0; k < n; ++k) {
      if (std::abs(normal.dot(points[indices[k]].cast<double>() - origin)) <= tolerance[k]) {
        ++count;
        if (on) on->push_back(k);
      }
    }
    return count;
  };
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  int best = -1;
  Eigen::Vector3d best_normal = Eigen::Vector3d::UnitZ(), best_origin = Eigen::Vector3d::Zero();
  for (int h = 0; h < hypotheses; ++h) {
    const Eigen::Vector3d a = points[indices[pick(rng)]].cast<double>(), b = points[indices[pick(rng)]].cast<double>(),
                          c = points[indices[pick(rng)]].cast<double>();
    const Eigen::Vector3d normal = (b - a).cross(c - a);
    if (!(normal.norm() > 1e-4)) continue;  // coincident or collinear draws
    const int count = support(normal.normalized(), a, nullptr);
    if (count > best) {
      best = count;
      best_normal = normal.normalized();
      best_origin = a;
    }
  }
  if (best < 3) return 1.0;  // no plane through any three of them: nothing planar about the set
  std::vector<int> on;
  support(best_normal, best_origin, &on);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int k : on) mean += points[indices[k]].cast<double>();
  mean /= static_cast<double>(on.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (int k : on) {
    const Eigen::Vector3d d = points[indices[k]].cast<double>() - mean;
    covariance.noalias() += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
  if (solver.info() == Eigen::Success)
    best = std::max(best, support(solver.eigenvectors().col(0), mean, nullptr));
  return 1.0 - static_cast<double>(best) / n;
}

std::string fmt(double value, int decimals) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  return buffer;
}

LoopVerification verify(const LoopKeyframe& query, const LoopKeyframe& candidate, const LoopVerifyParams& params) {
  LoopVerification out;
  auto reject = [&](std::string reason) {
    out.accepted = false;
    out.reason = std::move(reason);
    out.candidate_T_query = Eigen::Isometry3d::Identity();
    out.information = Information6::Identity();
    return out;
  };
  for (const auto& [keyframe, which] : {std::pair<const LoopKeyframe*, const char*>{&query, "query"},
                                        std::pair<const LoopKeyframe*, const char*>{&candidate, "candidate"}}) {
    const std::string problem = checkFeatures(*keyframe, which);
    if (!problem.empty()) return reject(problem);
  }
  const std::string camera_problem = query.camera.validate();
  if (!camera_problem.empty()) return reject("query camera: " + camera_problem);
  const int min_inliers = std::max(params.min_inliers, 3);
  if (static_cast<int>(query.features.size()) < min_inliers ||
      static_cast<int>(candidate.features.size()) < min_inliers)
    return reject("too few features (" + std::to_string(query.features.size()) + " and " +
                  std::to_string(candidate.features.size()) + ")");
  if (query.features.descriptors.cols != candidate.features.descriptors.cols)
    return reject("descriptor widths differ");

  const std::vector<RatioMatch> matches =
      matchWithRatio(query.features.descriptors, candidate.features.descriptors, params.max_distance, params.ratio);
  out.matches = static_cast<int>(matches.size());
  if (out.matches < min_inliers) return reject("too few matches: " + std::to_string(out.matches));

  // query point -> candidate point: RANSAC's transform is candidate_T_query.
  std::vector<Eigen::Vector3f> src, dst;
  src.reserve(matches.size());
  dst.reserve(matches.size());
  for (const RatioMatch& m : matches) {
    src.push_back(query.features.points[m.query]);
    dst.push_back(candidate.features.points[m.train]);
  }
  RansacParams ransac_params;
  ransac_params.base_size = std::max(3, params.ransac_base_size);
  ransac_params.inlier_threshold = params.inlier_threshold;
  ransac_params.max_iterations = std::max(1, params.ransac_iterations);
  ransac_params.min_iterations = std::min(60, ransac_params.max_iterations);
  ransac_params.min_correspondences = min_inliers;
  ransac_params.min_inliers = min_inliers;
  ransac_params.early_stop = RansacParams::EarlyStop::kAdaptive;
  ransac_params.seed = static_cast<std::uint32_t>(params.seed);
  RigidRansac ransac(ransac_params);  // a fresh engine per call: the answer depends on the pair and the seed only
  const RansacResult fit = ransac.estimate(src, dst);
  out.ransac_inliers = static_cast<int>(fit.inliers.size());
  if (!fit.valid || !fit.transform.matrix().allFinite())
    return reject("no consistent motion among " + std::to_string(out.matches) + " matches (" +
                  std::to_string(out.ransac_inliers) + " RANSAC inliers)");

  // Refinement: the candidate's points are the "world", the query's pixels and depths the measurements.
  std::vector<PointObservation> observations;
  observations.reserve(matches.size());
  const CameraModel& cam = query.camera;
  RefineParams refine = params.refine;
  refine.enabled = true;
  for (const RatioMatch& m : matches) {
    PointObservation o;
    o.world = candidate.features.points[m.train].cast<double>();
    // The pixel the back-projection used (undistorted when the front-end undistorts), as the refiner projects.
    const Eigen::Vector3f& p = query.features.points[m.query];
    o.pixel = Eigen::Vector2d(cam.fx * p.x() / p.z() + cam.cx, cam.fy * p.y() / p.z() + cam.cy);
    o.depth = p.z();
    o.pixel_sigma = refine.pixel_sigma * std::pow(params.pyramid_scale, std::max(0, query.features.keypoints[m.query].octave));
    observations.push_back(o);
  }
  auto subset = [&](const std::vector<int>& indices) {
    std::vector<PointObservation> s;
    s.reserve(indices.size());
    for (int i : indices) s.push_back(observations[i]);
    return s;
  };
  const NoiseScales unit;
  RefineResult refined = refinePose(subset(fit.inliers), cam, fit.transform, refine);
  if (!refined.converged) return reject("refinement failed");
  auto gate_scales = [&](const RefineResult& r) { return refine.scaled_inlier_gate ? r.scales : unit; };
  std::vector<int> inliers = selectInliers(observations, cam, refined.world_T_camera, refine, gate_scales(refined));
  if (static_cast<int>(inliers.size()) >= min_inliers) {
    // Once more on every match the refined pose explains (RANSAC's 3D threshold is loose at depth).
    const RefineResult again = refinePose(subset(inliers), cam, refined.world_T_camera, refine);
    if (again.converged) {
      refined = again;
      inliers = selectInliers(observations, cam, refined.world_T_camera, refine, gate_scales(refined));
    }
  }
  out.inliers = static_cast<int>(inliers.size());
  const double inlier_ratio = static_cast<double>(out.inliers) / out.matches;
  if (out.inliers < min_inliers)
    return reject("too few inliers: " + std::to_string(out.inliers) + " of " + std::to_string(out.matches) +
                  " matches");
  if (inlier_ratio < params.min_inlier_ratio)
    return reject("inlier ratio " + fmt(inlier_ratio, 2) + " below " + fmt(params.min_inlier_ratio, 2));

  std::vector<int> inlier_train;
  inlier_train.reserve(inliers.size());
  for (int i : inliers) inlier_train.push_back(matches[i].train);
  out.inlier_extent = principalExtent(candidate.features.points, inlier_train);
  if (!(out.inlier_extent[1] >= params.min_spread))
    return reject("inliers spread " + fmt(out.inlier_extent[1], 3) + " m across their second axis, below " +
                  fmt(params.min_spread, 3) + " m");
  out.off_plane_fraction = offPlaneFraction(candidate.features.points, inlier_train, refine.depth_sigma_at_1m,
                                            params.plane_hypotheses, static_cast<std::uint32_t>(params.seed));
  if (!(out.off_plane_fraction >= params.min_off_plane_fraction))
    return reject("inliers lie on one plane (" + fmt(100.0 * out.off_plane_fraction, 0) + " % off it, below " +
                  fmt(100.0 * params.min_off_plane_fraction, 0) + " %)");

  const Eigen::Matrix<double, 6, 6> twist_information =
      refineInformation(subset(inliers), cam, refined.world_T_camera, refine, refined.scales);
  Information6 information =
      params.information_scale * poseInformationInWorld(twist_information, refined.world_T_camera);
  const Eigen::LLT<Information6> llt(information);
  if (!information.allFinite() || llt.info() != Eigen::Success || !(params.information_scale > 0.0))
    return reject("information not positive definite");
  out.candidate_T_query = refined.world_T_camera;
  out.information = information;
  out.accepted = true;
  out.reason.clear();
  return out;
}

}  // namespace

LoopVerification verifyLoop(const LoopKeyframe& query, const LoopKeyframe& candidate, const LoopVerifyParams& params) {
  const auto start = std::chrono::steady_clock::now();
  LoopVerification result;
  try {
    result = verify(query, candidate, params);
  } catch (const std::exception& e) {
    result = LoopVerification();
    result.reason = std::string("verification failed: ") + e.what();
  } catch (...) {
    result = LoopVerification();
    result.reason = "verification failed";
  }
  result.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace kinect_vo
