#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "kinect_vo/pose_refiner.h"
#include "synthetic_scene.h"

using kinect_vo::CameraModel;
using kinect_vo::NoiseScales;
using kinect_vo::PointObservation;
using kinect_vo::RefineParams;
using kinect_vo::RefineResult;

namespace {

Eigen::Isometry3d truePose() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(0.15, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(-0.05, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(0.2, -0.03, 0.1);
  return t;
}

// `count` landmarks in front of the camera at truePose(); each observation's pixel and depth carry Gaussian
// noise of pixel_sigma [px] and depth_factor x (0.003 z^2) [m], i.e. depth_factor times the refiner's model.
std::vector<PointObservation> observe(int count, double pixel_sigma, double depth_factor, unsigned seed) {
  const CameraModel cam = kinect_vo::testing::kinectCamera();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(20, cam.width - 20), v(20, cam.height - 20), z(0.8, 3.5);
  std::normal_distribution<double> unit(0.0, 1.0);
  const Eigen::Isometry3d world_T_camera = truePose();
  std::vector<PointObservation> out;
  for (int i = 0; i < count; ++i) {
    const double pu = u(rng), pv = v(rng), pz = z(rng);
    const Eigen::Vector3d camera_point((pu - cam.cx) / cam.fx * pz, (pv - cam.cy) / cam.fy * pz, pz);
    PointObservation o;
    o.world = world_T_camera * camera_point;
    o.pixel = Eigen::Vector2d(pu + pixel_sigma * unit(rng), pv + pixel_sigma * unit(rng));
    o.depth = pz + depth_factor * 0.003 * pz * pz * unit(rng);
    o.pixel_sigma = 1.0;
    out.push_back(o);
  }
  return out;
}

Eigen::Isometry3d perturbed(const Eigen::Isometry3d& pose) {
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  d.linear() = Eigen::AngleAxisd(0.01, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  d.translation() = Eigen::Vector3d(0.02, -0.01, 0.015);
  return pose * d;
}

double translationError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

double rotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / M_PI;
}

TEST(PoseRefinerTest, FixedModelConvergesFromAPerturbedPose) {
  const auto obs = observe(200, 1.0, 1.0, 1);
  RefineParams params;
  const RefineResult r = refinePose(obs, kinect_vo::testing::kinectCamera(), perturbed(truePose()), params);
  ASSERT_TRUE(r.converged);
  EXPECT_LT(translationError(r.world_T_camera, truePose()), 0.003);
  EXPECT_LT(rotationErrorDeg(r.world_T_camera, truePose()), 0.05);
  EXPECT_EQ(r.scales.pixel, 1.0);  // not asked to estimate: the fixed model
  EXPECT_EQ(r.scales.depth, 1.0);
  EXPECT_GT(r.inliers.size(), 190u);
}

TEST(PoseRefinerTest, EstimatedScalesFollowTheNoiseOfTheFrame) {
  const CameraModel cam = kinect_vo::testing::kinectCamera();
  RefineParams params;
  // Pixels twice as noisy as modelled, depth a third as noisy: the estimate finds both ratios.
  const auto obs = observe(400, 2.0, 1.0 / 3.0, 2);
  const NoiseScales s = estimateNoiseScales(obs, cam, truePose(), params);
  EXPECT_NEAR(s.pixel, 2.0, 0.2);
  EXPECT_NEAR(s.depth, 1.0 / 3.0, 0.05);
  // Relative to scales already applied, the estimate is the remaining factor.
  const NoiseScales again = estimateNoiseScales(obs, cam, truePose(), params, s);
  EXPECT_NEAR(again.pixel, s.pixel, 0.01 * s.pixel);
  EXPECT_NEAR(again.depth, s.depth, 0.01 * s.depth);
}

TEST(PoseRefinerTest, EstimatedScalesAreBoundedAndNeedEnoughObservations) {
  const CameraModel cam = kinect_vo::testing::kinectCamera();
  RefineParams params;
  params.scale_bound = 3.0;
  const NoiseScales wild = estimateNoiseScales(observe(200, 20.0, 30.0, 3), cam, truePose(), params);
  EXPECT_DOUBLE_EQ(wild.pixel, 3.0);
  EXPECT_DOUBLE_EQ(wild.depth, 3.0);
  const NoiseScales few =
      estimateNoiseScales(observe(kinect_vo::kMinObservationsForScales - 1, 2.0, 3.0, 4), cam, truePose(), params);
  EXPECT_EQ(few.pixel, 1.0);
  EXPECT_EQ(few.depth, 1.0);
}

// Depth far worse than the model says (as with an imperfect depth-to-colour registration): the fixed model trusts
// it too much and the translation suffers; the measured scales shift the weight to the image positions.
TEST(PoseRefinerTest, EstimatedScalesHelpWhenDepthIsWorseThanModelled) {
  const CameraModel cam = kinect_vo::testing::kinectCamera();
  double fixed_error = 0.0, estimated_error = 0.0;
  const int trials = 20;
  for (int t = 0; t < trials; ++t) {
    const auto obs = observe(150, 0.7, 8.0, 100 + t);
    RefineParams fixed;
    RefineParams estimated;
    estimated.estimate_scales = true;
    estimated.scale_bound = 20.0;
    const RefineResult a = refinePose(obs, cam, perturbed(truePose()), fixed);
    const RefineResult b = refinePose(obs, cam, perturbed(truePose()), estimated);
    ASSERT_TRUE(a.converged && b.converged);
    EXPECT_GT(b.scales.depth, 4.0);
    fixed_error += translationError(a.world_T_camera, truePose());
    estimated_error += translationError(b.world_T_camera, truePose());
  }
  EXPECT_LT(estimated_error, 0.8 * fixed_error) << "mean translation error fixed " << fixed_error / trials
                                                << " m, estimated " << estimated_error / trials << " m";
}

TEST(PoseRefinerTest, EstimatedScalesChangeLittleWhenTheModelIsRight) {
  const CameraModel cam = kinect_vo::testing::kinectCamera();
  const auto obs = observe(200, 1.0, 1.0, 5);
  RefineParams params;
  params.estimate_scales = true;
  const RefineResult r = refinePose(obs, cam, perturbed(truePose()), params);
  ASSERT_TRUE(r.converged);
  EXPECT_NEAR(r.scales.pixel, 1.0, 0.15);
  EXPECT_NEAR(r.scales.depth, 1.0, 0.15);
  EXPECT_LT(translationError(r.world_T_camera, truePose()), 0.003);
}

}  // namespace
