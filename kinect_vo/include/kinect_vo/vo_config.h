#pragma once
// Every setting of the visual odometry in one place, the named configurations, and YAML loading.

#include <string>

#include "kinect_vo/contrast.h"
#include "kinect_vo/depth_mask.h"
#include "kinect_vo/features.h"
#include "kinect_vo/landmark_map.h"
#include "kinect_vo/loop_closure.h"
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

/// The back-end (backend.h): keyframe pose graph, loop closure, optimisation. Off in `thesis` (the method as
/// written). Keys in vo_schema.cpp under `backend:`; the helper owning the back-end tunes the values.
struct BackendParams {
  bool enabled = false;
  double keyframe_distance = 0.20;      ///< [m] a tracked frame this far from the last keyframe becomes one
  double keyframe_angle_deg = 15.0;     ///< [deg] ... or turned this far
  std::string vocabulary_file;          ///< bag-of-words vocabulary; empty: config/loop_vocabulary.voc of the package
  double loop_min_age_s = 5.0;          ///< [s] keyframes younger than this are never loop candidates
  double loop_min_score = 0.3;          ///< [-] normalised appearance score a candidate needs
  int loop_candidates = 3;              ///< [-] appearance candidates verified per keyframe
  double loop_search_radius = 1.0;      ///< [m] keyframes within this of the corrected pose are pose candidates
  double loop_search_angle_deg = 45.0;  ///< [deg] ... and within this angle
  /// [m] a verified loop whose two keyframes lie farther apart than this is refused: a wide-baseline match is
  /// measured worse than the VO's own chain between them (measured on 7scenes_redkitchen_a), a revisit is near
  double loop_max_baseline = 0.3;
  LoopVerifyParams verify;      ///< geometric verification (loop_closure.h)
  bool local_ba = false;        ///< local bundle adjustment over the newest keyframes
  int local_ba_window = 8;      ///< [-] keyframes in the local bundle adjustment
  double cloud_voxel = 0.05;    ///< [m] voxel of the per-keyframe cloud kept so the map can follow
  int cloud_max_points = 4000;  ///< [-] points per keyframe cloud at most (12 bytes each)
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
  BackendParams backend;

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
