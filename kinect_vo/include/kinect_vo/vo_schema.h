#pragma once
// The one table of the visual odometry's configuration keys. The YAML loader and writer (vo_config.h), the ROS
// parameters and the dynamic_reconfigure handlers (ros/vo_params.h), the shipped config/*.yaml and the override
// lists in config/nodelets.yaml all walk it, so a key, its type, unit, range and documentation exist once.
//
// Adding a key: add the member (with its default, the thesis's value) to its section's Params struct, and, if
// the default configuration differs, a line in VoConfig::defaults(); then ONE line in the table of buildSchema()
// (src/core/vo_schema.cpp), where the member's name is the YAML / ROS name, its C++ type gives the key's type
// (bool, an integer, a real, or an enum with ChoiceNames), e.g.
//   VO_KEY(ransac, min_iterations, "-", "hypotheses before the early stop may trigger").atLeast(0)
//       .liveAs("min_iterations").stage(kEstimatorStage),
// (unit "-" for dimensionless numbers, "" for bools and choices; the range, the dynamic_reconfigure name and the
// stage are optional). Then regenerate the documentation, `kinect_vo_config --write-docs kinect_vo/config` from the
// repository root (config/default.yaml, thesis.yaml and the lists in nodelets.yaml); VoSchemaTest fails until
// they carry the key. A live key also needs its gen.add line in cfg/*.cfg (VoParamsTest checks it).

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace kinect_vo {

struct VoConfig;

/// A key's value: bool, integer, real, or the name of a choice ("on", "orb", "adaptive").
using VoValue = std::variant<bool, std::int64_t, double, std::string>;

enum class VoType { kBool, kInt, kReal, kChoice };

/// The stage that reads a key: the front-end (FeatureFrontend nodelet), the estimator (PoseEstimator
/// nodelet) or both; the offline runner and the staged pipeline run both. Only documentation depends on it.
enum VoStage : unsigned { kFrontendStage = 1u, kEstimatorStage = 2u, kBothStages = 3u };

struct VoKey {
  std::string section;  ///< YAML map and ROS parameter namespace ("ransac")
  std::string name;     ///< key inside it ("min_iterations")
  VoType type = VoType::kReal;
  std::string unit;  ///< "m", "deg", "px", "bits", "-" (dimensionless) ...; empty for bool and choice keys
  std::string doc;   ///< one sentence for the YAML files and config/nodelets.yaml
  std::vector<std::string> choices;                          ///< kChoice: the names, in the enum's order
  std::vector<std::pair<std::string, std::string>> aliases;  ///< kChoice: other accepted spellings -> name
  double min = -std::numeric_limits<double>::infinity();     ///< valid range (int and real keys)
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false, max_open = false;                     ///< exclusive bounds
  double type_min = -std::numeric_limits<double>::infinity();  ///< what the member type can hold
  double type_max = std::numeric_limits<double>::infinity();
  std::string live;  ///< its dynamic_reconfigure parameter (cfg/*.cfg); empty: not changeable live
  unsigned stages = kBothStages;
  std::function<VoValue(const VoConfig&)> get;           ///< the value, of the key's type
  std::function<void(VoConfig&, const VoValue&)> store;  ///< stores a value of the key's type (use set())

  std::string path() const { return section + "/" + name; }
  /// "bool", "int", "double" or "string" (the types written in config/nodelets.yaml).
  std::string typeName() const;
  /// The unit and choices as documented: "[m]", "[-]", "off | on | auto", "" for bool.
  std::string unitText() const;
  /// Converts `value` to the key's type (an integer to a real; a bool or a string through the aliases to a
  /// choice) and stores it in `config`. Returns why not (wrong type, unknown name, out of the member's range);
  /// the valid range is validate()'s business.
  std::string set(VoConfig& config, const VoValue& value) const;
  /// Empty if the key's value in `config` lies in its valid range (reals also finite), else the message.
  std::string checkRange(const VoConfig& config) const;
  /// The valid range as text ("[0, inf)", "(0, 1)"), empty when unbounded.
  std::string rangeText() const;

  // Table builders (voSchema() only).
  VoKey& atLeast(double lo) {
    min = lo;
    return *this;
  }
  VoKey& above(double lo) {
    min = lo;
    min_open = true;
    return *this;
  }
  VoKey& between(double lo, double hi) {
    min = lo;
    max = hi;
    return *this;
  }
  VoKey& inside(double lo, double hi) {
    min = lo;
    max = hi;
    min_open = max_open = true;
    return *this;
  }
  VoKey& liveAs(const char* parameter) {
    live = parameter;
    return *this;
  }
  VoKey& stage(unsigned s) {
    stages = s;
    return *this;
  }
  VoKey& alias(const char* spelling, const char* choice) {
    aliases.emplace_back(spelling, choice);
    return *this;
  }
};

/// Every key, section by section, in the order the YAML files list them.
const std::vector<VoKey>& voSchema();
/// The section names in order (mask, contrast, features, matching, ransac, refine, local_model, gate, planar).
const std::vector<std::string>& voSections();
/// The key `section`/`name`, or nullptr.
const VoKey* findVoKey(const std::string& section, const std::string& name);
/// The key whose dynamic_reconfigure parameter is `parameter`, or nullptr.
const VoKey* findLiveVoKey(const std::string& parameter);

/// A value as a YAML scalar: true/false, integers, reals in the shortest text that reads back exactly, names.
std::string formatVoValue(const VoValue& value);

/// What differs between two configurations, key by key ("ransac/min_iterations 20 -> 30, gate/enabled true ->
/// false"); empty when every key is equal (the name is not a key).
std::string describeChanges(const VoConfig& before, const VoConfig& after);

/// `head` ("  min_depth: 0.3"), padded to the comment column (34), then "# <type> [<unit>]: <doc>" (and the
/// live parameter's name with `with_live`), wrapped at 118 columns; continuation lines are `continuation`, padded
/// to the comment column, then "#   ". Ends with a newline.
std::string documentedLine(const std::string& head, const VoKey& key, bool with_live, const std::string& continuation);

/// The override list of config/nodelets.yaml for a nodelet running `stage`: one commented line per key
/// ("  # ransac/min_iterations: 20   # int [-]: ..."), values from `preset`, each line indented by `indent`.
std::string voParameterDoc(const VoConfig& preset, unsigned stage, const std::string& indent);

/// config/nodelets.yaml's text with every generated key list rewritten: the lines between a line containing
/// kVoDocBegin and the next containing kVoDocEnd become voParameterDoc(VoConfig::defaults(), stage, indent) for the
/// stage of the nodelet whose top-level key they sit under (feature_frontend, pose_estimator). Empty `error` on
/// success; otherwise `error` says what is wrong (no list for a nodelet, an unterminated one).
std::string regenerateVoParameterDocs(const std::string& nodelets_yaml, std::string& error);
constexpr const char* kVoDocBegin = "--- generated from the schema (include/kinect_vo/vo_schema.h)";
constexpr const char* kVoDocEnd = "--- end of the generated list ---";

}  // namespace kinect_vo
