#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "kinect_vo/driver/frame_pairing.h"

using namespace kinect_vo::driver;

namespace {

constexpr double kPeriod = 1.0 / 30.0;  // [s]

// Feeds `frames` of each stream at 30 Hz, colour at k/30 + colour_phase, depth at k/30 + depth_phase [s],
// in arrival order; returns the pairs as (depth id, colour id).
std::vector<std::pair<int, int>> run(FramePairer<int>& pairer, int frames, double colour_phase, double depth_phase) {
  struct Arrival {
    StreamKind kind;
    int id;
    double t;
  };
  std::vector<Arrival> arrivals;
  for (int k = 0; k < frames; ++k) {
    arrivals.push_back({StreamKind::kColour, k, k * kPeriod + colour_phase});
    arrivals.push_back({StreamKind::kDepth, k, k * kPeriod + depth_phase});
  }
  std::stable_sort(arrivals.begin(), arrivals.end(), [](const Arrival& a, const Arrival& b) { return a.t < b.t; });
  std::vector<std::pair<int, int>> pairs;
  for (const Arrival& a : arrivals) {
    auto pair = pairer.add(a.kind, a.id, a.t);
    if (pair) pairs.emplace_back(pair->depth, pair->colour);
  }
  return pairs;
}

}  // namespace

TEST(FramePairer, PairsEqualRateStreamsWithPhaseOffsetAndDropsNothing) {
  for (double depth_phase : {0.0, 0.004, 0.010, 0.016, -0.012}) {
    FramePairer<int> pairer;
    const auto pairs = run(pairer, 90, 0.0, depth_phase);
    ASSERT_EQ(pairs.size(), 90u) << "depth phase " << depth_phase;
    for (const auto& p : pairs) EXPECT_EQ(p.first, p.second);
    EXPECT_EQ(pairer.dropped(), 0u);
    EXPECT_EQ(pairer.paired(), 90u);
  }
}

TEST(FramePairer, PairCarriesBothArrivalTimes) {
  FramePairer<int> pairer;
  EXPECT_FALSE(pairer.add(StreamKind::kDepth, 7, 10.000));
  EXPECT_TRUE(pairer.waiting(StreamKind::kDepth));
  auto pair = pairer.add(StreamKind::kColour, 8, 10.005);
  ASSERT_TRUE(pair);
  EXPECT_EQ(pair->depth, 7);
  EXPECT_EQ(pair->colour, 8);
  EXPECT_DOUBLE_EQ(pair->depth_time, 10.000);
  EXPECT_DOUBLE_EQ(pair->colour_time, 10.005);
  EXPECT_FALSE(pairer.waiting(StreamKind::kDepth));
  EXPECT_FALSE(pairer.waiting(StreamKind::kColour));
}

TEST(FramePairer, FramesTooFarApartDoNotPair) {
  FramePairer<int> pairer(1.0 / 60.0);
  EXPECT_FALSE(pairer.add(StreamKind::kDepth, 1, 0.000));
  EXPECT_FALSE(pairer.add(StreamKind::kColour, 1, 0.020));  // 20 ms > 16.7 ms: the depth frame is dropped
  EXPECT_EQ(pairer.dropped(), 1u);
  auto pair = pairer.add(StreamKind::kDepth, 2, 0.030);
  ASSERT_TRUE(pair);
  EXPECT_EQ(pair->colour, 1);
  EXPECT_EQ(pair->depth, 2);
}

TEST(FramePairer, MissingStreamCountsEveryFrameAsDropped) {
  FramePairer<int> pairer;
  for (int k = 0; k < 10; ++k) EXPECT_FALSE(pairer.add(StreamKind::kColour, k, k * kPeriod));
  EXPECT_EQ(pairer.paired(), 0u);
  EXPECT_EQ(pairer.dropped(), 9u);  // the tenth still waits
  EXPECT_TRUE(pairer.waiting(StreamKind::kColour));
}

TEST(FramePairer, LostFrameCostsOnlyItsPartner) {
  // Colour frame 5 never arrives (a corrupt frame the driver threw away): depth 5 is dropped, the rest pair.
  FramePairer<int> pairer;
  int pairs = 0;
  for (int k = 0; k < 30; ++k) {
    if (k != 5 && pairer.add(StreamKind::kColour, k, k * kPeriod)) ++pairs;
    if (pairer.add(StreamKind::kDepth, k, k * kPeriod + 0.008)) ++pairs;
  }
  EXPECT_EQ(pairs, 29);
  EXPECT_EQ(pairer.dropped(), 1u);
}

TEST(FramePairer, JitteredArrivalsStillPairOneToOne) {
  FramePairer<int> pairer;
  // Deterministic jitter of up to +-4 ms on a 7 ms phase offset.
  int pairs = 0, mismatched = 0;
  for (int k = 0; k < 300; ++k) {
    const double jc = 0.004 * std::sin(k * 1.7), jd = 0.004 * std::cos(k * 2.3);
    const double tc = k * kPeriod + jc, td = k * kPeriod + 0.007 + jd;
    std::optional<FramePairer<int>::Pair> p1, p2;
    if (tc <= td) {
      p1 = pairer.add(StreamKind::kColour, k, tc);
      p2 = pairer.add(StreamKind::kDepth, k, td);
    } else {
      p1 = pairer.add(StreamKind::kDepth, k, td);
      p2 = pairer.add(StreamKind::kColour, k, tc);
    }
    for (auto* p : {&p1, &p2}) {
      if (!*p) continue;
      ++pairs;
      if ((*p)->depth != (*p)->colour) ++mismatched;
      EXPECT_LE(std::fabs((*p)->depth_time - (*p)->colour_time), 1.0 / 60.0);
    }
  }
  EXPECT_EQ(pairs, 300);
  EXPECT_EQ(mismatched, 0);
  EXPECT_EQ(pairer.dropped(), 0u);
}

TEST(FramePairer, LateFrameFindsItsOwnPartnerNotTheNextOne) {
  // Depth runs 7 ms after colour; once the phase is learned, a depth frame 13 ms late (20 ms after its colour,
  // 13 ms before the next colour) still pairs with its own colour frame.
  FramePairer<int> pairer;
  run(pairer, 30, 0.0, 0.007);
  EXPECT_NEAR(pairer.offset(), 0.007, 1e-3);
  const double t = 30 * kPeriod;
  EXPECT_FALSE(pairer.add(StreamKind::kColour, 30, t));
  auto late = pairer.add(StreamKind::kDepth, 30, t + 0.020);
  ASSERT_TRUE(late);
  EXPECT_EQ(late->colour, 30);
  EXPECT_EQ(late->depth, 30);
  // And a depth frame that is lost does not make the next colour frame pair with an older depth frame.
  EXPECT_FALSE(pairer.add(StreamKind::kColour, 31, t + kPeriod));
  EXPECT_FALSE(pairer.add(StreamKind::kDepth, 30, t + kPeriod - 0.012));  // a stale straggler
  EXPECT_FALSE(pairer.add(StreamKind::kColour, 32, t + 2 * kPeriod));
  auto next = pairer.add(StreamKind::kDepth, 32, t + 2 * kPeriod + 0.007);
  ASSERT_TRUE(next);
  EXPECT_EQ(next->colour, 32);
  EXPECT_EQ(next->depth, 32);
}

TEST(FramePairer, LearnsAnyPhaseAndToleratesJitterAroundIt) {
  // A 14 ms phase with up to +-6 ms of jitter on each arrival: 20 ms apart at worst, beyond 1/60 s from zero but
  // within it from the learned phase. Until the phase is learned (the first few pairs) a frame may pair with a
  // neighbour; after that, never.
  FramePairer<int> pairer;
  int pairs = 0, mismatched = 0;
  for (int k = 0; k < 300; ++k) {
    const double jc = 0.006 * std::sin(k * 1.3), jd = 0.006 * std::cos(k * 0.7);
    const double tc = k * kPeriod + jc, td = k * kPeriod + 0.014 + jd;
    std::vector<std::optional<FramePairer<int>::Pair>> out;
    if (tc <= td) {
      out.push_back(pairer.add(StreamKind::kColour, k, tc));
      out.push_back(pairer.add(StreamKind::kDepth, k, td));
    } else {
      out.push_back(pairer.add(StreamKind::kDepth, k, td));
      out.push_back(pairer.add(StreamKind::kColour, k, tc));
    }
    for (const auto& p : out) {
      if (!p) continue;
      ++pairs;
      if (k >= 10 && p->depth != p->colour) ++mismatched;
    }
  }
  EXPECT_GE(pairs, 290);
  EXPECT_EQ(mismatched, 0);
  EXPECT_NEAR(pairer.offset(), 0.014, 0.003);
}

TEST(FramePairer, ResetForgetsWaitingFramesWithoutCountingThem) {
  FramePairer<int> pairer;
  pairer.add(StreamKind::kDepth, 1, 0.0);
  pairer.reset();
  EXPECT_FALSE(pairer.waiting(StreamKind::kDepth));
  EXPECT_EQ(pairer.offset(), 0.0);
  EXPECT_FALSE(pairer.add(StreamKind::kColour, 2, 0.001));  // nothing left to pair with
  EXPECT_EQ(pairer.dropped(), 0u);
}

TEST(CheckFrameGeometry, AcceptsTheExpectedFrame) {
  FrameGeometry g{640, 480, 640 * 3, 640 * 480 * 3, 200};
  EXPECT_EQ(checkFrameGeometry(g, 640, 480, 3, 200), "");
}

TEST(CheckFrameGeometry, NamesWhatIsWrong) {
  FrameGeometry small{320, 240, 320 * 2, 320 * 240 * 2, 100};
  EXPECT_NE(checkFrameGeometry(small, 640, 480, 2, 100).find("size 320x240"), std::string::npos);
  FrameGeometry format{640, 480, 640 * 2, 640 * 480 * 2, 101};
  EXPECT_NE(checkFrameGeometry(format, 640, 480, 2, 100).find("pixel format"), std::string::npos);
  FrameGeometry stride{640, 480, 640 * 2 + 16, 640 * 480 * 2, 100};
  EXPECT_NE(checkFrameGeometry(stride, 640, 480, 2, 100).find("stride"), std::string::npos);
  FrameGeometry truncated{640, 480, 640 * 2, 1000, 100};
  EXPECT_NE(checkFrameGeometry(truncated, 640, 480, 2, 100).find("truncated"), std::string::npos);
}

TEST(IntrinsicsFromFov, MatchesTheKinectColourCamera) {
  // The Kinect v1 colour camera: fx ~ 525 px at 640 px, so hfov = 2 atan(320 / 525).
  const double hfov = 2.0 * std::atan(320.0 / 525.0), vfov = 2.0 * std::atan(240.0 / 525.0);
  const Intrinsics k = intrinsicsFromFov(640, 480, hfov, vfov);
  EXPECT_NEAR(k.fx, 525.0, 1e-9);
  EXPECT_NEAR(k.fy, 525.0, 1e-9);
  EXPECT_DOUBLE_EQ(k.cx, 319.5);
  EXPECT_DOUBLE_EQ(k.cy, 239.5);
}

TEST(IntrinsicsFromFov, RejectsImpossibleFieldsOfView) {
  for (double fov : {0.0, -1.0, M_PI, std::nan("")}) {
    const Intrinsics k = intrinsicsFromFov(640, 480, fov, 0.8);
    EXPECT_EQ(k.fx, 0.0) << fov;
    EXPECT_EQ(k.fy, 0.0) << fov;
  }
}

TEST(CostStats, MeanMaxLast) {
  CostStats stats;
  stats.add(1.0);
  stats.add(3.0);
  stats.add(2.0);
  const auto s = stats.snapshot();
  EXPECT_EQ(s.count, 3u);
  EXPECT_DOUBLE_EQ(s.mean_ms, 2.0);
  EXPECT_DOUBLE_EQ(s.max_ms, 3.0);
  EXPECT_DOUBLE_EQ(s.last_ms, 2.0);
  stats.reset();
  EXPECT_EQ(stats.snapshot().count, 0u);
}

TEST(FrameIndexGaps, CountsSkippedIndicesNotRestarts) {
  FrameIndexGaps gaps;
  EXPECT_EQ(gaps.add(10), 0u);
  EXPECT_EQ(gaps.add(11), 0u);
  EXPECT_EQ(gaps.add(14), 2u);
  EXPECT_EQ(gaps.add(1), 0u);  // the device restarted its counter
  EXPECT_EQ(gaps.add(2), 0u);
  gaps.reset();
  EXPECT_EQ(gaps.add(50), 0u);
  EXPECT_EQ(gaps.total(), 2u);
}

// The stand-in Kinect on a loaded host (the sim_rotation failure): each stream's frame k is due at device time
// k/30 (depth 7 ms after colour), but a stream's thread that decodes a frame on demand, or is not scheduled,
// hands it over up to `max_delay` late, each stream on its own. Returns (depth id, colour id) of the pairs made
// on host arrival times (by_device_time false, as the driver paired before) or on the device timestamps.
std::vector<std::pair<int, int>> pairUnderLoad(bool by_device_time, double max_delay, int frames) {
  struct Arrival {
    StreamKind kind;
    int id;
    double device, host;
  };
  std::vector<Arrival> arrivals;
  std::uint32_t state = 12345;  // a fixed linear congruential sequence: the same "load" every run
  auto delay = [&] {
    state = state * 1664525u + 1013904223u;
    // Most frames come nearly on time; about one in three is held up by up to max_delay.
    const double share = static_cast<double>(state >> 8) / (1u << 24);
    return share < 0.66 ? 0.001 : 0.001 + max_delay * (share - 0.66) / 0.34;
  };
  const double host_epoch = 1.7e9;  // host clock [s]; the device clock starts at 0
  for (int k = 0; k < frames; ++k) {
    const double colour = k * kPeriod, depth = k * kPeriod + 0.007;
    arrivals.push_back({StreamKind::kColour, k, colour, host_epoch + colour + 0.004 + delay()});
    arrivals.push_back({StreamKind::kDepth, k, depth, host_epoch + depth + 0.004 + delay()});
  }
  std::stable_sort(arrivals.begin(), arrivals.end(),
                   [](const Arrival& a, const Arrival& b) { return a.host < b.host; });
  FramePairer<int> pairer;
  std::vector<std::pair<int, int>> pairs;
  for (const Arrival& a : arrivals)
    if (auto p = pairer.add(a.kind, a.id, by_device_time ? a.device : a.host)) pairs.emplace_back(p->depth, p->colour);
  return pairs;
}

int mispaired(const std::vector<std::pair<int, int>>& pairs) {
  return static_cast<int>(std::count_if(pairs.begin(), pairs.end(), [](const auto& p) { return p.first != p.second; }));
}

TEST(FramePairer, HostArrivalUnderLoadPairsLateFramesWithNeighbours) {
  // What the driver did before: frames up to 60 ms late (two frame periods) put colour k with depth k+-1.
  EXPECT_EQ(mispaired(pairUnderLoad(false, 0.0, 300)), 0);
  const auto pairs = pairUnderLoad(false, 0.060, 300);
  EXPECT_GT(mispaired(pairs), 10) << pairs.size() << " pairs";
}

TEST(FramePairer, DeviceTimestampsKeepEveryPairTogetherUnderLoad) {
  for (double max_delay : {0.0, 0.030, 0.060, 0.150}) {
    const auto pairs = pairUnderLoad(true, max_delay, 300);
    EXPECT_EQ(mispaired(pairs), 0) << "max delay " << max_delay;
    // A late frame can still miss its partner (the pairer keeps one waiting frame per stream), but most pair.
    EXPECT_GT(pairs.size(), max_delay > 0.1 ? 100u : 190u) << "max delay " << max_delay;
  }
}

TEST(DeviceSettings, OutOfRangeValuesFallBackToTheirDefaultsWithAMessageEach) {
  kinect_vo::driver::DeviceSettings good;
  good.pair_tolerance = 0.01;
  good.retry_period = 0.5;
  good.frame_timeout = 0.5;
  EXPECT_TRUE(good.sanitise().empty());
  EXPECT_DOUBLE_EQ(good.pair_tolerance, 0.01);
  EXPECT_DOUBLE_EQ(good.retry_period, 0.5);
  EXPECT_DOUBLE_EQ(good.frame_timeout, 0.5);

  kinect_vo::driver::DeviceSettings bad;
  bad.pair_tolerance = 1.0 / 30.0;  // a whole frame period could take the neighbour
  bad.retry_period = 0.01;
  bad.frame_timeout = 0.05;  // under three frame periods
  const std::vector<std::string> fixed = bad.sanitise();
  ASSERT_EQ(fixed.size(), 3u);
  EXPECT_NE(fixed[0].find("pair_tolerance"), std::string::npos);
  EXPECT_NE(fixed[1].find("retry_period"), std::string::npos);
  EXPECT_NE(fixed[2].find("frame_timeout"), std::string::npos);
  EXPECT_DOUBLE_EQ(bad.pair_tolerance, 1.0 / 60.0);
  EXPECT_DOUBLE_EQ(bad.retry_period, 1.0);
  EXPECT_DOUBLE_EQ(bad.frame_timeout, 2.0);

  kinect_vo::driver::DeviceSettings nan;
  nan.pair_tolerance = nan.retry_period = nan.frame_timeout = std::nan("");
  EXPECT_EQ(nan.sanitise().size(), 3u);
  EXPECT_DOUBLE_EQ(nan.frame_timeout, 2.0);
}

TEST(DeviceMessages, OpenNiErrorsBecomeOneLine) {
  EXPECT_EQ(kinect_vo::driver::oneLine("DeviceOpen using default: no devices found\n\tdriver A:\n\t\tfailed \n"),
            "DeviceOpen using default: no devices found driver A: failed");
  EXPECT_EQ(kinect_vo::driver::oneLine(""), "no details");
  EXPECT_EQ(kinect_vo::driver::oneLine(" \n\t"), "no details");
}

TEST(DeviceStatus, SummaryLevelFollowsTheState) {
  using kinect_vo::driver::summarise;
  kinect_vo::driver::DeviceStatus s;
  s.state = "streaming";
  s.registered = true;
  EXPECT_EQ(summarise(s, true), std::make_pair(0, std::string("streaming")));
  s.registered = false;
  EXPECT_EQ(summarise(s, true).first, 1);  // registration asked for, not given
  EXPECT_NE(summarise(s, true).second.find("NOT registered"), std::string::npos);
  EXPECT_EQ(summarise(s, false).first, 0);
  s.state = "connected, idle (no subscriber)";
  EXPECT_EQ(summarise(s, true), std::make_pair(0, s.state));
  s.state = "no device";
  s.problem = "unplugged";
  EXPECT_EQ(summarise(s, true), std::make_pair(2, std::string("no device: unplugged")));
  s.problem.clear();
  EXPECT_EQ(summarise(s, true), std::make_pair(2, std::string("no device")));
}
