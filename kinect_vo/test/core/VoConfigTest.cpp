#include <fstream>

#include <gtest/gtest.h>

#include "kinect_vo/vo_config.h"

using namespace kinect_vo;

namespace {
std::string writeTemp(const std::string& text) {
  char tmpl[] = "/tmp/kinect_vo_config_XXXXXX";
  const int fd = ::mkstemp(tmpl);
  ::close(fd);
  std::ofstream(tmpl) << text;
  return tmpl;
}
}  // namespace

TEST(VoConfig, ThesisNumbers) {
  const VoConfig c = VoConfig::thesis();
  EXPECT_EQ(c.features.max_features, 500);
  EXPECT_EQ(c.effectiveMaxDistance(), 35);
  EXPECT_EQ(c.ransac.base_size, 7);
  EXPECT_DOUBLE_EQ(c.ransac.inlier_threshold, 0.10);
  EXPECT_EQ(c.ransac.min_iterations, 60);
  EXPECT_EQ(c.ransac.max_iterations, 1000);
  EXPECT_EQ(c.local_model.frames, 17);
  EXPECT_EQ(c.local_model.stride, 2);
  EXPECT_EQ(c.contrast.mode, ClaheMode::kOn);
  EXPECT_EQ(c.validate(), "");
  VoConfig akaze = c;
  akaze.features.detector = DetectorType::kAkaze;
  EXPECT_EQ(akaze.effectiveMaxDistance(), 70);
  akaze.features.detector = DetectorType::kBrisk;
  EXPECT_EQ(akaze.effectiveMaxDistance(), 80);
}

TEST(VoConfig, YamlOverridesABase) {
  const std::string path = writeTemp(
      "base: thesis\nname: tight\nransac: {inlier_threshold: 0.05, seed: 3}\ncontrast: {clahe: auto}\n"
      "features: {detector: akaze, max_features: 800}\n");
  VoConfig c = VoConfig::defaults();
  ASSERT_EQ(loadVoConfig(path, c), "");
  EXPECT_EQ(c.name, "tight");
  EXPECT_DOUBLE_EQ(c.ransac.inlier_threshold, 0.05);
  EXPECT_EQ(c.ransac.seed, 3u);
  EXPECT_EQ(c.contrast.mode, ClaheMode::kAuto);
  EXPECT_EQ(c.features.detector, DetectorType::kAkaze);
  EXPECT_EQ(c.features.max_features, 800);
  EXPECT_EQ(c.ransac.base_size, 7);  // untouched keys keep the base's value
  std::remove(path.c_str());
}

TEST(VoConfig, TyposAndBadValuesAreErrors) {
  VoConfig c = VoConfig::defaults();
  const VoConfig before = c;
  for (const char* text :
       {"ransac: {inlier_treshold: 0.05}\n", "ransca: {}\n", "base: nosuch\n", "ransac: {base_size: 2}\n",
        "contrast: {clahe: sometimes}\n", "mask: 3\n", "ransac: {max_iterations: many}\n"}) {
    const std::string path = writeTemp(text);
    EXPECT_NE(loadVoConfig(path, c), "") << text;
    EXPECT_EQ(c.ransac.inlier_threshold, before.ransac.inlier_threshold);  // config untouched on error
    std::remove(path.c_str());
  }
  EXPECT_NE(loadVoConfig("/nonexistent/config.yaml", c), "");
}

TEST(VoConfig, YamlRoundTrip) {
  VoConfig c = VoConfig::thesis();
  c.ransac.inlier_threshold = 0.07;
  c.gate.enabled = false;
  const std::string path = writeTemp(toYaml(c));
  VoConfig back = VoConfig::defaults();
  ASSERT_EQ(loadVoConfig(path, back), "");
  EXPECT_DOUBLE_EQ(back.ransac.inlier_threshold, 0.07);
  EXPECT_FALSE(back.gate.enabled);
  EXPECT_EQ(back.name, "thesis");
  std::remove(path.c_str());
}
