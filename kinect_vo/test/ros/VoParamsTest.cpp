// The ROS side of the VO configuration against the schema (vo_schema.h): private parameters through
// readVoConfig, and the dynamic_reconfigure parameters of cfg/*.cfg (names, types, defaults, ranges, units).
#include <gtest/gtest.h>

#include <set>
#include <sstream>

#include <kinect_vo/FeatureFrontendConfig.h>
#include <kinect_vo/PoseEstimatorConfig.h>

#include "kinect_vo/ros/vo_params.h"

using namespace kinect_vo;

namespace {

// A private namespace as a tree of XmlRpc structs; lookup walks it like NodeHandle::getParam.
struct Parameters {
  XmlRpc::XmlRpcValue root;  // invalid (nothing set) until the first set() makes it a struct
  void set(const std::string& path, const XmlRpc::XmlRpcValue& value) {
    XmlRpc::XmlRpcValue* node = &root;
    std::istringstream parts(path);
    std::string part, next;
    std::getline(parts, part, '/');
    while (std::getline(parts, next, '/')) {
      node = &(*node)[part];
      part = next;
    }
    (*node)[part] = value;
  }
  ParameterLookup lookup() {
    return [this](const std::string& path, XmlRpc::XmlRpcValue& value) {
      XmlRpc::XmlRpcValue* node = &root;
      std::istringstream parts(path);
      std::string part;
      while (std::getline(parts, part, '/')) {
        if (node->getType() != XmlRpc::XmlRpcValue::TypeStruct || !node->hasMember(part)) return false;
        node = &(*node)[part];
      }
      value = *node;
      return true;
    };
  }
};

XmlRpc::XmlRpcValue toXmlRpc(const VoValue& v) {
  if (std::holds_alternative<bool>(v)) return XmlRpc::XmlRpcValue(std::get<bool>(v));
  if (std::holds_alternative<std::int64_t>(v)) return XmlRpc::XmlRpcValue(static_cast<int>(std::get<std::int64_t>(v)));
  if (std::holds_alternative<double>(v)) return XmlRpc::XmlRpcValue(std::get<double>(v));
  return XmlRpc::XmlRpcValue(std::get<std::string>(v));
}

// Every parameter of a generated Config type is a schema key of the nodelet's stage, of the same type, with
// the default preset's value as default, a slider range inside the key's range and its unit in the description.
template <class LiveConfig>
void expectMatchesSchema(unsigned stage, std::set<std::string>& seen) {
  const auto& descriptions = LiveConfig::__getParamDescriptions__();
  ASSERT_FALSE(descriptions.empty());
  for (const auto& d : descriptions) {
    SCOPED_TRACE(d->name);
    seen.insert(d->name);
    const VoKey* key = findLiveVoKey(d->name);
    ASSERT_NE(key, nullptr) << "no schema key has live name " << d->name;
    EXPECT_TRUE(key->stages & stage) << key->path() << " is not read by this nodelet";
    switch (key->type) {
      case VoType::kBool:
        EXPECT_EQ(d->type, "bool");
        break;
      case VoType::kInt:
        EXPECT_EQ(d->type, "int");
        break;
      case VoType::kReal:
        EXPECT_EQ(d->type, "double");
        break;
      case VoType::kChoice:
        if (d->type == "int") {
          // An int_t enum whose constants are the choices in order.
          for (std::size_t i = 0; i < key->choices.size(); ++i)
            EXPECT_NE(
                d->edit_method.find("'name': '" + key->choices[i] + "', 'type': 'int', 'value': " + std::to_string(i)),
                std::string::npos)
                << key->choices[i];
        } else {
          EXPECT_EQ(d->type, "str");
        }
        break;
    }
    if (key->type == VoType::kInt || key->type == VoType::kReal) {
      EXPECT_NE(d->description.find(key->unitText()), std::string::npos) << "unit " << key->unitText();
    }
    // The slider's ends are valid values of the key.
    for (const LiveConfig* end : {&LiveConfig::__getMin__(), &LiveConfig::__getMax__()}) {
      if (key->type != VoType::kInt && key->type != VoType::kReal) continue;
      dynamic_reconfigure::Config message;
      end->__toMessage__(message);
      VoConfig c = VoConfig::defaults();
      for (const auto& p : message.ints) {
        if (p.name == d->name) {
          ASSERT_EQ(key->set(c, VoValue(static_cast<std::int64_t>(p.value))), "");
        }
      }
      for (const auto& p : message.doubles) {
        if (p.name == d->name) {
          ASSERT_EQ(key->set(c, VoValue(p.value)), "");
        }
      }
      EXPECT_EQ(key->checkRange(c), "");
    }
  }
  // The .cfg defaults are the default configuration's values.
  VoConfig from_cfg = VoConfig::defaults();
  ASSERT_EQ(applyReconfigure(LiveConfig::__getDefault__(), from_cfg), "");
  EXPECT_EQ(describeChanges(VoConfig::defaults(), from_cfg), "");
}

}  // namespace

TEST(VoParams, ReconfigureParametersMatchTheSchema) {
  std::set<std::string> frontend, estimator;
  expectMatchesSchema<FeatureFrontendConfig>(kFrontendStage, frontend);
  expectMatchesSchema<PoseEstimatorConfig>(kEstimatorStage, estimator);
  // Every live key is offered by the nodelet that reads it.
  for (const VoKey& key : voSchema()) {
    if (key.live.empty()) continue;
    const bool in_frontend = frontend.count(key.live) > 0, in_estimator = estimator.count(key.live) > 0;
    EXPECT_TRUE(in_frontend || in_estimator) << key.path() << " (live " << key.live << ") is in no .cfg";
    EXPECT_TRUE(!in_frontend || (key.stages & kFrontendStage)) << key.path();
    EXPECT_TRUE(!in_estimator || (key.stages & kEstimatorStage)) << key.path();
  }
}

TEST(VoParams, ReconfigureRoundTrip) {
  VoConfig config = VoConfig::defaults();
  config.ransac.min_iterations = 33;
  config.ransac.inlier_threshold = 0.07;
  config.gate.enabled = false;
  PoseEstimatorConfig values = PoseEstimatorConfig::__getDefault__();
  toReconfigure(config, values);
  EXPECT_EQ(values.min_iterations, 33);
  EXPECT_DOUBLE_EQ(values.inlier_threshold, 0.07);
  EXPECT_FALSE(values.gate_enabled);
  VoConfig back = VoConfig::defaults();
  ASSERT_EQ(applyReconfigure(values, back), "");
  EXPECT_EQ(describeChanges(config, back), "");

  FeatureFrontendConfig frontend = FeatureFrontendConfig::__getDefault__();
  frontend.clahe = 2;
  frontend.max_features = 120;
  ASSERT_EQ(applyReconfigure(frontend, back), "");
  EXPECT_EQ(back.contrast.mode, ClaheMode::kAuto);
  EXPECT_EQ(back.features.max_features, 120);
  back.contrast.mode = ClaheMode::kOff;
  toReconfigure(back, frontend);
  EXPECT_EQ(frontend.clahe, 0);
}

TEST(VoParams, InvalidReconfigureLeavesTheConfigAlone) {
  const VoConfig before = VoConfig::defaults();
  VoConfig config = before;
  PoseEstimatorConfig values = PoseEstimatorConfig::__getDefault__();
  values.min_iterations = 500;
  values.max_iterations = 100;
  EXPECT_NE(applyReconfigure(values, config), "");
  FeatureFrontendConfig frontend = FeatureFrontendConfig::__getDefault__();
  frontend.min_depth = 5.0;
  frontend.max_depth = 4.0;
  EXPECT_NE(applyReconfigure(frontend, config), "");
  frontend = FeatureFrontendConfig::__getDefault__();
  frontend.clahe = 7;
  EXPECT_NE(applyReconfigure(frontend, config), "");
  dynamic_reconfigure::Config stray;
  dynamic_reconfigure::IntParameter p;
  p.name = "no_such_parameter";
  stray.ints.push_back(p);
  EXPECT_NE(applyReconfigure(stray, config), "");
  EXPECT_EQ(describeChanges(before, config), "");
}

TEST(VoParams, ParametersOverrideTheNamedConfiguration) {
  Parameters params;
  VoConfig config;
  ASSERT_EQ(readVoConfig(params.lookup(), config), "");
  EXPECT_EQ(config.name, "default");
  EXPECT_EQ(describeChanges(VoConfig::defaults(), config), "");

  params.set("config", "thesis");
  params.set("ransac/min_iterations", 30);
  params.set("ransac/inlier_threshold", 1);  // an integer is a fine real
  params.set("features/detector", "akaze");
  ASSERT_EQ(readVoConfig(params.lookup(), config), "");
  EXPECT_EQ(config.name, "thesis");
  EXPECT_EQ(config.ransac.min_iterations, 30);
  EXPECT_DOUBLE_EQ(config.ransac.inlier_threshold, 1.0);
  EXPECT_EQ(config.features.detector, DetectorType::kAkaze);
  EXPECT_EQ(config.local_model.keyframes, VoConfig::thesis().local_model.keyframes);
}

TEST(VoParams, ClaheAcceptsNamesAndBooleans) {
  // rosparam reads a bare on/off as a boolean (YAML 1.1): both spellings mean the same as in a YAML file.
  const std::vector<std::pair<XmlRpc::XmlRpcValue, ClaheMode>> cases = {
      {XmlRpc::XmlRpcValue(true), ClaheMode::kOn},
      {XmlRpc::XmlRpcValue(false), ClaheMode::kOff},
      {XmlRpc::XmlRpcValue("on"), ClaheMode::kOn},
      {XmlRpc::XmlRpcValue("off"), ClaheMode::kOff},
      {XmlRpc::XmlRpcValue("auto"), ClaheMode::kAuto}};
  for (const auto& c : cases) {
    Parameters params;
    params.set("contrast/clahe", c.first);
    VoConfig config;
    ASSERT_EQ(readVoConfig(params.lookup(), config), "");
    EXPECT_EQ(config.contrast.mode, c.second);
  }
}

TEST(VoParams, BadParametersAreErrors) {
  const std::vector<std::pair<std::string, XmlRpc::XmlRpcValue>> bad = {
      {"ransac/min_iteration", XmlRpc::XmlRpcValue(3)},       // typo
      {"gate/enabled", XmlRpc::XmlRpcValue("yes")},           // wrong type
      {"features/max_features", XmlRpc::XmlRpcValue(0)},      // out of range
      {"features/max_features", XmlRpc::XmlRpcValue(300.0)},  // a real for an integer
      {"contrast/clahe", XmlRpc::XmlRpcValue("sometimes")},   // no such mode
      {"ransac", XmlRpc::XmlRpcValue(5)},                     // a section is a namespace
      {"config", XmlRpc::XmlRpcValue("nosuch")}};
  for (const auto& b : bad) {
    SCOPED_TRACE(b.first);
    Parameters params;
    params.set(b.first, b.second);
    VoConfig config = VoConfig::thesis();
    EXPECT_NE(readVoConfig(params.lookup(), config), "");
    EXPECT_EQ(config.name, "default");  // what the nodelet then runs
    EXPECT_EQ(describeChanges(VoConfig::defaults(), config), "");
  }
}

TEST(VoParams, EveryKeyIsAParameter) {
  // Every key set to the thesis's value over the default configuration gives the thesis configuration.
  Parameters params;
  for (const VoKey& key : voSchema()) params.set(key.path(), toXmlRpc(key.get(VoConfig::thesis())));
  VoConfig config;
  ASSERT_EQ(readVoConfig(params.lookup(), config), "");
  EXPECT_EQ(describeChanges(VoConfig::thesis(), config), "");
}

TEST(VoParams, TheEstimatorsBackendInlineIsNoConfigurationKey) {
  // backend/inline (TrackerParams::backend_inline) shares the back-end section's namespace with the schema's keys.
  Parameters params;
  params.set("backend/inline", true);
  VoConfig config;
  EXPECT_EQ(readVoConfig(params.lookup(), config), "");
  EXPECT_TRUE(isNodeletParameter("backend", "inline"));
  EXPECT_FALSE(isNodeletParameter("backend", "enabled"));
  EXPECT_FALSE(isNodeletParameter("ransac", "inline"));
  for (const VoKey& key : voSchema()) EXPECT_FALSE(isNodeletParameter(key.section, key.name)) << key.path();
}
