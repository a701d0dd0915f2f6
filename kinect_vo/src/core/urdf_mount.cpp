#include "kinect_vo/urdf_mount.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include <urdf_parser/urdf_parser.h>

namespace kinect_vo {

namespace {

const char* jointTypeName(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    case urdf::Joint::FIXED:
      return "fixed";
    default:
      return "unknown";
  }
}

// root_T_link through the fixed joints above `link`; the reason when a joint cannot give one.
std::string rootTLink(const urdf::LinkConstSharedPtr& link, Eigen::Isometry3d& root_T_link) {
  root_T_link.setIdentity();
  for (urdf::LinkConstSharedPtr l = link; l && l->parent_joint; l = l->getParent()) {
    const urdf::Joint& joint = *l->parent_joint;
    if (joint.type != urdf::Joint::FIXED)
      return "joint " + joint.name + " above " + link->name + " is " + jointTypeName(joint.type) +
             ", not fixed (a moving mount needs joint states)";
    const urdf::Pose& origin = joint.parent_to_joint_origin_transform;
    const Eigen::Vector3d t(origin.position.x, origin.position.y, origin.position.z);
    Eigen::Quaterniond q(origin.rotation.w, origin.rotation.x, origin.rotation.y, origin.rotation.z);
    if (!t.allFinite() || !q.coeffs().allFinite()) return "joint " + joint.name + " has a non-finite origin";
    if (std::abs(q.norm() - 1.0) > 1e-6) return "joint " + joint.name + "'s rotation is not a unit quaternion";
    q.normalize();
    Eigen::Isometry3d parent_T_child = Eigen::Isometry3d::Identity();
    parent_T_child.linear() = q.toRotationMatrix();
    parent_T_child.translation() = t;
    root_T_link = parent_T_child * root_T_link;
  }
  return {};
}

}  // namespace

std::string cameraMountFromUrdf(const std::string& path, const std::string& base_frame, std::string& camera_frame,
                                Eigen::Isometry3d& base_T_camera) {
  std::ifstream file(path);
  if (!file) return "cannot read the URDF file '" + path + "'";
  std::stringstream text;
  text << file.rdbuf();
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(text.str());
  } catch (const std::exception& e) {
    return "'" + path + "' is not a valid URDF: " + e.what();
  }
  if (!model) return "'" + path + "' is not a valid URDF (see the parser's message above)";

  std::string camera = camera_frame;
  if (camera.empty()) {
    std::vector<urdf::LinkSharedPtr> links;
    model->getLinks(links);
    const std::string suffix = "rgb_optical_frame";
    std::vector<std::string> candidates;
    for (const urdf::LinkSharedPtr& l : links)
      if (l->name.size() >= suffix.size() &&
          l->name.compare(l->name.size() - suffix.size(), suffix.size(), suffix) == 0)
        candidates.push_back(l->name);
    if (candidates.size() != 1)
      return "'" + path + "' has " + std::to_string(candidates.size()) +
             " links named *rgb_optical_frame: name the camera frame";
    camera = candidates.front();
  }
  const urdf::LinkConstSharedPtr base = model->getLink(base_frame), camera_link = model->getLink(camera);
  if (!base) return "'" + path + "' has no link '" + base_frame + "' (the base frame)";
  if (!camera_link) return "'" + path + "' has no link '" + camera + "' (the camera frame)";
  Eigen::Isometry3d root_T_base, root_T_camera;
  std::string why = rootTLink(base, root_T_base);
  if (why.empty()) why = rootTLink(camera_link, root_T_camera);
  if (!why.empty()) return "'" + path + "': " + why;
  base_T_camera = root_T_base.inverse() * root_T_camera;
  camera_frame = camera;
  return {};
}

}  // namespace kinect_vo
