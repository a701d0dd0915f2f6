// Planar mode: every output pose keeps the base on the floor (z, roll, pitch at the mount's values) while x, y
// and yaw follow the measurement; off by default.
#include <cmath>
#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>

#include "kinect_vo/static_gate.h"
#include "kinect_vo/visual_odometry.h"
#include "synthetic_scene.h"

using namespace kinect_vo;
using kinect_vo::testing::SyntheticScene;

namespace {

const SyntheticScene& scene() { return kinect_vo::testing::sharedScene(); }

Eigen::Isometry3d floorPose(double x, double y, double yaw) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, y, 0.0);
  return t;
}

void expectOnTheFloor(const Eigen::Isometry3d& floor_T_base, int frame) {
  EXPECT_NEAR(floor_T_base.translation().z(), 0.0, 1e-9) << frame;
  // z axis of the base still vertical: no roll, no pitch.
  EXPECT_NEAR((floor_T_base.linear() * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-9) << frame;
}

}  // namespace

TEST(Planar, ProjectToFloorKeepsXYAndYaw) {
  Eigen::Isometry3d t = floorPose(1.0, -2.0, 0.7);
  t.translation().z() = 0.3;
  t.linear() = t.linear() * Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Isometry3d p = projectToFloor(t);
  EXPECT_NEAR(p.translation().x(), 1.0, 1e-12);
  EXPECT_NEAR(p.translation().y(), -2.0, 1e-12);
  EXPECT_NEAR(p.translation().z(), 0.0, 1e-12);
  EXPECT_NEAR(std::atan2(p.linear()(1, 0), p.linear()(0, 0)), 0.7, 1e-3);
  expectOnTheFloor(p, 0);
}

TEST(Planar, LevelMountLooksForwardAlongTheBase) {
  PlanarParams params;
  params.camera_height = 0.4;
  params.camera_pitch_deg = 10.0;
  const Eigen::Isometry3d mount = planarMountFromParams(params);
  const Eigen::Vector3d forward = mount.linear() * Eigen::Vector3d::UnitZ();  // optical axis in the base frame
  EXPECT_GT(forward.x(), 0.98);
  EXPECT_NEAR(forward.z(), -std::sin(10.0 * M_PI / 180.0), 1e-9);            // tilted down
  EXPECT_NEAR((mount.linear() * Eigen::Vector3d::UnitX()).y(), -1.0, 1e-9);  // image right = base's right
  EXPECT_NEAR(mount.translation().z(), 0.4, 1e-12);
}

TEST(Planar, PosesStayOnTheFloorWithATiltedMount) {
  // A camera 0.5 m up, pitched 8 deg down, on a base that drives a gentle arc. The scene is the synthetic one,
  // placed so the camera sees it: the estimator's world frame is the first camera frame.
  VoConfig config = VoConfig::defaults();
  config.planar.enabled = true;
  PlanarParams mount_params;
  mount_params.camera_height = 0.5;
  mount_params.camera_pitch_deg = 8.0;
  const Eigen::Isometry3d mount = planarMountFromParams(mount_params);
  VisualOdometry vo(config);
  vo.setPlanarFrames(mount, mount);  // a clean start: the base at the floor frame's origin

  VisualOdometry free_vo(VoConfig::defaults());
  double worst_free = 0.0;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Isometry3d base = floorPose(0.012 * i, 0.002 * i, 0.005 * i);
    const Eigen::Isometry3d world_T_camera = mount.inverse() * base * mount;
    const RgbdFrame frame = scene().render(world_T_camera, i / 30.0, 0.004, 3.0, i + 1);
    const FrameResult r = vo.process(frame);
    const FrameResult f = free_vo.process(frame);
    ASSERT_TRUE(r.tracked()) << i << " " << r.reason;
    const Eigen::Isometry3d estimated_base = mount * r.world_T_camera * mount.inverse();
    expectOnTheFloor(estimated_base, i);
    EXPECT_NEAR(estimated_base.translation().x(), base.translation().x(), 0.01) << i;
    EXPECT_NEAR(estimated_base.translation().y(), base.translation().y(), 0.01) << i;
    const Eigen::Isometry3d free_base = mount * f.world_T_camera * mount.inverse();
    worst_free = std::max(worst_free, std::abs(free_base.translation().z()));
  }
  // Without the constraint the height wanders by the measurement noise (not exactly zero): the mode did something.
  EXPECT_GT(worst_free, 1e-6);
}

TEST(Planar, OffByDefaultAndReadFromYaml) {
  EXPECT_FALSE(VoConfig::defaults().planar.enabled);
  EXPECT_FALSE(VoConfig::thesis().planar.enabled);
  VoConfig c = VoConfig::defaults();
  c.planar.camera_pitch_deg = 95.0;
  EXPECT_FALSE(c.validate().empty());
  EXPECT_NE(toYaml(VoConfig::defaults()).find("\nplanar:\n  enabled: false "), std::string::npos);

  const std::string path = ::testing::TempDir() + "planar_config.yaml";
  std::ofstream(path) << "base: default\nplanar: {enabled: true, camera_height: 0.3, camera_pitch_deg: 5}\n";
  VoConfig loaded;
  ASSERT_EQ(loadVoConfig(path, loaded), "");
  EXPECT_TRUE(loaded.planar.enabled);
  EXPECT_DOUBLE_EQ(loaded.planar.camera_height, 0.3);
  EXPECT_DOUBLE_EQ(loaded.planar.camera_pitch_deg, 5.0);
  std::ofstream(path) << "planar: {enabld: true}\n";
  EXPECT_NE(loadVoConfig(path, loaded).find("planar/enabld"), std::string::npos);
  std::remove(path.c_str());
}
