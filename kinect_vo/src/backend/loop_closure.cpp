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

#include "kinect_vo/matching.h"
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
  if (solver.info() == Eigen::Success) best = std::max(best, support(solver.eigenvectors().col(0), mean, nullptr));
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
  if (query.features.descriptors.cols != candidate.features.descriptors.cols) return reject("descriptor widths differ");

  const std::vector<RatioMatch> matches =
      matchWithRatio(query.features.descriptors, candidate.features.descriptors, params.max_distance, params.ratio);
  out.matches = static_cast<int>(matches.size());
  const bool guided = params.guided_radius > 0.0;
  // With a guided stage the first estimate only has to be good enough to guide it.
  const int first_inliers = guided ? std::max(3, std::min(params.min_ransac_inliers, min_inliers)) : min_inliers;
  if (out.matches < first_inliers) return reject("too few matches: " + std::to_string(out.matches));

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
  ransac_params.min_correspondences = first_inliers;
  ransac_params.min_inliers = first_inliers;
  ransac_params.early_stop = RansacParams::EarlyStop::kAdaptive;
  ransac_params.seed = static_cast<std::uint32_t>(params.seed);
  RigidRansac ransac(ransac_params);  // a fresh engine per call: the answer depends on the pair and the seed only
  const RansacResult fit = ransac.estimate(src, dst);
  out.ransac_inliers = static_cast<int>(fit.inliers.size());
  if (!fit.valid || !fit.transform.matrix().allFinite())
    return reject("no consistent motion among " + std::to_string(out.matches) + " matches (" +
                  std::to_string(out.ransac_inliers) + " RANSAC inliers)");

  // Refinement: the candidate's points are the "world", the query's pixels and depths the measurements.
  const CameraModel& cam = query.camera;
  RefineParams refine = params.refine;
  refine.enabled = true;
  std::vector<Eigen::Vector2f> query_pixels;  // the pixel the back-projection used (undistorted if it was)
  query_pixels.reserve(query.features.size());
  for (const Eigen::Vector3f& p : query.features.points)
    query_pixels.emplace_back(cam.fx * p.x() / p.z() + cam.cx, cam.fy * p.y() / p.z() + cam.cy);
  auto observationsOf = [&](const std::vector<RatioMatch>& list) {
    std::vector<PointObservation> obs;
    obs.reserve(list.size());
    for (const RatioMatch& m : list) {
      PointObservation o;
      o.world = candidate.features.points[m.train].cast<double>();
      o.pixel = query_pixels[m.query].cast<double>();
      o.depth = query.features.points[m.query].z();
      o.pixel_sigma =
          refine.pixel_sigma * std::pow(params.pyramid_scale, std::max(0, query.features.keypoints[m.query].octave));
      obs.push_back(o);
    }
    return obs;
  };
  auto subset = [](const std::vector<PointObservation>& all, const std::vector<int>& indices) {
    std::vector<PointObservation> s;
    s.reserve(indices.size());
    for (int i : indices) s.push_back(all[i]);
    return s;
  };
  const NoiseScales unit;
  auto gate_scales = [&](const RefineResult& r) { return refine.scaled_inlier_gate ? r.scales : unit; };
  // Refine on `seed` (indices into `obs`) from `start`, then once more on every observation the refined pose
  // explains (RANSAC's 3D threshold is loose at depth); `inliers` are those of the final pose.
  auto refineOn = [&](const std::vector<PointObservation>& obs, const std::vector<int>& seed,
                      const Eigen::Isometry3d& start, std::vector<int>& inliers) {
    RefineResult r = refinePose(subset(obs, seed), cam, start, refine);
    if (!r.converged) return r;
    inliers = selectInliers(obs, cam, r.world_T_camera, refine, gate_scales(r));
    if (inliers.size() >= 3) {
      const RefineResult again = refinePose(subset(obs, inliers), cam, r.world_T_camera, refine);
      if (again.converged) {
        r = again;
        inliers = selectInliers(obs, cam, r.world_T_camera, refine, gate_scales(r));
      }
    }
    return r;
  };

  std::vector<RatioMatch> final_matches = matches;
  std::vector<PointObservation> observations = observationsOf(matches);
  std::vector<int> inliers;
  RefineResult refined = refineOn(observations, fit.inliers, fit.transform, inliers);
  if (!refined.converged) return reject("refinement failed");
  if (guided) {
    if (static_cast<int>(inliers.size()) < first_inliers)
      return reject("too few inliers to guide matching: " + std::to_string(inliers.size()) + " of " +
                    std::to_string(out.matches) + " matches");
    const Eigen::Isometry3d query_T_candidate = refined.world_T_camera.inverse();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::vector<Eigen::Vector2f> projected;
    projected.reserve(candidate.features.size());
    for (const Eigen::Vector3f& x : candidate.features.points) {
      const Eigen::Vector3d p = query_T_candidate * x.cast<double>();
      projected.push_back(p.z() > 0.1
                              ? Eigen::Vector2f(cam.fx * p.x() / p.z() + cam.cx, cam.fy * p.y() / p.z() + cam.cy)
                              : Eigen::Vector2f(nan, nan));
    }
    std::vector<DescriptorMatch> guided_matches;
    matchDescriptorsGuided(query.features.descriptors, query_pixels, candidate.features.descriptors, projected,
                           params.guided_radius, params.max_distance, guided_matches);
    final_matches.clear();
    for (const DescriptorMatch& m : guided_matches) final_matches.push_back({m.query, m.train, m.distance});
    out.guided_matches = static_cast<int>(final_matches.size());
    if (out.guided_matches < min_inliers)
      return reject("too few guided matches: " + std::to_string(out.guided_matches));
    observations = observationsOf(final_matches);
    // Every guided match is a candidate inlier already (it lies where the first estimate predicts): refine on all.
    std::vector<int> all(observations.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    const RefineResult again = refineOn(observations, all, refined.world_T_camera, inliers);
    if (!again.converged) return reject("refinement on the guided matches failed");
    refined = again;
  }
  out.inliers = static_cast<int>(inliers.size());
  const int judged = static_cast<int>(final_matches.size());
  const double inlier_ratio = static_cast<double>(out.inliers) / std::max(1, judged);
  if (out.inliers < min_inliers)
    return reject("too few inliers: " + std::to_string(out.inliers) + " of " + std::to_string(judged) +
                  (guided ? " guided matches" : " matches"));
  if (inlier_ratio < params.min_inlier_ratio)
    return reject("inlier ratio " + fmt(inlier_ratio, 2) + " below " + fmt(params.min_inlier_ratio, 2));

  std::vector<int> inlier_train;
  inlier_train.reserve(inliers.size());
  for (int i : inliers) inlier_train.push_back(final_matches[i].train);
  out.inlier_extent = principalExtent(candidate.features.points, inlier_train);
  if (!(out.inlier_extent[1] >= params.min_spread))
    return reject("inliers spread " + fmt(out.inlier_extent[1], 3) + " m across their second axis, below " +
                  fmt(params.min_spread, 3) + " m");
  const double translation = refined.world_T_camera.translation().norm();
  if (params.max_translation > 0.0 && !(translation <= params.max_translation))
    return reject("the views are " + fmt(translation, 2) + " m apart, more than " + fmt(params.max_translation, 2) +
                  " m");

  out.off_plane_fraction = offPlaneFraction(candidate.features.points, inlier_train, refine.depth_sigma_at_1m,
                                            params.plane_hypotheses, static_cast<std::uint32_t>(params.seed));
  if (!(out.off_plane_fraction >= params.min_off_plane_fraction))
    return reject("inliers lie on one plane (" + fmt(100.0 * out.off_plane_fraction, 0) + " % off it, below " +
                  fmt(100.0 * params.min_off_plane_fraction, 0) + " %)");

  const Eigen::Matrix<double, 6, 6> twist_information =
      refineInformation(subset(observations, inliers), cam, refined.world_T_camera, refine, refined.scales);
  Information6 information =
      params.information_scale * poseInformationInWorld(twist_information, refined.world_T_camera);
  const Eigen::LLT<Information6> llt(information);
  if (!information.allFinite() || llt.info() != Eigen::Success || !(params.information_scale > 0.0))
    return reject("information not positive definite");
  const double ft = std::max(0.0, params.floor_translation_sigma), fr = std::max(0.0, params.floor_rotation_sigma);
  if (ft > 0.0 || fr > 0.0) {
    Information6 covariance = llt.solve(Information6::Identity());
    covariance.diagonal().head<3>().array() += ft * ft;
    covariance.diagonal().tail<3>().array() += fr * fr;
    covariance = 0.5 * (covariance + covariance.transpose());
    const Eigen::LLT<Information6> floored(covariance);
    if (floored.info() != Eigen::Success) return reject("covariance not positive definite");
    information = floored.solve(Information6::Identity());
    information = 0.5 * (information + information.transpose());
    if (!information.allFinite() || Eigen::LLT<Information6>(information).info() != Eigen::Success)
      return reject("information not positive definite");
  }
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
