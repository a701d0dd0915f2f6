// The camera mount from a URDF file (urdfdom): the TurtleBot 2 + Kinect description the launch files use, and
// files that must be refused with a reason.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "kinect_vo/pose_estimator.h"
#include "kinect_vo/urdf_mount.h"

using namespace kinect_vo;

namespace {

const std::string kTurtlebotUrdf = KINECT_VO_TEST_URDF;  // launch/turtlebot2_kinect.urdf (CMakeLists.txt)

class UrdfFile {
 public:
  explicit UrdfFile(const std::string& text) {
    std::string pattern = ::testing::TempDir() + "urdf_mount_XXXXXX";
    const int fd = ::mkstemp(&pattern[0]);
    if (fd >= 0) ::close(fd);
    path_ = pattern;
    std::ofstream(path_) << text;
  }
  ~UrdfFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

std::string robot(const std::string& joint_type, const std::string& origin) {
  return "<robot name=\"r\"><link name=\"base_footprint\"/><link name=\"cam_rgb_optical_frame\"/>"
         "<joint name=\"j\" type=\"" +
         joint_type +
         "\"><parent link=\"base_footprint\"/>"
         "<child link=\"cam_rgb_optical_frame\"/>" +
         origin +
         "<axis xyz=\"0 0 1\"/>"
         "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint></robot>";
}

}  // namespace

TEST(UrdfMount, TurtlebotKinectRgbOpticalFrame) {
  ASSERT_TRUE(std::ifstream(kTurtlebotUrdf).good()) << kTurtlebotUrdf;
  std::string camera;  // empty: the one *rgb_optical_frame link
  Eigen::Isometry3d mount;
  ASSERT_EQ(cameraMountFromUrdf(kTurtlebotUrdf, "base_footprint", camera, mount), "");
  EXPECT_EQ(camera, "camera_rgb_optical_frame");
  // base_joint (0 0 0.0102) + camera_rgb_joint (-0.087 -0.0125 0.287); the optical joint only turns.
  EXPECT_LT((mount.translation() - Eigen::Vector3d(-0.087, -0.0125, 0.2972)).norm(), 1e-12);
  // Optical z forward, x right, y down: the level camera's rotation of planarMountFromParams.
  EXPECT_LT((mount.linear() - planarMountFromParams(PlanarParams()).linear()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(UrdfMount, AnyTwoLinksThroughTheirCommonAncestor) {
  std::string depth = "camera_depth_optical_frame", rgb = "camera_rgb_optical_frame";
  Eigen::Isometry3d base_T_depth, base_T_rgb, rgb_T_base_link;
  ASSERT_EQ(cameraMountFromUrdf(kTurtlebotUrdf, "base_footprint", depth, base_T_depth), "");
  ASSERT_EQ(cameraMountFromUrdf(kTurtlebotUrdf, "base_footprint", rgb, base_T_rgb), "");
  // The depth frame is 25 mm left of the colour frame (camera_depth_joint): optical -x.
  EXPECT_LT(((base_T_rgb.inverse() * base_T_depth).translation() - Eigen::Vector3d(-0.025, 0, 0)).norm(), 1e-12);
  std::string base_link = "base_link";
  ASSERT_EQ(cameraMountFromUrdf(kTurtlebotUrdf, "camera_rgb_optical_frame", base_link, rgb_T_base_link), "");
  // base_link sits 10.2 mm above base_footprint (base_joint).
  EXPECT_LT(((base_T_rgb * rgb_T_base_link).translation() - Eigen::Vector3d(0, 0, 0.0102)).norm(), 1e-12);
}

TEST(UrdfMount, BrokenFilesAreRefusedWithAReason) {
  std::string camera;
  Eigen::Isometry3d mount = Eigen::Isometry3d::Identity();
  const Eigen::Isometry3d untouched = mount;
  EXPECT_NE(cameraMountFromUrdf("/nonexistent/robot.urdf", "base_footprint", camera, mount).find("cannot read"),
            std::string::npos);
  UrdfFile garbage("<robot name=\"r\"><link name=\"a\"></robot");
  EXPECT_NE(cameraMountFromUrdf(garbage.path(), "base_footprint", camera, mount).find("not a valid URDF"),
            std::string::npos);
  UrdfFile fixed(robot("fixed", "<origin xyz=\"0 0 0.3\" rpy=\"0 0 0\"/>"));
  EXPECT_NE(cameraMountFromUrdf(fixed.path(), "base_link", camera, mount).find("no link 'base_link'"),
            std::string::npos);
  std::string missing = "camera_link";
  EXPECT_NE(cameraMountFromUrdf(fixed.path(), "base_footprint", missing, mount).find("no link 'camera_link'"),
            std::string::npos);
  EXPECT_EQ(missing, "camera_link");
  UrdfFile moving(robot("revolute", "<origin xyz=\"0 0 0.3\" rpy=\"0 0 0\"/>"));
  EXPECT_NE(cameraMountFromUrdf(moving.path(), "base_footprint", camera, mount).find("revolute, not fixed"),
            std::string::npos);
  EXPECT_TRUE(camera.empty());
  EXPECT_TRUE(mount.isApprox(untouched));
  UrdfFile two(
      "<robot name=\"r\"><link name=\"base_footprint\"/><link name=\"a_rgb_optical_frame\"/>"
      "<link name=\"b_rgb_optical_frame\"/><joint name=\"ja\" type=\"fixed\"><parent link=\"base_footprint\"/>"
      "<child link=\"a_rgb_optical_frame\"/></joint><joint name=\"jb\" type=\"fixed\">"
      "<parent link=\"base_footprint\"/><child link=\"b_rgb_optical_frame\"/></joint></robot>");
  EXPECT_NE(cameraMountFromUrdf(two.path(), "base_footprint", camera, mount).find("has 2 links"), std::string::npos);
  // A well-formed fixed joint works, and names the camera it chose.
  ASSERT_EQ(cameraMountFromUrdf(fixed.path(), "base_footprint", camera, mount), "");
  EXPECT_EQ(camera, "cam_rgb_optical_frame");
  EXPECT_LT((mount.translation() - Eigen::Vector3d(0, 0, 0.3)).norm(), 1e-12);
}
