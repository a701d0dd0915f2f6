// The configuration schema (vo_schema.h) and the files generated from it: config/default.yaml and thesis.yaml
// are the presets, config/nodelets.yaml lists every key each nodelet reads, and every key survives YAML.
#include <unistd.h>

#include <fstream>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "kinect_vo/vo_config.h"
#include "kinect_vo/vo_schema.h"

using namespace kinect_vo;

namespace {

const std::string kConfigDir = std::string(KINECT_VO_SOURCE_DIR) + "/config/";

std::string readText(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string writeTemp(const std::string& text) {
  char tmpl[] = "/tmp/kinect_vo_schema_XXXXXX";
  const int fd = ::mkstemp(tmpl);
  ::close(fd);
  std::ofstream(tmpl) << text;
  return tmpl;
}

const char* kRegenerate = "regenerate with: kinect_vo_config --write-docs kinect_vo/config";

// A valid value of `key` different from its value in `config` (stored in it), or false if none was found.
bool perturb(const VoKey& key, VoConfig& config) {
  const VoValue was = key.get(config);
  std::vector<VoValue> candidates;
  switch (key.type) {
    case VoType::kBool:
      candidates = {VoValue(!std::get<bool>(was))};
      break;
    case VoType::kInt: {
      const std::int64_t v = std::get<std::int64_t>(was);
      candidates = {VoValue(v + 1), VoValue(v - 1), VoValue(v + 7)};
      break;
    }
    case VoType::kReal: {
      const double v = std::get<double>(was);
      candidates = {VoValue(v + 0.25), VoValue(v * 0.5), VoValue(v - 0.25), VoValue(v + 1.0)};
      break;
    }
    case VoType::kChoice:
      for (const std::string& c : key.choices) candidates.emplace_back(c);
      if (key.choices.empty()) candidates.emplace_back(std::string("some dir/a file.voc"));  // free text
      break;
  }
  for (const VoValue& candidate : candidates) {
    VoConfig trial = config;
    if (!key.set(trial, candidate).empty() || !trial.validate().empty() || key.get(trial) == was) continue;
    config = trial;
    return true;
  }
  return false;
}

}  // namespace

TEST(VoSchema, KeysAreDocumentedOnce) {
  std::set<std::string> paths, live;
  for (const VoKey& key : voSchema()) {
    SCOPED_TRACE(key.path());
    EXPECT_TRUE(paths.insert(key.path()).second) << "defined twice";
    if (!key.live.empty()) {
      EXPECT_TRUE(live.insert(key.live).second) << "live name used twice: " << key.live;
    }
    EXPECT_FALSE(key.doc.empty());
    EXPECT_EQ(key.doc.find('\n'), std::string::npos);
    const bool numeric = key.type == VoType::kInt || key.type == VoType::kReal;
    EXPECT_EQ(key.unit.empty(), !numeric) << "numbers carry a unit ('-' if none), bools and choices none";
    EXPECT_NE(key.stages & kBothStages, 0u);
    EXPECT_EQ(findVoKey(key.section, key.name), &key);
    // Both presets are inside every range.
    EXPECT_EQ(key.checkRange(VoConfig::defaults()), "");
    EXPECT_EQ(key.checkRange(VoConfig::thesis()), "");
  }
  EXPECT_EQ(voSections(), (std::vector<std::string>{"mask", "contrast", "features", "matching", "ransac", "refine",
                                                    "local_model", "gate", "planar", "backend"}));
}

TEST(VoSchema, ChoicesAreTheEnumsNames) {
  const VoKey* detector = findVoKey("features", "detector");
  ASSERT_NE(detector, nullptr);
  for (const std::string& name : detector->choices) {
    DetectorType type;
    ASSERT_TRUE(parseDetectorType(name, type)) << name;
    EXPECT_EQ(toString(type), name);
  }
  for (ClaheMode mode : {ClaheMode::kOff, ClaheMode::kOn, ClaheMode::kAuto}) {
    ClaheMode back = ClaheMode::kOn;
    ASSERT_TRUE(parseClaheMode(claheModeName(mode), back));
    EXPECT_EQ(back, mode);
  }
  ClaheMode mode = ClaheMode::kAuto;
  EXPECT_TRUE(parseClaheMode("false", mode));
  EXPECT_EQ(mode, ClaheMode::kOff);
  EXPECT_TRUE(parseClaheMode("true", mode));
  EXPECT_EQ(mode, ClaheMode::kOn);
  EXPECT_FALSE(parseClaheMode("sometimes", mode));
  EXPECT_EQ(mode, ClaheMode::kOn);
}

TEST(VoSchema, ValuesFormatShortAndExact) {
  EXPECT_EQ(formatVoValue(VoValue(0.1)), "0.1");
  EXPECT_EQ(formatVoValue(VoValue(30.0)), "30.0");
  EXPECT_EQ(formatVoValue(VoValue(0.003)), "0.003");
  EXPECT_EQ(formatVoValue(VoValue(1e-6)), "1.0e-06");
  EXPECT_EQ(formatVoValue(VoValue(std::int64_t{-1})), "-1");
  EXPECT_EQ(formatVoValue(VoValue(false)), "false");
  const double awkward = 0.1 + 0.2;
  EXPECT_EQ(std::stod(formatVoValue(VoValue(awkward))), awkward);
}

TEST(VoSchema, ShippedFilesAreThePresets) {
  for (const std::pair<const char*, VoConfig>& preset :
       {std::make_pair("default", VoConfig::defaults()), std::make_pair("thesis", VoConfig::thesis())}) {
    SCOPED_TRACE(preset.first);
    const std::string path = kConfigDir + preset.first + ".yaml";
    const std::string text = readText(path);
    ASSERT_FALSE(text.empty()) << path;
    EXPECT_EQ(text, toYaml(preset.second)) << kRegenerate;
    EXPECT_EQ(text.find("\nbase:"), std::string::npos);
    for (const VoKey& key : voSchema())
      EXPECT_NE(text.find("\n  " + key.name + ": "), std::string::npos) << key.path() << " missing";
    // Loaded over the other preset, every key is the file's.
    VoConfig loaded = std::string(preset.first) == "default" ? VoConfig::thesis() : VoConfig::defaults();
    ASSERT_EQ(loadVoConfig(path, loaded), "");
    EXPECT_EQ(loaded.name, preset.first);
    EXPECT_EQ(describeChanges(preset.second, loaded), "");
    EXPECT_EQ(toYaml(loaded), text);
  }
}

TEST(VoSchema, NodeletsYamlListsEveryKeyWithItsDefault) {
  const std::string text = readText(kConfigDir + "nodelets.yaml");
  ASSERT_FALSE(text.empty());
  std::string error;
  EXPECT_EQ(regenerateVoParameterDocs(text, error), text) << kRegenerate;
  EXPECT_EQ(error, "");
  for (const VoKey& key : voSchema())
    EXPECT_NE(text.find("  # " + key.path() + ": "), std::string::npos) << key.path() << " missing";
  // The default configuration's values, not the thesis's (min_iterations was documented as 60).
  EXPECT_NE(text.find("  # ransac/min_iterations: 20 "), std::string::npos);
  // A list that has drifted is found: a stale value, a missing end line.
  std::string stale = text;
  stale.replace(stale.find("  # ransac/min_iterations: 20 "), 30, "  # ransac/min_iterations: 60 ");
  EXPECT_NE(regenerateVoParameterDocs(stale, error), stale);
  const std::size_t end = text.rfind(kVoDocEnd);
  regenerateVoParameterDocs(text.substr(0, end), error);
  EXPECT_NE(error, "");
}

TEST(VoSchema, EveryKeySurvivesYaml) {
  for (const VoKey& key : voSchema()) {
    SCOPED_TRACE(key.path());
    VoConfig changed = VoConfig::defaults();
    ASSERT_TRUE(perturb(key, changed));
    EXPECT_EQ(describeChanges(VoConfig::defaults(), changed).find(key.path()), 0u);
    const std::string path = writeTemp(toYaml(changed));
    VoConfig back = VoConfig::defaults();
    ASSERT_EQ(loadVoConfig(path, back), "");
    EXPECT_EQ(describeChanges(changed, back), "");
    // A file that gives only this key changes only this key.
    const std::string one = writeTemp(key.section + ":\n  " + key.name + ": " + formatVoValue(key.get(changed)) + "\n");
    VoConfig partial = VoConfig::defaults();
    ASSERT_EQ(loadVoConfig(one, partial), "");
    EXPECT_EQ(describeChanges(changed, partial), "");
    std::remove(path.c_str());
    std::remove(one.c_str());
  }
}

TEST(VoSchema, YamlTypesAndRanges) {
  struct Case {
    const char* text;
    bool ok;
  };
  for (const Case& c : {Case{"contrast: {clahe: true}\n", true}, Case{"contrast: {clahe: false}\n", true},
                        Case{"contrast: {clahe: auto}\n", true}, Case{"ransac: {inlier_threshold: 1}\n", true},
                        Case{"ransac: {confidence: 1.0}\n", false}, Case{"ransac: {min_iterations: 2000}\n", false},
                        Case{"gate: {enabled: maybe}\n", false}, Case{"features: {max_features: 1.5}\n", false},
                        Case{"planar: {camera_pitch_deg: 90}\n", false}, Case{"mask: {min_depth: .nan}\n", false},
                        Case{"ransac: {seed: -1}\n", false}, Case{"refine: {enabled: {a: 1}}\n", false}}) {
    SCOPED_TRACE(c.text);
    const std::string path = writeTemp(c.text);
    VoConfig config = VoConfig::defaults();
    EXPECT_EQ(loadVoConfig(path, config).empty(), c.ok) << loadVoConfig(path, config);
    std::remove(path.c_str());
  }
  VoConfig config = VoConfig::defaults();
  const std::string path = writeTemp("contrast: {clahe: false}\n");
  ASSERT_EQ(loadVoConfig(path, config), "");
  EXPECT_EQ(config.contrast.mode, ClaheMode::kOff);
  std::remove(path.c_str());
}
