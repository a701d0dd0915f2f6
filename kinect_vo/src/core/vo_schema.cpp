#include "kinect_vo/vo_schema.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <type_traits>

#include "kinect_vo/vo_config.h"

namespace kinect_vo {
namespace {

// The names of an enum's values, in declaration order (the value is the index).
template <typename E>
struct ChoiceNames;
template <>
struct ChoiceNames<ClaheMode> {
  static std::vector<std::string> get() { return {"off", "on", "auto"}; }
};
template <>
struct ChoiceNames<DetectorType> {
  static std::vector<std::string> get() { return {"orb", "akaze", "brisk"}; }
};
template <>
struct ChoiceNames<RansacParams::EarlyStop> {
  static std::vector<std::string> get() { return {"running_mean", "adaptive"}; }
};

// A key whose value is `ref(config)` (a reference into VoConfig); type, accessors and the type's range follow the
// member's C++ type. A std::string member is a free-text key: kChoice with no choices (set() takes any string).
template <typename Ref>
VoKey makeKeyOf(const char* section, const char* name, const char* unit, const char* doc, Ref ref) {
  using T = std::decay_t<decltype(ref(std::declval<VoConfig&>()))>;
  VoKey k;
  k.section = section;
  k.name = name;
  k.unit = unit;
  k.doc = doc;
  if constexpr (std::is_same_v<T, bool>) {
    k.type = VoType::kBool;
    k.get = [ref](const VoConfig& c) { return VoValue(ref(c)); };
    k.store = [ref](VoConfig& c, const VoValue& v) { ref(c) = std::get<bool>(v); };
  } else if constexpr (std::is_same_v<T, std::string>) {
    k.type = VoType::kChoice;
    k.get = [ref](const VoConfig& c) { return VoValue(ref(c)); };
    k.store = [ref](VoConfig& c, const VoValue& v) { ref(c) = std::get<std::string>(v); };
  } else if constexpr (std::is_enum_v<T>) {
    k.type = VoType::kChoice;
    k.choices = ChoiceNames<T>::get();
    k.get = [ref](const VoConfig& c) { return VoValue(ChoiceNames<T>::get().at(static_cast<std::size_t>(ref(c)))); };
    k.store = [ref](VoConfig& c, const VoValue& v) {
      const std::vector<std::string> names = ChoiceNames<T>::get();
      for (std::size_t i = 0; i < names.size(); ++i)
        if (names[i] == std::get<std::string>(v)) ref(c) = static_cast<T>(i);
    };
  } else if constexpr (std::is_integral_v<T>) {
    k.type = VoType::kInt;
    k.type_min = static_cast<double>(std::numeric_limits<T>::min());
    k.type_max = static_cast<double>(std::numeric_limits<T>::max());
    k.get = [ref](const VoConfig& c) { return VoValue(static_cast<std::int64_t>(ref(c))); };
    k.store = [ref](VoConfig& c, const VoValue& v) { ref(c) = static_cast<T>(std::get<std::int64_t>(v)); };
  } else {
    static_assert(std::is_floating_point_v<T>, "a VoConfig key is bool, a string, an enum, an integer or a real");
    k.type = VoType::kReal;
    k.get = [ref](const VoConfig& c) { return VoValue(static_cast<double>(ref(c))); };
    k.store = [ref](VoConfig& c, const VoValue& v) { ref(c) = static_cast<T>(std::get<double>(v)); };
  }
  return k;
}

// A key of member `Field` of section `Section` of VoConfig.
template <auto Section, auto Field>
VoKey makeKey(const char* section, const char* name, const char* unit, const char* doc) {
  return makeKeyOf(section, name, unit, doc, [](auto& c) -> decltype(auto) { return ((c.*Section).*Field); });
}

// One line per key. `field` is the member of the section's Params struct; the YAML / ROS name is the same
// unless given (VO_KEY_NAMED).
#define VO_KEY(section, field, unit, doc) \
  makeKey<&VoConfig::section, &decltype(VoConfig::section)::field>(#section, #field, unit, doc)
#define VO_KEY_NAMED(section, field, name, unit, doc) \
  makeKey<&VoConfig::section, &decltype(VoConfig::section)::field>(#section, name, unit, doc)
// The back-end's loop verification (BackendParams::verify, LoopVerifyParams) as backend/verify_<field>.
#define VO_VERIFY_KEY(field, unit, doc) \
  makeKeyOf("backend", "verify_" #field, unit, doc, [](auto& c) -> decltype(auto) { return (c.backend.verify.field); })

std::vector<VoKey> buildSchema() {
  std::vector<VoKey> keys = {
      VO_KEY(mask, min_depth, "m", "nearest usable depth (the Kinect v1 sees nothing below 0.5 m)")
          .atLeast(0)
          .liveAs("min_depth")
          .stage(kFrontendStage),
      VO_KEY(mask, max_depth, "m", "farthest usable depth (noise about 40 mm at 5 m)")
          .liveAs("max_depth")
          .stage(kFrontendStage),
      VO_KEY(mask, erode_radius, "px", "erosion of the valid-depth mask: keypoints stay off depth edges")
          .atLeast(0)
          .stage(kFrontendStage),
      VO_KEY_NAMED(contrast, mode, "clahe", "",
                   "CLAHE on the L channel; auto: only while the last frame had fewer than auto_min_features "
                   "features (true/false read as on/off)")
          .alias("true", "on")
          .alias("false", "off")
          .liveAs("clahe")
          .stage(kFrontendStage),
      VO_KEY(contrast, clip_limit, "-", "CLAHE contrast limit (per-tile histogram clip, OpenCV's unit)")
          .above(0)
          .liveAs("clip_limit")
          .stage(kFrontendStage),
      VO_KEY(contrast, tile_grid, "-", "CLAHE tiles per image side").atLeast(1).stage(kFrontendStage),
      VO_KEY(contrast, auto_min_features, "-", "clahe auto: CLAHE while the last frame had fewer features than this")
          .stage(kFrontendStage),
      VO_KEY(features, detector, "", "feature detector and descriptor; also sets the default matching/max_distance"),
      VO_KEY(features, max_features, "-", "feature cap per frame (the strongest responses are kept)")
          .atLeast(1)
          .liveAs("max_features")
          .stage(kFrontendStage),
      VO_KEY(features, orb_levels, "-", "ORB pyramid levels").atLeast(1).stage(kFrontendStage),
      VO_KEY(features, orb_scale, "-", "ORB pyramid scale factor (the estimator scales guided_radius by it)").above(1),
      VO_KEY(features, orb_fast_threshold, "grey levels", "ORB FAST corner threshold")
          .liveAs("orb_fast_threshold")
          .stage(kFrontendStage),
      VO_KEY(features, undistort_keypoints, "", "undistort keypoint pixels before back-projection (TUM fr1: k1 = 0.26)")
          .stage(kFrontendStage),
      VO_KEY(features, balance_cells, "-",
             "spread the keypoints over a grid this many cells wide (0: off, the strongest overall; 8 against "
             "strongly textured moving objects, docs/robustness.md)")
          .atLeast(0)
          .stage(kFrontendStage),
      VO_KEY(features, balance_oversample, "-", "with balance_cells: candidates detected per kept feature")
          .atLeast(1)
          .stage(kFrontendStage),
      VO_KEY(matching, max_distance, "bits",
             "matches with a larger Hamming distance are dropped; negative: the detector's default (ORB 35, "
             "AKAZE 70, BRISK 80)")
          .liveAs("max_distance")
          .stage(kEstimatorStage),
      VO_KEY(matching, guided, "",
             "guided matching: compare each feature only with landmarks projected near it "
             "by a constant-velocity pose guess")
          .stage(kEstimatorStage),
      VO_KEY(matching, guided_radius, "px", "guided search radius around a feature at pyramid level 0")
          .stage(kEstimatorStage),
      VO_KEY(matching, guided_min_matches, "-", "fewer guided matches: match again by brute force")
          .stage(kEstimatorStage),
      VO_KEY(ransac, base_size, "-", "correspondences per hypothesis (the thesis tested 5-8 and chose 7)")
          .atLeast(3)
          .stage(kEstimatorStage),
      VO_KEY(ransac, inlier_threshold, "m", "a correspondence is an inlier if |T*src - dst| is below this")
          .above(0)
          .liveAs("inlier_threshold")
          .stage(kEstimatorStage),
      VO_KEY(ransac, min_iterations, "-", "hypotheses before the early stop may trigger")
          .atLeast(0)
          .liveAs("min_iterations")
          .stage(kEstimatorStage),
      VO_KEY(ransac, max_iterations, "-", "hypotheses at most")
          .atLeast(1)
          .liveAs("max_iterations")
          .stage(kEstimatorStage),
      VO_KEY(ransac, min_correspondences, "-", "fewer matches: no estimate, LOST").atLeast(3).stage(kEstimatorStage),
      VO_KEY(ransac, min_inliers, "-", "fewer inliers in the best hypothesis: no estimate, LOST")
          .liveAs("min_inliers")
          .stage(kEstimatorStage),
      VO_KEY(ransac, seed, "-", "random seed (runs are reproducible per seed)").stage(kEstimatorStage),
      VO_KEY(ransac, early_stop, "",
             "running_mean (the thesis): stop when a hypothesis beats the running mean inlier ratio; adaptive: "
             "once an all-inlier base was drawn with probability confidence")
          .stage(kEstimatorStage),
      VO_KEY(ransac, confidence, "-", "early_stop adaptive: probability of having drawn one all-inlier base")
          .inside(0, 1)
          .stage(kEstimatorStage),
      VO_KEY(refine, enabled, "",
             "refine the RANSAC pose by Gauss-Newton on noise-weighted reprojection and depth "
             "residuals")
          .stage(kEstimatorStage),
      VO_KEY(refine, iterations, "-", "Gauss-Newton steps at most").atLeast(0).stage(kEstimatorStage),
      VO_KEY(refine, pixel_sigma, "px", "keypoint position noise at pyramid level 0").above(0).stage(kEstimatorStage),
      VO_KEY(refine, depth_sigma_at_1m, "m", "depth noise at 1 m; it grows with the depth squared")
          .above(0)
          .stage(kEstimatorStage),
      VO_KEY(refine, huber, "-", "residuals beyond this many sigmas count linearly").above(0).stage(kEstimatorStage),
      VO_KEY(refine, inlier_sigmas, "-", "after refinement, inliers have a normalised residual below this")
          .above(0)
          .stage(kEstimatorStage),
      VO_KEY(refine, estimate_scales, "",
             "after a first pass, scale the pixel and depth sigmas by robust scales of this frame's residuals "
             "(1.4826 x median absolute value, at least 20 observations) and refine again")
          .stage(kEstimatorStage),
      VO_KEY(refine, scale_bound, "-", "estimate_scales: each factor stays within [1 / this, this]")
          .between(1, 100)
          .stage(kEstimatorStage),
      VO_KEY(refine, scaled_inlier_gate, "",
             "estimate_scales: judge the inliers after refinement in the measured sigmas")
          .stage(kEstimatorStage),
      VO_KEY(local_model, frames, "-", "recent poses the local model is drawn from (1: frame to frame; thesis 17)")
          .atLeast(1)
          .stage(kEstimatorStage),
      VO_KEY(local_model, stride, "-", "every stride-th recent pose is used").atLeast(1).stage(kEstimatorStage),
      VO_KEY(local_model, depth_weighted_fusion, "",
             "fuse repeated observations weighted by their inverse depth variance instead of the plain mean")
          .stage(kEstimatorStage),
      VO_KEY(local_model, keyframes, "-",
             "also use the landmarks of this many keyframes nearest the predicted pose "
             "(0: recent poses only)")
          .stage(kEstimatorStage),
      VO_KEY(local_model, keyframe_angle_deg, "deg",
             "a pose farther than this and keyframe_distance from every "
             "keyframe becomes one")
          .stage(kEstimatorStage),
      VO_KEY(local_model, keyframe_distance, "m", "the distance limit of the keyframe rule").stage(kEstimatorStage),
      VO_KEY(local_model, cull_stale, "",
             "forget landmarks no recent pose or keyframe holds (the map then grows "
             "with new places, not with time)")
          .stage(kEstimatorStage),
      VO_KEY(local_model, keyframe_radius, "m",
             "only keyframes this close to the predicted (while lost: the held) pose join the model (0: no limit)")
          .atLeast(0)
          .stage(kEstimatorStage),
      VO_KEY(gate, enabled, "", "static gating: motion below both limits keeps the held pose")
          .liveAs("gate_enabled")
          .stage(kEstimatorStage),
      VO_KEY(gate, translation, "m", "static gate translation limit")
          .atLeast(0)
          .liveAs("gate_translation")
          .stage(kEstimatorStage),
      VO_KEY(gate, rotation_deg, "deg", "static gate rotation limit")
          .atLeast(0)
          .liveAs("gate_rotation_deg")
          .stage(kEstimatorStage),
      VO_KEY(planar, enabled, "",
             "ground-robot planar mode: z, roll and pitch of the camera stay at the mount's values (base_frame "
             "-> camera frame from TF), x, y and yaw follow the measurement")
          .stage(kEstimatorStage),
      VO_KEY(planar, camera_height, "m",
             "optical centre above the floor, used only when no mount is known "
             "(offline runner)")
          .stage(kEstimatorStage),
      VO_KEY(planar, camera_pitch_deg, "deg", "downward tilt of the optical axis, used only when no mount is known")
          .inside(-90, 90)
          .stage(kEstimatorStage),
      VO_KEY(backend, enabled, "",
             "the back-end: keyframe pose graph, loop closure and optimisation; the corrected poses go to map")
          .stage(kEstimatorStage),
      VO_KEY(backend, keyframe_distance, "m", "a tracked frame this far from the last back-end keyframe becomes one")
          .above(0)
          .stage(kEstimatorStage),
      VO_KEY(backend, keyframe_angle_deg, "deg", "... or one turned this far from it").above(0).stage(kEstimatorStage),
      VO_KEY(backend, vocabulary_file, "",
             "bag-of-words vocabulary for loops by appearance; empty: the package's config/loop_vocabulary.voc")
          .stage(kEstimatorStage),
      VO_KEY(backend, loop_min_age_s, "s", "keyframes younger than this are never loop candidates")
          .atLeast(0)
          .stage(kEstimatorStage),
      VO_KEY(backend, loop_min_score, "-",
             "normalised appearance score (against the query's predecessor) a candidate needs")
          .atLeast(0)
          .stage(kEstimatorStage),
      VO_KEY(backend, loop_candidates, "-", "loop candidates verified per keyframe, by appearance and by pose each")
          .atLeast(0)
          .stage(kEstimatorStage),
      VO_KEY(backend, loop_search_radius, "m", "older keyframes within this of the corrected pose are pose candidates")
          .atLeast(0)
          .stage(kEstimatorStage),
      VO_KEY(backend, loop_search_angle_deg, "deg", "... and turned at most this far from it")
          .between(0, 180)
          .stage(kEstimatorStage),
      VO_KEY(backend, loop_max_baseline, "m",
             "a verified loop between keyframes farther apart than this is refused (a wide-baseline match is measured "
             "worse than the odometry between them)")
          .above(0)
          .stage(kEstimatorStage),
      VO_VERIFY_KEY(max_distance, "bits", "loop verification: Hamming distance a match may have at most")
          .atLeast(0)
          .stage(kEstimatorStage),
      VO_VERIFY_KEY(ratio, "-", "loop verification: best / second-best distance ratio a match must beat (0: off)")
          .between(0, 1)
          .stage(kEstimatorStage),
      VO_VERIFY_KEY(inlier_threshold, "m", "loop verification: RANSAC 3D inlier distance")
          .above(0)
          .stage(kEstimatorStage),
      VO_VERIFY_KEY(ransac_iterations, "-", "loop verification: RANSAC hypotheses at most")
          .atLeast(1)
          .stage(kEstimatorStage),
      VO_VERIFY_KEY(min_inliers, "-", "loop verification: inliers after refinement a loop needs")
          .atLeast(3)
          .stage(kEstimatorStage),
      VO_VERIFY_KEY(min_inlier_ratio, "-", "loop verification: inliers / matches a loop needs")
          .between(0, 1)
          .stage(kEstimatorStage),
      VO_VERIFY_KEY(seed, "-", "loop verification: RANSAC seed (runs are reproducible)").stage(kEstimatorStage),
      VO_KEY(backend, local_ba, "", "local bundle adjustment over the newest keyframes and their landmarks")
          .stage(kEstimatorStage),
      VO_KEY(backend, local_ba_window, "-", "keyframes in the local bundle adjustment")
          .atLeast(3)
          .stage(kEstimatorStage),
      VO_KEY(backend, cloud_voxel, "m", "voxel of the per-keyframe cloud kept so that the map follows the corrections")
          .above(0)
          .stage(kEstimatorStage),
      VO_KEY(backend, cloud_max_points, "-", "points per keyframe cloud at most (12 bytes each)")
          .atLeast(1)
          .stage(kEstimatorStage),
  };
  return keys;
}

#undef VO_KEY
#undef VO_KEY_NAMED
#undef VO_VERIFY_KEY

std::string formatBound(double v) {
  if (std::isinf(v)) return v < 0 ? "-inf" : "inf";
  return formatVoValue(VoValue(v));
}

}  // namespace

const std::vector<VoKey>& voSchema() {
  static const std::vector<VoKey> schema = buildSchema();
  return schema;
}

const std::vector<std::string>& voSections() {
  static const std::vector<std::string> sections = [] {
    std::vector<std::string> s;
    for (const VoKey& k : voSchema())
      if (s.empty() || s.back() != k.section) s.push_back(k.section);
    return s;
  }();
  return sections;
}

const VoKey* findVoKey(const std::string& section, const std::string& name) {
  for (const VoKey& k : voSchema())
    if (k.section == section && k.name == name) return &k;
  return nullptr;
}

const VoKey* findLiveVoKey(const std::string& parameter) {
  for (const VoKey& k : voSchema())
    if (!k.live.empty() && k.live == parameter) return &k;
  return nullptr;
}

std::string VoKey::typeName() const {
  switch (type) {
    case VoType::kBool:
      return "bool";
    case VoType::kInt:
      return "int";
    case VoType::kReal:
      return "double";
    case VoType::kChoice:
      return "string";
  }
  return "?";
}

std::string VoKey::unitText() const {
  if (type == VoType::kChoice) {
    std::string text;
    for (const std::string& c : choices) text += (text.empty() ? "" : " | ") + c;
    return text;
  }
  return unit.empty() ? "" : "[" + unit + "]";
}

std::string VoKey::set(VoConfig& config, const VoValue& value) const {
  const std::string where = path() + ": ";
  switch (type) {
    case VoType::kBool:
      if (!std::holds_alternative<bool>(value)) return where + "expected true or false";
      store(config, value);
      return {};
    case VoType::kInt: {
      if (!std::holds_alternative<std::int64_t>(value)) return where + "expected an integer";
      const auto v = std::get<std::int64_t>(value);
      if (static_cast<double>(v) < type_min || static_cast<double>(v) > type_max)
        return where + std::to_string(v) + " does not fit (" + formatBound(type_min) + ".." + formatBound(type_max) +
               ")";
      store(config, value);
      return {};
    }
    case VoType::kReal:
      if (std::holds_alternative<std::int64_t>(value))
        store(config, VoValue(static_cast<double>(std::get<std::int64_t>(value))));
      else if (std::holds_alternative<double>(value))
        store(config, value);
      else
        return where + "expected a number";
      return {};
    case VoType::kChoice: {
      std::string name;
      if (std::holds_alternative<std::string>(value))
        name = std::get<std::string>(value);
      else if (std::holds_alternative<bool>(value))
        name = std::get<bool>(value) ? "true" : "false";
      else
        return where + "expected one of " + unitText();
      for (const auto& a : aliases)
        if (a.first == name) name = a.second;
      if (choices.empty()) {  // free text (a file name)
        store(config, VoValue(name));
        return {};
      }
      for (const std::string& c : choices)
        if (c == name) {
          store(config, VoValue(name));
          return {};
        }
      return where + "must be " + unitText() + ", not '" + name + "'";
    }
  }
  return where + "unknown type";
}

std::string VoKey::rangeText() const {
  if (std::isinf(min) && std::isinf(max)) return {};
  return (min_open ? "(" : "[") + formatBound(min) + ", " + formatBound(max) +
         (max_open || std::isinf(max) ? ")" : "]");
}

std::string VoKey::checkRange(const VoConfig& config) const {
  if (type != VoType::kInt && type != VoType::kReal) return {};
  const VoValue value = get(config);
  const double v = type == VoType::kInt ? static_cast<double>(std::get<std::int64_t>(value)) : std::get<double>(value);
  const bool ok = std::isfinite(v) && (min_open ? v > min : v >= min) && (max_open ? v < max : v <= max);
  if (ok) return {};
  return path() + " must be " + (rangeText().empty() ? "finite" : "in " + rangeText()) + ", not " +
         formatVoValue(value);
}

std::string formatVoValue(const VoValue& value) {
  if (std::holds_alternative<bool>(value)) return std::get<bool>(value) ? "true" : "false";
  if (std::holds_alternative<std::int64_t>(value)) return std::to_string(std::get<std::int64_t>(value));
  if (std::holds_alternative<std::string>(value)) return std::get<std::string>(value);
  const double v = std::get<double>(value);
  if (std::isnan(v)) return ".nan";
  if (std::isinf(v)) return v < 0 ? "-.inf" : ".inf";
  // The shortest text that reads back to the same double: fixed-point in the everyday range (30.0, not 3e+01),
  // exponent notation outside it; with a decimal point so that YAML reads a real.
  char text[64];
  const bool fixed = v == 0.0 || (std::abs(v) >= 1e-4 && std::abs(v) < 1e15);
  for (int digits = fixed ? 0 : 1; digits <= 17; ++digits) {
    std::snprintf(text, sizeof text, fixed ? "%.*f" : "%.*g", digits, v);
    if (std::strtod(text, nullptr) == v) break;
  }
  std::string s = text;
  // "1.0e-05", not "1e-05": YAML 1.1 (rosparam) reads a real without a point as a string.
  if (s.find('.') == std::string::npos) s.insert(std::min(s.find('e'), s.size()), ".0");
  return s;
}

std::string describeChanges(const VoConfig& before, const VoConfig& after) {
  std::string changes;
  for (const VoKey& k : voSchema()) {
    const VoValue was = k.get(before), now = k.get(after);
    if (was == now) continue;
    changes += (changes.empty() ? "" : ", ") + k.path() + " " + formatVoValue(was) + " -> " + formatVoValue(now);
  }
  return changes;
}

std::string documentedLine(const std::string& head, const VoKey& key, bool with_live, const std::string& continuation) {
  constexpr std::size_t kCommentColumn = 34, kWidth = 118;
  std::string comment = "# " + key.typeName();
  if (!key.unitText().empty()) comment += (key.type == VoType::kChoice ? ", " : " ") + key.unitText();
  comment += ": " + key.doc;
  if (with_live && !key.live.empty()) comment += key.live == key.name ? " (live)" : " (live: " + key.live + ")";
  std::string current = head + std::string(head.size() + 1 < kCommentColumn ? kCommentColumn - head.size() : 1, ' ');
  const std::size_t column = current.size();
  const std::string wrapped =
      continuation + std::string(column > continuation.size() ? column - continuation.size() : 1, ' ') + "#   ";
  // Word by word; a word that would pass the width starts a continuation line.
  std::ostringstream out;
  std::istringstream words(comment);
  std::string word;
  bool line_has_words = false;
  while (words >> word) {
    if (line_has_words && current.size() + 1 + word.size() > kWidth) {
      out << current << "\n";
      current = wrapped;
      line_has_words = false;
    }
    if (line_has_words) current += " ";
    current += word;
    line_has_words = true;
  }
  out << current << "\n";
  return out.str();
}

std::string voParameterDoc(const VoConfig& preset, unsigned stage, const std::string& indent) {
  std::string out;
  for (const VoKey& k : voSchema()) {
    if (!(k.stages & stage)) continue;
    std::string value = formatVoValue(k.get(preset));
    if (k.type == VoType::kChoice) value = "\"" + value + "\"";  // rosparam's YAML 1.1 reads a bare on/off as bool
    out += documentedLine(indent + "# " + k.path() + ": " + value, k, true, indent + "#");
  }
  return out;
}

std::string regenerateVoParameterDocs(const std::string& nodelets_yaml, std::string& error) {
  const std::vector<std::pair<std::string, unsigned>> nodelets = {{"feature_frontend", kFrontendStage},
                                                                  {"pose_estimator", kEstimatorStage}};
  std::istringstream in(nodelets_yaml);
  std::string out, line, nodelet;
  std::vector<std::string> done;
  bool inside = false;
  error.clear();
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != ' ' && line[0] != '#') nodelet = line.substr(0, line.find(':'));
    if (inside) {
      if (line.find(kVoDocEnd) == std::string::npos) continue;  // the old list goes
      inside = false;
    } else if (line.find(kVoDocBegin) != std::string::npos) {
      unsigned stage = 0;
      for (const auto& n : nodelets)
        if (n.first == nodelet) stage = n.second;
      if (!stage) {
        error = "a generated VO key list under '" + nodelet + "', which runs no VO stage";
        return {};
      }
      out += line + "\n";
      out += voParameterDoc(VoConfig::defaults(), stage, line.substr(0, line.find('#')));
      done.push_back(nodelet);
      inside = true;
      continue;
    }
    out += line + "\n";
  }
  if (inside) error = "the generated VO key list under '" + nodelet + "' has no end line";
  for (const auto& n : nodelets)
    if (std::find(done.begin(), done.end(), n.first) == done.end())
      error = "no generated VO key list under '" + n.first + "'";
  return out;
}

}  // namespace kinect_vo
