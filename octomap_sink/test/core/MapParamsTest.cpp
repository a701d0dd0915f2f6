#include <octomap_sink/map_params.h>
#include <octomap_sink/occupancy_map.h>

#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>

using octomap_sink::MapParams;

TEST(MapParams, DefaultsAreTheDocumentedOnes) {
  const MapParams p;
  EXPECT_DOUBLE_EQ(p.resolution, 0.10);
  EXPECT_DOUBLE_EQ(p.max_range, 5.0);
  EXPECT_DOUBLE_EQ(p.min_range, 0.3);
  EXPECT_DOUBLE_EQ(p.prob_hit, 0.7);
  EXPECT_DOUBLE_EQ(p.prob_miss, 0.4);
  EXPECT_DOUBLE_EQ(p.clamping_thres_min, 0.12);
  EXPECT_DOUBLE_EQ(p.clamping_thres_max, 0.97);
  EXPECT_TRUE(p.discretize);
  EXPECT_TRUE(p.downsample);
  EXPECT_EQ(p.validate(), "");
}

TEST(MapParams, ValidateNamesTheBadField) {
  auto why = [](auto change) {
    MapParams p;
    change(p);
    return p.validate();
  };
  EXPECT_NE(why([](MapParams& p) { p.resolution = 0.0; }).find("resolution"), std::string::npos);
  EXPECT_NE(why([](MapParams& p) { p.resolution = std::numeric_limits<double>::quiet_NaN(); }).find("resolution"),
            std::string::npos);
  EXPECT_NE(why([](MapParams& p) { p.min_range = -1.0; }).find("min_range"), std::string::npos);
  EXPECT_NE(why([](MapParams& p) { p.min_range = 6.0; }).find("max_range"), std::string::npos);
  EXPECT_NE(why([](MapParams& p) { p.prob_hit = 0.4; }).find("prob_hit"), std::string::npos);
  EXPECT_NE(why([](MapParams& p) { p.prob_miss = 0.6; }).find("prob_miss"), std::string::npos);
  EXPECT_NE(why([](MapParams& p) { p.clamping_thres_min = 0.6; }).find("clamping_thres_min"), std::string::npos);
  EXPECT_NE(why([](MapParams& p) { p.clamping_thres_max = 1.0; }).find("clamping_thres_max"), std::string::npos);
  // No range limit is allowed and then min_range is not compared with it.
  EXPECT_EQ(why([](MapParams& p) {
              p.max_range = -1.0;
              p.min_range = 6.0;
            }),
            "");
}

TEST(MapParams, MapRefusesInvalidParams) {
  MapParams p;
  p.resolution = -0.1;
  EXPECT_THROW(octomap_sink::OccupancyMap map(p), std::invalid_argument);
}
