#pragma once
// Every setting of the visual odometry in one place, the named configurations, and YAML loading.

#include <string>

#include "kinect_vo/contrast.h"
#include "kinect_vo/depth_mask.h"
#include "kinect_vo/features.h"
#include "kinect_vo/landmark_map.h"
#include "kinect_vo/matching.h"
#include "kinect_vo/pose_refiner.h"
#include "kinect_vo/rigid_ransac.h"
#include "kinect_vo/static_gate.h"

namespace kinect_vo {

/// Planar mode for ground robots: the camera rides on a base that moves on a flat floor, so every pose the
/// estimator outputs is projected onto the poses where the base stays on the floor (x, y, yaw free; z, roll and
/// pitch of the camera kept at the mount's values). The mount comes from TF in the nodelet
/// (PoseEstimator::setPlanarFrames); without one (offline runner) it is built from the two values below.
struct PlanarParams {
  bool enabled = false;
  double camera_height = 0.0;     ///< [m] optical centre above the floor frame, when no mount is given
  double camera_pitch_deg = 0.0;  ///< [deg] downward tilt of the optical axis from level, when no mount is given
};

struct VoConfig {
  std::string name = "thesis";  ///< named configuration this was built from
  DepthMaskParams mask;
  ContrastParams contrast;
  FeatureParams features;
  MatchParams matching;
  RansacParams ransac;
  RefineParams refine;
  LocalModelParams local_model;
  StaticGateParams gate;
  PlanarParams planar;

  /// The thesis's method as written (METHOD.md): CLAHE on, ORB 500, Hamming 35, RANSAC base 7 / 100 mm /
  /// 60..1000 iterations with the running-mean stop, local model of 17 poses with stride 2, static gating.
  static VoConfig thesis();
  /// What kinect_vo runs when nothing is asked for.
  static VoConfig defaults();
  /// A named configuration ("thesis", "default"); returns false for an unknown name.
  static bool byName(const std::string& name, VoConfig& config);

  /// The distance filter actually applied [bits] (the detector's default when matching.max_distance < 0).
  int effectiveMaxDistance() const;

  /// Empty when consistent, otherwise what is wrong (e.g. base_size < 3, min > max depth).
  std::string validate() const;
};

/// Loads a YAML file: an optional `base: <name>` picks the named configuration, then nested keys override
/// it (`features: {max_features: 1000}`, `ransac: {inlier_threshold: 0.05}` ...; the keys are vo_schema.h's,
/// config/default.yaml and config/thesis.yaml list them all). Unknown keys, wrong types and values outside a
/// key's range are errors, so a typo never passes silently. Returns an empty string on success (`config` is
/// untouched otherwise).
std::string loadVoConfig(const std::string& path, VoConfig& config);

/// The configuration as YAML in the schema loadVoConfig reads: a header comment, `name:`, then every key of
/// every section, one per line with its type, unit and meaning as a comment (config/default.yaml is
/// toYaml(VoConfig::defaults()), config/thesis.yaml toYaml(VoConfig::thesis())).
std::string toYaml(const VoConfig& config);

/// "off", "on" or "auto" (the names contrast/clahe takes).
const char* claheModeName(ClaheMode mode);
/// Parses a contrast/clahe name: off, on, auto, or true/false for on/off; false for anything else. The one
/// parser of CLAHE modes (YAML files, ROS parameters and dynamic_reconfigure all go through the schema's key).
bool parseClaheMode(const std::string& name, ClaheMode& mode);

}  // namespace kinect_vo
