#include <gtest/gtest.h>

#include "kinect_vo/landmark_map.h"

using namespace kinect_vo;

namespace {
cv::Mat descriptorsOf(int n, uint8_t base) {
  cv::Mat d(n, 32, CV_8U);
  for (int i = 0; i < n; ++i) d.row(i).setTo(base + i);
  return d;
}
}  // namespace

TEST(LandmarkMap, MergesRepeatedObservationsByMean) {
  LandmarkMap map;
  const std::vector<Eigen::Vector3f> first{{0, 0, 1}, {1, 0, 2}};
  map.addPose(0.0, Eigen::Isometry3d::Identity(), first, descriptorsOf(2, 10), {-1, -1});
  ASSERT_EQ(map.landmarkCount(), 2u);

  // Second pose moved 0.1 m along x; its first feature re-observes landmark 1 slightly off, the second is new.
  Eigen::Isometry3d moved = Eigen::Isometry3d::Identity();
  moved.translation() = Eigen::Vector3d(0.1, 0, 0);
  const std::vector<Eigen::Vector3f> second{{0.92f, 0, 2.0f}, {0, 1, 3}};
  map.addPose(1.0, moved, second, descriptorsOf(2, 50), {1, -1});
  ASSERT_EQ(map.landmarkCount(), 3u);
  const Landmark& merged = map.landmarks()[1];
  EXPECT_EQ(merged.observations, 2);
  EXPECT_EQ(merged.matched, 1);
  EXPECT_NEAR(merged.position.x(), (1.0 + 1.02) / 2, 1e-6);
  EXPECT_EQ(map.descriptors().at<uint8_t>(1, 0), 50);  // latest descriptor kept
  EXPECT_EQ(map.poses()[1].landmark_ids, (std::vector<int>{1, 2}));
  EXPECT_NEAR(map.landmarks()[2].position.x(), 0.1, 1e-6);  // placed in the world frame
}

TEST(LandmarkMap, OneLandmarkPerFrameEvenIfMatchedTwice) {
  LandmarkMap map;
  map.addPose(0.0, Eigen::Isometry3d::Identity(), {{0, 0, 1}}, descriptorsOf(1, 1), {-1});
  map.addPose(1.0, Eigen::Isometry3d::Identity(), {{0, 0, 1}, {0, 0, 1.01f}}, descriptorsOf(2, 1), {0, 0});
  EXPECT_EQ(map.landmarkCount(), 2u);
  EXPECT_EQ(map.landmarks()[0].observations, 2);
}

TEST(LandmarkMap, LocalModelTakesStridedRecentPosesWithoutDuplicates) {
  LandmarkMap map;
  // Pose k observes landmark 0 (shared by all) and a new landmark of its own.
  map.addPose(0.0, Eigen::Isometry3d::Identity(), {{0, 0, 1}, {1, 0, 1}}, descriptorsOf(2, 0), {-1, -1});
  for (int k = 1; k < 10; ++k)
    map.addPose(k, Eigen::Isometry3d::Identity(), {{0, 0, 1}, {1, 0, 1}}, descriptorsOf(2, 0), {0, -1});
  // Landmarks: 0 (shared), 1 (pose 0), then pose k owns landmark k+1.
  ASSERT_EQ(map.landmarkCount(), 11u);

  LocalModel model;
  map.extractLocalModel({3, 2}, model);  // poses 9, 7, 5
  EXPECT_EQ(model.frames_used, 3);
  EXPECT_EQ(model.landmark_ids, (std::vector<int>{0, 6, 8, 10}));
  EXPECT_EQ(model.descriptors.rows, 4);
  EXPECT_EQ(map.landmarks()[0].seen, 1);

  map.extractLocalModel({1, 1}, model);  // frame to frame: only pose 9
  EXPECT_EQ(model.landmark_ids, (std::vector<int>{0, 10}));
  EXPECT_EQ(map.landmarks()[0].seen, 2);

  map.extractLocalModel({50, 1}, model);  // more frames than exist: all of them, each landmark once
  EXPECT_EQ(model.size(), 11u);
  EXPECT_EQ(model.frames_used, 10);
}

TEST(LandmarkMap, ClearForgetsEverything) {
  LandmarkMap map;
  map.addPose(0.0, Eigen::Isometry3d::Identity(), {{0, 0, 1}}, descriptorsOf(1, 1), {-1});
  map.clear();
  EXPECT_EQ(map.landmarkCount(), 0u);
  EXPECT_EQ(map.poseCount(), 0u);
  LocalModel model;
  map.extractLocalModel({17, 2}, model);
  EXPECT_EQ(model.size(), 0u);
}

TEST(LandmarkMap, CullingForgetsStaleLandmarksAndReusesTheirSlots) {
  LandmarkMap map;
  // Every pose sees landmark 0 again (matched) plus one new feature that is never seen again.
  map.addPose(0.0, Eigen::Isometry3d::Identity(), {{0, 0, 1}, {1, 0, 1}}, descriptorsOf(2, 0), {-1, -1});
  for (int k = 1; k < 40; ++k) {
    map.addPose(k, Eigen::Isometry3d::Identity(), {{0, 0, 1}, {1, 0, 1}}, descriptorsOf(2, 0), {0, -1});
    map.cullStale(5);
  }
  // Live: landmark 0 plus the singletons of the 5 poses still in the window.
  EXPECT_EQ(map.landmarkCount(), 6u);
  EXPECT_LE(map.landmarks().size(), 7u);  // slots were reused, the storage did not grow with the frames
  EXPECT_TRUE(map.landmarks()[0].alive());
  EXPECT_EQ(map.landmarks()[0].observations, 40);
  for (int p = 0; p < 34; ++p) {
    for (int id : map.poses()[p].landmark_ids) EXPECT_TRUE(map.landmarks()[id].alive()) << p;
  }
  LocalModel model;
  map.extractLocalModel({3, 1}, model);
  for (int id : model.landmark_ids) EXPECT_TRUE(map.landmarks()[id].alive());
}

TEST(LandmarkMap, KeyframesKeepTheirLandmarks) {
  LandmarkMap map;
  LocalModelParams params;
  map.addPose(0.0, Eigen::Isometry3d::Identity(), {{0, 0, 1}, {1, 0, 1}}, descriptorsOf(2, 0), {-1, -1});
  ASSERT_TRUE(map.considerKeyframe(0, params));
  for (int k = 1; k < 20; ++k) {
    map.addPose(k, Eigen::Isometry3d::Identity(), {{0, 0, 1}}, descriptorsOf(1, 0), {0});
    EXPECT_FALSE(map.considerKeyframe(k, params));  // same place: no new keyframe
    map.cullStale(5);
  }
  EXPECT_TRUE(map.landmarks()[1].alive());  // the keyframe's singleton stays
  EXPECT_EQ(map.keyframes().size(), 1u);
}

TEST(LandmarkMap, KeyframeRadiusLeavesOutAnAliasedPlaceFarAway) {
  // Two places 5.12 m apart (the simulated aliasing case's rooms) seen with identical descriptors: a local model
  // bounded to keyframes near the predicted pose must offer only the near place's landmarks.
  LandmarkMap map;
  LocalModelParams params;
  params.frames = 1;
  params.keyframes = 10;
  Eigen::Isometry3d room_a = Eigen::Isometry3d::Identity(), room_b = Eigen::Isometry3d::Identity();
  room_b.translation().x() = 5.12;
  map.addPose(0.0, room_a, {{0, 0, 1}, {1, 0, 1}}, descriptorsOf(2, 0), {-1, -1});
  ASSERT_TRUE(map.considerKeyframe(0, params));
  map.addPose(1.0, room_b, {{0, 0, 1}, {1, 0, 1}}, descriptorsOf(2, 0), {-1, -1});
  ASSERT_TRUE(map.considerKeyframe(1, params));
  Eigen::Isometry3d beside_b = room_b;
  beside_b.translation().y() = 0.5;
  map.addPose(2.0, beside_b, {{0, 0, 2}}, descriptorsOf(1, 9), {-1});  // the newest pose, always in the model
  ASSERT_TRUE(map.considerKeyframe(2, params));

  LocalModel everywhere;
  map.extractLocalModel(params, everywhere, beside_b);
  EXPECT_EQ(everywhere.landmark_ids, (std::vector<int>{0, 1, 2, 3, 4}));

  LocalModel near;
  map.extractLocalModel(params, near, beside_b, 1.0);
  EXPECT_EQ(near.landmark_ids, (std::vector<int>{2, 3, 4}));  // room B's and the newest pose's
  EXPECT_EQ(near.frames_used, 2);

  LocalModel too_tight;  // the recent poses stay even when no keyframe is near enough
  map.extractLocalModel(params, too_tight, beside_b, 0.1);
  EXPECT_EQ(too_tight.landmark_ids, (std::vector<int>{4}));
}
