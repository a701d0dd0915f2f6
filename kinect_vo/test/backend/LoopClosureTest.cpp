#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "kinect_vo/features.h"
#include "kinect_vo/loop_closure.h"
#include "kinect_vo/pose_graph.h"
#include "kinect_vo/pose_refiner.h"
#include "../core/synthetic_scene.h"

namespace kinect_vo {
namespace {

CameraModel camera() { return testing::kinectCamera(); }

Eigen::Isometry3d pose(double x, double y, double z, double yaw_deg, double pitch_deg = 0.0, double roll_deg = 0.0) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(pitch_deg * M_PI / 180, Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(roll_deg * M_PI / 180, Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

cv::Mat randomDescriptor(std::mt19937& rng) {
  cv::Mat d(1, 32, CV_8UC1);
  for (int c = 0; c < 32; ++c) d.at<std::uint8_t>(0, c) = static_cast<std::uint8_t>(rng());
  return d;
}

cv::Mat flipBits(const cv::Mat& d, int bits, std::mt19937& rng) {
  cv::Mat out = d.clone();
  std::uniform_int_distribution<int> bit(0, 255);
  for (int i = 0; i < bits; ++i) {
    const int b = bit(rng);
    out.at<std::uint8_t>(0, b / 8) ^= static_cast<std::uint8_t>(1u << (b % 8));
  }
  return out;
}

// A landmark of the synthetic world: where it is and what it looks like.
struct Landmark {
  Eigen::Vector3d world;
  cv::Mat descriptor;
};

// Landmarks on the surfaces of a room-like box (back wall, floor, a side wall, some objects in between), so the
// point set has depth relief, as a real room does.
std::vector<Landmark> roomLandmarks(int count, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Landmark> out;
  for (int i = 0; i < count; ++i) {
    Eigen::Vector3d p;
    switch (i % 4) {
      case 0:
        p = {-2.0 + 4.0 * u(rng), -1.2 + 2.0 * u(rng), 4.0};
        break;  // back wall
      case 1:
        p = {-2.0 + 4.0 * u(rng), 0.8, 1.0 + 3.0 * u(rng)};
        break;  // floor
      case 2:
        p = {-1.6, -1.2 + 2.0 * u(rng), 1.0 + 3.0 * u(rng)};
        break;  // left wall
      default:
        p = {-1.0 + 2.0 * u(rng), -0.5 + 1.3 * u(rng), 2.0 + 1.5 * u(rng)};
        break;  // objects
    }
    out.push_back({p, randomDescriptor(rng)});
  }
  return out;
}

std::vector<Landmark> planeLandmarks(int count, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Landmark> out;
  for (int i = 0; i < count; ++i)
    out.push_back({{-1.5 + 3.0 * u(rng), -1.0 + 2.0 * u(rng), 3.0}, randomDescriptor(rng)});
  return out;
}

// What a camera at world_T_camera measures of the landmarks it sees: a keypoint (pixel with noise, a pyramid level),
// a 3D point from a noisy depth, and the landmark's descriptor with a few bits flipped. `extra` unrelated features
// (random descriptors, random positions) are mixed in.
LoopKeyframe observe(const std::vector<Landmark>& landmarks, const Eigen::Isometry3d& world_T_camera, int extra,
                     std::uint32_t seed, double pixel_noise = 0.5, double depth_sigma_at_1m = 0.003) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_int_distribution<int> level(0, 3), flips(0, 8);
  LoopKeyframe k;
  k.camera = camera();
  k.world_T_camera = world_T_camera;
  const Eigen::Isometry3d camera_T_world = world_T_camera.inverse();
  std::vector<cv::Mat> rows;
  auto add = [&](const Eigen::Vector3d& pc, const cv::Mat& descriptor) {
    const CameraModel& c = k.camera;
    const int octave = level(rng);
    const double sigma = pixel_noise * std::pow(1.2, octave);
    const double u = c.fx * pc.x() / pc.z() + c.cx + sigma * n(rng);
    const double v = c.fy * pc.y() / pc.z() + c.cy + sigma * n(rng);
    if (u < 0 || v < 0 || u >= c.width || v >= c.height) return;
    const double z = pc.z() + depth_sigma_at_1m * pc.z() * pc.z() * n(rng);
    cv::KeyPoint kp(static_cast<float>(u), static_cast<float>(v), 31.0f);
    kp.octave = octave;
    k.features.keypoints.push_back(kp);
    k.features.points.push_back(c.backProject(static_cast<float>(u), static_cast<float>(v), static_cast<float>(z)));
    rows.push_back(descriptor);
  };
  for (const Landmark& l : landmarks) {
    const Eigen::Vector3d pc = camera_T_world * l.world;
    if (pc.z() > 0.3) add(pc, flipBits(l.descriptor, flips(rng), rng));
  }
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(1.0, 4.0);
  for (int i = 0; i < extra; ++i) {
    const double z = depth(rng);
    add(Eigen::Vector3d(u(rng) * 0.6 * z, u(rng) * 0.45 * z, z), randomDescriptor(rng));
  }
  if (!rows.empty()) cv::vconcat(rows, k.features.descriptors);
  k.features.detected = static_cast<int>(k.features.size());
  return k;
}

// The pose graph's residual order: translation difference in the candidate's frame, then the rotation error on
// the right as a rotation vector.
Eigen::Matrix<double, 6, 1> edgeError(const Eigen::Isometry3d& measured, const Eigen::Isometry3d& truth) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = truth.translation() - measured.translation();
  const Eigen::AngleAxisd a(measured.linear().transpose() * truth.linear());
  e.tail<3>() = a.angle() * a.axis();
  return e;
}

double translationError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}
double angleErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / M_PI;
}

class LoopClosureTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::mt19937 rng(11);
    room_ = roomLandmarks(600, rng);
  }
  std::vector<Landmark> room_;
  const Eigen::Isometry3d candidate_pose_ = pose(0.0, 0.0, 0.0, 0.0);
  const Eigen::Isometry3d query_pose_ = pose(0.35, -0.05, 0.25, 20.0, 5.0, -3.0);
};

TEST_F(LoopClosureTest, SyntheticRoomSeenFromTwoPosesVerifiesWithTheRelativePose) {
  const LoopKeyframe candidate = observe(room_, candidate_pose_, 150, 1);
  const LoopKeyframe query = observe(room_, query_pose_, 150, 2);
  const LoopVerification v = verifyLoop(query, candidate, LoopVerifyParams());
  ASSERT_TRUE(v.accepted) << v.reason;
  EXPECT_TRUE(v.reason.empty());
  const Eigen::Isometry3d truth = candidate_pose_.inverse() * query_pose_;
  EXPECT_LT(translationError(v.candidate_T_query, truth), 0.02);
  EXPECT_LT(angleErrorDeg(v.candidate_T_query, truth), 0.5);
  EXPECT_GT(v.matches, 150);
  EXPECT_GE(v.inliers, 0.8 * v.matches) << "few unrelated features pass the ratio test";
  EXPECT_LE(v.inliers, v.matches);
  EXPECT_GT(v.inlier_extent[2], 0.1);
  EXPECT_GT(v.off_plane_fraction, 0.3);
  EXPECT_GE(v.time_ms, 0.0);
}

TEST_F(LoopClosureTest, RenderedSceneThroughTheFeatureExtractorVerifies) {
  // Real ORB on images of the test scene (a textured wall and floor): what the front-end gives the back-end.
  const testing::SyntheticScene& scene = testing::sharedScene();
  // Looking down at the floor as well as the wall, so the matches are not all on one plane.
  const Eigen::Isometry3d a = pose(0.0, 0.0, 0.0, 0.0, -25.0), b = pose(0.20, -0.05, 0.15, -8.0, -22.0, 2.0);
  FeatureParams fp;
  fp.max_features = 500;
  FeatureExtractor extractor(fp);
  auto keyframe = [&](const Eigen::Isometry3d& world_T_camera, unsigned seed) {
    const RgbdFrame frame = scene.render(world_T_camera, 0.0, 0.002, 2.0, seed);
    LoopKeyframe k;
    k.camera = frame.camera;
    cv::Mat gray;
    cv::cvtColor(frame.bgr, gray, cv::COLOR_BGR2GRAY);
    const cv::Mat mask(gray.size(), CV_8UC1, cv::Scalar(255));
    extractor.extract(gray, mask, frame.depth, frame.camera, k.features);
    k.world_T_camera = world_T_camera;
    return k;
  };
  const LoopKeyframe candidate = keyframe(a, 3), query = keyframe(b, 4);
  ASSERT_GT(candidate.features.size(), 200u);
  const LoopVerification v = verifyLoop(query, candidate, LoopVerifyParams());
  ASSERT_TRUE(v.accepted) << v.reason;
  const Eigen::Isometry3d truth = a.inverse() * b;
  EXPECT_LT(translationError(v.candidate_T_query, truth), 0.03);
  EXPECT_LT(angleErrorDeg(v.candidate_T_query, truth), 1.0);
}

TEST_F(LoopClosureTest, UnrelatedDescriptorsAreRefused) {
  std::mt19937 rng(5);
  const std::vector<Landmark> elsewhere = roomLandmarks(600, rng);  // same layout, other descriptors
  const LoopKeyframe candidate = observe(room_, candidate_pose_, 100, 1);
  const LoopKeyframe query = observe(elsewhere, query_pose_, 100, 2);
  const LoopVerification v = verifyLoop(query, candidate, LoopVerifyParams());
  EXPECT_FALSE(v.accepted);
  EXPECT_NE(v.reason.find("too few matches"), std::string::npos) << v.reason;
  EXPECT_TRUE(v.candidate_T_query.isApprox(Eigen::Isometry3d::Identity()));
}

TEST_F(LoopClosureTest, MatchingDescriptorsWithoutAConsistentGeometryAreRefused) {
  // Look-alikes: the query sees the same descriptors, but at positions that no rigid motion relates.
  std::mt19937 rng(6);
  std::vector<Landmark> shuffled = roomLandmarks(600, rng);
  for (std::size_t i = 0; i < shuffled.size(); ++i) shuffled[i].descriptor = room_[i].descriptor;
  const LoopKeyframe candidate = observe(room_, candidate_pose_, 50, 1);
  const LoopKeyframe query = observe(shuffled, candidate_pose_, 50, 2);
  const LoopVerification v = verifyLoop(query, candidate, LoopVerifyParams());
  EXPECT_FALSE(v.accepted);
  EXPECT_GT(v.matches, 100);
  EXPECT_LT(v.ransac_inliers, 25);
  EXPECT_FALSE(v.reason.empty());
}

TEST_F(LoopClosureTest, SinglePlaneIsRefusedByThePlaneGateOnly) {
  std::mt19937 rng(8);
  const std::vector<Landmark> poster = planeLandmarks(400, rng);
  const Eigen::Isometry3d q = pose(0.2, 0.0, 0.3, 10.0);
  const LoopKeyframe candidate = observe(poster, candidate_pose_, 50, 1);
  const LoopKeyframe query = observe(poster, q, 50, 2);
  const LoopVerification v = verifyLoop(query, candidate, LoopVerifyParams());
  EXPECT_FALSE(v.accepted);
  EXPECT_NE(v.reason.find("one plane"), std::string::npos) << v.reason;
  EXPECT_LT(v.off_plane_fraction, 0.05);
  // Everything else about the pair is a good loop: without the gate it verifies, with the right pose.
  LoopVerifyParams no_gate;
  no_gate.min_off_plane_fraction = 0.0;
  const LoopVerification w = verifyLoop(query, candidate, no_gate);
  ASSERT_TRUE(w.accepted) << w.reason;
  EXPECT_LT(translationError(w.candidate_T_query, q), 0.03);
}

TEST_F(LoopClosureTest, SmallPatchIsRefusedBySpread) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Landmark> patch;  // 10 cm x 10 cm x 10 cm of texture: a single object
  for (int i = 0; i < 200; ++i)
    patch.push_back({{-0.05 + 0.1 * u(rng), -0.05 + 0.1 * u(rng), 1.5 + 0.1 * u(rng)}, randomDescriptor(rng)});
  const LoopKeyframe candidate = observe(patch, candidate_pose_, 50, 1);
  const LoopKeyframe query = observe(patch, pose(0.05, 0.0, 0.0, 3.0), 50, 2);
  const LoopVerification v = verifyLoop(query, candidate, LoopVerifyParams());
  EXPECT_FALSE(v.accepted);
  EXPECT_NE(v.reason.find("spread"), std::string::npos) << v.reason;
}

TEST_F(LoopClosureTest, ViewsFartherApartThanMaxTranslationAreRefused) {
  const Eigen::Isometry3d far = pose(0.6, 0.0, 0.5, 10.0);  // 0.78 m away, the same room
  const LoopKeyframe candidate = observe(room_, candidate_pose_, 100, 1);
  const LoopKeyframe query = observe(room_, far, 100, 2);
  const LoopVerification v = verifyLoop(query, candidate, LoopVerifyParams());
  EXPECT_FALSE(v.accepted);
  EXPECT_NE(v.reason.find("apart"), std::string::npos) << v.reason;
  LoopVerifyParams unlimited;
  unlimited.max_translation = 0.0;
  const LoopVerification w = verifyLoop(query, candidate, unlimited);
  ASSERT_TRUE(w.accepted) << w.reason;
  EXPECT_LT(translationError(w.candidate_T_query, far), 0.03);
}

TEST_F(LoopClosureTest, TooFewMatchesAreRefused) {
  std::vector<Landmark> few(room_.begin(), room_.begin() + 20);
  const LoopKeyframe candidate = observe(few, candidate_pose_, 200, 1);
  const LoopKeyframe query = observe(few, query_pose_, 200, 2);
  const LoopVerification v = verifyLoop(query, candidate, LoopVerifyParams());
  EXPECT_FALSE(v.accepted);
  EXPECT_LT(v.matches, 25);
  EXPECT_NE(v.reason.find("too few"), std::string::npos) << v.reason;
}

TEST_F(LoopClosureTest, MalformedInputIsRefusedWithAReason) {
  const LoopKeyframe good = observe(room_, candidate_pose_, 50, 1);
  LoopKeyframe bad = observe(room_, query_pose_, 50, 2);
  bad.features.points.pop_back();
  LoopVerification v = verifyLoop(bad, good, LoopVerifyParams());
  EXPECT_FALSE(v.accepted);
  EXPECT_NE(v.reason.find("disagree"), std::string::npos) << v.reason;

  LoopKeyframe nan_point = observe(room_, query_pose_, 50, 2);
  nan_point.features.points[3].z() = std::nanf("");
  v = verifyLoop(good, nan_point, LoopVerifyParams());
  EXPECT_FALSE(v.accepted);
  EXPECT_NE(v.reason.find("depth"), std::string::npos) << v.reason;

  LoopKeyframe no_camera = observe(room_, query_pose_, 50, 2);
  no_camera.camera.fx = 0.0;
  v = verifyLoop(no_camera, good, LoopVerifyParams());
  EXPECT_FALSE(v.accepted);
  EXPECT_NE(v.reason.find("camera"), std::string::npos) << v.reason;

  LoopKeyframe empty;
  empty.camera = camera();
  v = verifyLoop(empty, good, LoopVerifyParams());
  EXPECT_FALSE(v.accepted);
  EXPECT_FALSE(v.reason.empty());

  LoopKeyframe wide = observe(room_, query_pose_, 50, 2);
  cv::Mat wider(wide.features.descriptors.rows, 64, CV_8UC1, cv::Scalar(0));
  wide.features.descriptors.copyTo(wider.colRange(0, 32));
  wide.features.descriptors = wider;
  v = verifyLoop(wide, good, LoopVerifyParams());
  EXPECT_FALSE(v.accepted);
  EXPECT_NE(v.reason.find("width"), std::string::npos) << v.reason;
}

TEST_F(LoopClosureTest, InformationIsSymmetricPositiveDefiniteAndInThePoseGraphsOrder) {
  const LoopKeyframe candidate = observe(room_, candidate_pose_, 100, 1);
  const LoopKeyframe query = observe(room_, query_pose_, 100, 2);
  const LoopVerification v = verifyLoop(query, candidate, LoopVerifyParams());
  ASSERT_TRUE(v.accepted) << v.reason;
  EXPECT_TRUE(v.information.isApprox(v.information.transpose(), 1e-12));
  const Eigen::SelfAdjointEigenSolver<Information6> eigen(v.information);
  EXPECT_GT(eigen.eigenvalues().minCoeff(), 0.0);
  // Translation known to a few centimetres and rotation to about a degree, no better than the covariance floor.
  const double translation_trace = v.information.topLeftCorner<3, 3>().trace();
  const double rotation_trace = v.information.bottomRightCorner<3, 3>().trace();
  const LoopVerifyParams defaults;
  EXPECT_GT(translation_trace, 1.0 / (0.05 * 0.05));
  EXPECT_LE(translation_trace, 3.0 / std::pow(defaults.floor_translation_sigma, 2) * 1.0001);
  EXPECT_GT(rotation_trace, 1.0 / std::pow(2.0 * M_PI / 180.0, 2));
  EXPECT_LE(rotation_trace, 3.0 / std::pow(defaults.floor_rotation_sigma, 2) * 1.0001);
  // The pose graph takes it as it is.
  PoseGraph graph;
  graph.addNode(candidate_pose_);
  graph.addNode(query_pose_);
  PoseGraphEdge edge;
  edge.from = 0;
  edge.to = 1;
  edge.from_T_to = v.candidate_T_query;
  edge.information = v.information;
  edge.loop = true;
  EXPECT_GE(graph.addEdge(edge), 0);
}

TEST_F(LoopClosureTest, InformationMatchesTheErrorsItClaims) {
  // Over many noise draws the whitened error of the verified pose against the truth (chi^2 with 6 degrees of
  // freedom) averages 6 if the Hessian, its mapping into the pose graph's residual and the factor for the
  // candidate's own noise are right. A rotation of 20 deg makes a missing frame change show.
  // The covariance floor (for errors real sensors have and this simulation does not) is off here.
  const Eigen::Isometry3d truth = candidate_pose_.inverse() * query_pose_;
  LoopVerifyParams params;
  params.floor_translation_sigma = params.floor_rotation_sigma = 0.0;
  double sum = 0.0;
  int trials = 0;
  for (std::uint32_t s = 0; s < 40; ++s) {
    const LoopKeyframe candidate = observe(room_, candidate_pose_, 0, 100 + 2 * s, 0.7, 0.003);
    const LoopKeyframe query = observe(room_, query_pose_, 0, 101 + 2 * s, 0.7, 0.003);
    const LoopVerification v = verifyLoop(query, candidate, params);
    if (!v.accepted) continue;
    const Eigen::Matrix<double, 6, 1> e = edgeError(v.candidate_T_query, truth);
    sum += e.dot(v.information * e);
    ++trials;
  }
  ASSERT_GE(trials, 38);
  const double mean_chi2 = sum / trials;
  RecordProperty("mean_chi2", std::to_string(mean_chi2));
  EXPECT_GT(mean_chi2, 3.0);
  EXPECT_LT(mean_chi2, 12.0);
}

TEST_F(LoopClosureTest, CovarianceFloorBoundsTheClaimedPrecision) {
  const LoopKeyframe candidate = observe(room_, candidate_pose_, 100, 1);
  const LoopKeyframe query = observe(room_, query_pose_, 100, 2);
  LoopVerifyParams none;
  none.floor_translation_sigma = none.floor_rotation_sigma = 0.0;
  const LoopVerification raw = verifyLoop(query, candidate, none),
                         floored = verifyLoop(query, candidate, LoopVerifyParams());
  ASSERT_TRUE(raw.accepted && floored.accepted);
  EXPECT_TRUE(raw.candidate_T_query.matrix() == floored.candidate_T_query.matrix());
  const Information6 covariance = floored.information.inverse();
  const LoopVerifyParams defaults;
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(covariance(i, i), 0.999 * defaults.floor_translation_sigma * defaults.floor_translation_sigma);
    EXPECT_GE(covariance(3 + i, 3 + i), 0.999 * defaults.floor_rotation_sigma * defaults.floor_rotation_sigma);
    EXPECT_LT(floored.information(i, i), raw.information(i, i));
  }
  EXPECT_TRUE(floored.information.isApprox(floored.information.transpose(), 1e-12));
}

TEST_F(LoopClosureTest, DeterministicPerSeed) {
  const LoopKeyframe candidate = observe(room_, candidate_pose_, 250, 1);
  const LoopKeyframe query = observe(room_, query_pose_, 250, 2);
  LoopVerifyParams params;
  const LoopVerification a = verifyLoop(query, candidate, params), b = verifyLoop(query, candidate, params);
  ASSERT_TRUE(a.accepted) << a.reason;
  EXPECT_EQ(a.matches, b.matches);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.ransac_inliers, b.ransac_inliers);
  EXPECT_TRUE(a.candidate_T_query.matrix() == b.candidate_T_query.matrix());
  EXPECT_TRUE(a.information == b.information);
  params.seed = 8;
  const LoopVerification c = verifyLoop(query, candidate, params);
  ASSERT_TRUE(c.accepted) << c.reason;
  EXPECT_LT(translationError(a.candidate_T_query, c.candidate_T_query), 0.01);
}

TEST(PoseRefinerInformation, RefineResultCarriesTheHessianAtItsSolution) {
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0.0, 1.0);
  const CameraModel cam = camera();
  const Eigen::Isometry3d world_T_camera = pose(0.1, 0.0, -0.2, 15.0, 4.0, 2.0);
  std::vector<PointObservation> obs;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d pc(n(rng) * 0.8, n(rng) * 0.6, 2.0 + std::abs(n(rng)));
    PointObservation o;
    o.world = world_T_camera * pc;
    o.pixel = Eigen::Vector2d(cam.fx * pc.x() / pc.z() + cam.cx + 0.5 * n(rng),
                              cam.fy * pc.y() / pc.z() + cam.cy + 0.5 * n(rng));
    o.depth = pc.z() + 0.003 * pc.z() * pc.z() * n(rng);
    obs.push_back(o);
  }
  RefineParams p;
  p.enabled = true;
  const RefineResult r = refinePose(obs, cam, world_T_camera, p);
  ASSERT_TRUE(r.converged);
  const Eigen::Matrix<double, 6, 6> h = refineInformation(obs, cam, r.world_T_camera, p, r.scales);
  EXPECT_TRUE(r.information.isApprox(h, 1e-12));
  EXPECT_TRUE(h.isApprox(h.transpose(), 1e-12));
  using Solver = Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>>;
  EXPECT_GT(Solver(h).eigenvalues().minCoeff(), 0.0);
  // With no rotation the mapping to the world frame changes nothing; with one it is a congruence (same eigenvalues).
  EXPECT_TRUE(poseInformationInWorld(h, Eigen::Isometry3d::Identity()).isApprox(h, 1e-12));
  const Eigen::Matrix<double, 6, 6> mapped = poseInformationInWorld(h, r.world_T_camera);
  EXPECT_TRUE(Solver(mapped).eigenvalues().isApprox(Solver(h).eigenvalues(), 1e-9));
  // Too few observations: no solution, no information.
  const RefineResult none = refinePose({obs[0], obs[1]}, cam, world_T_camera, p);
  EXPECT_FALSE(none.converged);
  EXPECT_TRUE(none.information.isZero());
}

}  // namespace
}  // namespace kinect_vo
