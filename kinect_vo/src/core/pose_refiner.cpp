#include "kinect_vo/pose_refiner.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

namespace kinect_vo {
namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// exp of a twist (translation first, rotation second) as a rigid transform.
Eigen::Isometry3d expSE3(const Eigen::Matrix<double, 6, 1>& xi) {
  const Eigen::Vector3d rho = xi.head<3>(), omega = xi.tail<3>();
  const double theta = omega.norm();
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity(), v = Eigen::Matrix3d::Identity();
  if (theta > 1e-12) {
    const Eigen::Matrix3d w = skew(omega / theta);
    r = Eigen::AngleAxisd(theta, omega / theta).toRotationMatrix();
    v += (1 - std::cos(theta)) / theta * w + (theta - std::sin(theta)) / theta * w * w;
  }
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = r;
  t.translation() = v * rho;
  return t;
}

struct Residual {
  Eigen::Vector3d r;              // normalised (u, v, depth) residual [sigmas]
  Eigen::Matrix<double, 3, 6> j;  // d r / d xi
  bool valid = false;
};

Residual residual(const PointObservation& o, const CameraModel& cam, const Eigen::Isometry3d& camera_T_world,
                  const RefineParams& p, const NoiseScales& scales) {
  Residual out;
  const Eigen::Vector3d pc = camera_T_world * o.world;
  if (!(pc.z() > 0.05)) return out;
  const double iz = 1.0 / pc.z();
  const double u = cam.fx * pc.x() * iz + cam.cx, v = cam.fy * pc.y() * iz + cam.cy;
  const double sp = scales.pixel * o.pixel_sigma;
  const double sz = scales.depth * (p.depth_sigma_at_1m * o.depth * o.depth + 1e-4);
  out.r << (u - o.pixel.x()) / sp, (v - o.pixel.y()) / sp, (pc.z() - o.depth) / sz;
  Eigen::Matrix3d d_proj;  // d(u, v, z) / d pc
  d_proj << cam.fx * iz, 0, -cam.fx * pc.x() * iz * iz, 0, cam.fy * iz, -cam.fy * pc.y() * iz * iz, 0, 0, 1;
  d_proj.row(0) /= sp;
  d_proj.row(1) /= sp;
  d_proj.row(2) /= sz;
  Eigen::Matrix<double, 3, 6> d_point;  // d pc / d xi for camera_T_world <- exp(xi) * camera_T_world
  d_point.leftCols<3>().setIdentity();
  d_point.rightCols<3>() = -skew(pc);
  out.j = d_proj * d_point;
  out.valid = out.r.allFinite() && out.j.allFinite();
  return out;
}

double huberWeight(double norm, double k) { return norm <= k ? 1.0 : k / norm; }
double huberCost(double norm, double k) { return norm <= k ? 0.5 * norm * norm : k * (norm - 0.5 * k); }

double totalCost(const std::vector<PointObservation>& obs, const CameraModel& cam, const Eigen::Isometry3d& c_T_w,
                 const RefineParams& p, const NoiseScales& scales) {
  double cost = 0.0;
  for (const PointObservation& o : obs) {
    const Residual r = residual(o, cam, c_T_w, p, scales);
    cost += r.valid ? huberCost(r.r.norm(), p.huber) : huberCost(10.0 * p.huber, p.huber);
  }
  return cost;
}

// Gauss-Newton with Huber weights from camera_T_world; returns the robust cost at the pose it ends on.
double gaussNewton(const std::vector<PointObservation>& observations, const CameraModel& camera,
                   const RefineParams& params, const NoiseScales& scales, Eigen::Isometry3d& camera_T_world,
                   int& iterations) {
  double cost = totalCost(observations, camera, camera_T_world, params, scales);
  for (int it = 0; it < params.iterations; ++it) {
    Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (const PointObservation& o : observations) {
      const Residual r = residual(o, camera, camera_T_world, params, scales);
      if (!r.valid) continue;
      const double w = huberWeight(r.r.norm(), params.huber);
      h.noalias() += w * r.j.transpose() * r.j;
      g.noalias() += w * r.j.transpose() * r.r;
    }
    const Eigen::Matrix<double, 6, 1> step = h.ldlt().solve(-g);
    if (!step.allFinite()) break;
    const Eigen::Isometry3d candidate = expSE3(step) * camera_T_world;
    const double candidate_cost = totalCost(observations, camera, candidate, params, scales);
    ++iterations;
    if (!(candidate_cost <= cost)) break;  // Gauss-Newton overshot: keep the last good pose
    camera_T_world = candidate;
    const double gain = cost - candidate_cost;
    cost = candidate_cost;
    if (step.norm() < 1e-7 || gain < 1e-9 * (1.0 + cost)) break;
  }
  return cost;
}

// 1.4826 x the median of |values|: the standard deviation of a Gaussian, unmoved by a minority of outliers.
double robustScale(std::vector<double>& values) {
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return 1.4826 * *middle;
}

}  // namespace

RefineResult refinePose(const std::vector<PointObservation>& observations, const CameraModel& camera,
                        const Eigen::Isometry3d& world_T_camera, const RefineParams& params) {
  RefineResult result;
  result.world_T_camera = world_T_camera;
  if (observations.size() < 3 || !world_T_camera.matrix().allFinite()) return result;
  Eigen::Isometry3d camera_T_world = world_T_camera.inverse();
  result.initial_cost = totalCost(observations, camera, camera_T_world, params, result.scales);
  double cost = gaussNewton(observations, camera, params, result.scales, camera_T_world, result.iterations);
  if (params.estimate_scales && static_cast<int>(observations.size()) >= kMinObservationsForScales) {
    // The residuals of the first pass, not RANSAC's: its pose error would pass for pixel noise.
    const Eigen::Isometry3d first = camera_T_world.inverse();
    if (first.matrix().allFinite()) {
      result.scales = estimateNoiseScales(observations, camera, first, params);
      cost = gaussNewton(observations, camera, params, result.scales, camera_T_world, result.iterations);
    }
  }
  result.final_cost = cost;
  const Eigen::Isometry3d refined = camera_T_world.inverse();
  if (!refined.matrix().allFinite()) return result;
  result.world_T_camera = refined;
  result.converged = true;
  result.inliers = selectInliers(observations, camera, refined, params, result.scales);
  result.information = refineInformation(observations, camera, refined, params, result.scales);
  return result;
}

Eigen::Matrix<double, 6, 6> refineInformation(const std::vector<PointObservation>& observations,
                                              const CameraModel& camera, const Eigen::Isometry3d& world_T_camera,
                                              const RefineParams& params, const NoiseScales& scales) {
  // The same normal equations as a Gauss-Newton step, at the solution: their matrix is the inverse covariance of
  // the pose when the residuals are whitened by the right sigmas.
  Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
  const Eigen::Isometry3d camera_T_world = world_T_camera.inverse();
  for (const PointObservation& o : observations) {
    const Residual r = residual(o, camera, camera_T_world, params, scales);
    if (!r.valid) continue;
    h.noalias() += huberWeight(r.r.norm(), params.huber) * r.j.transpose() * r.j;
  }
  h = 0.5 * (h + h.transpose());
  if (!h.allFinite()) h.setZero();
  return h;
}

Eigen::Matrix<double, 6, 6> poseInformationInWorld(const Eigen::Matrix<double, 6, 6>& camera_twist_information,
                                                   const Eigen::Isometry3d& world_T_camera) {
  Eigen::Matrix<double, 6, 6> j = Eigen::Matrix<double, 6, 6>::Zero();  // J^-T up to its sign (which cancels)
  j.topLeftCorner<3, 3>() = world_T_camera.linear();
  j.bottomRightCorner<3, 3>().setIdentity();
  Eigen::Matrix<double, 6, 6> out = j * camera_twist_information * j.transpose();
  return 0.5 * (out + out.transpose());
}

std::vector<int> selectInliers(const std::vector<PointObservation>& observations, const CameraModel& camera,
                               const Eigen::Isometry3d& world_T_camera, const RefineParams& params,
                               const NoiseScales& scales) {
  std::vector<int> inliers;
  const Eigen::Isometry3d camera_T_world = world_T_camera.inverse();
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const Residual r = residual(observations[i], camera, camera_T_world, params, scales);
    if (r.valid && r.r.norm() < params.inlier_sigmas) inliers.push_back(static_cast<int>(i));
  }
  return inliers;
}

NoiseScales estimateNoiseScales(const std::vector<PointObservation>& observations, const CameraModel& camera,
                                const Eigen::Isometry3d& world_T_camera, const RefineParams& params,
                                const NoiseScales& scales) {
  std::vector<double> pixel, depth;
  pixel.reserve(2 * observations.size());
  depth.reserve(observations.size());
  const Eigen::Isometry3d camera_T_world = world_T_camera.inverse();
  for (const PointObservation& o : observations) {
    const Residual r = residual(o, camera, camera_T_world, params, scales);
    if (!r.valid) continue;
    pixel.push_back(std::fabs(r.r.x()));
    pixel.push_back(std::fabs(r.r.y()));
    depth.push_back(std::fabs(r.r.z()));
  }
  NoiseScales out = scales;
  if (static_cast<int>(depth.size()) < kMinObservationsForScales) return out;
  const double bound = std::max(1.0, params.scale_bound);
  auto limited = [bound](double s) { return std::isfinite(s) ? std::min(bound, std::max(1.0 / bound, s)) : 1.0; };
  out.pixel = scales.pixel * limited(robustScale(pixel));
  out.depth = scales.depth * limited(robustScale(depth));
  return out;
}

}  // namespace kinect_vo
