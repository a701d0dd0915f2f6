// The speed paths of issue 18 against plain references: guided matching's flat cell index, the landmark map's
// byte-wise rows and radix-sorted local model.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>
#include <utility>

#include "kinect_vo/landmark_map.h"
#include "kinect_vo/matching.h"

using namespace kinect_vo;

namespace {

// Guided matching as documented: each query looks at the 3x3 cells (one radius wide) around its own, columns
// -1..1 outer, rows inner, ascending train index within a cell; the first of equal distances wins; one query
// per landmark (the closer, the earlier on a tie).
std::vector<DescriptorMatch> referenceGuided(const cv::Mat& query, const std::vector<Eigen::Vector2f>& query_pixels,
                                             const cv::Mat& train, const std::vector<Eigen::Vector2f>& projected,
                                             double radius, int max_distance) {
  const double cell = std::max(1.0, radius);
  std::map<std::pair<long, long>, std::vector<int>> cells;
  auto cellOf = [&](const Eigen::Vector2f& p) {
    return std::make_pair(static_cast<long>(std::floor(p.x() / cell)), static_cast<long>(std::floor(p.y() / cell)));
  };
  for (int t = 0; t < train.rows; ++t) cells[cellOf(projected[t])].push_back(t);
  std::vector<DescriptorMatch> best;
  for (int q = 0; q < query.rows; ++q) {
    const auto c = cellOf(query_pixels[q]);
    int best_distance = max_distance + 1, best_train = -1;
    for (long dx = -1; dx <= 1; ++dx)
      for (long dy = -1; dy <= 1; ++dy) {
        const auto it = cells.find({c.first + dx, c.second + dy});
        if (it == cells.end()) continue;
        for (int t : it->second) {
          if ((projected[t] - query_pixels[q]).squaredNorm() > static_cast<float>(radius * radius)) continue;
          const int d = static_cast<int>(cv::norm(query.row(q), train.row(t), cv::NORM_HAMMING));
          if (d < best_distance) {
            best_distance = d;
            best_train = t;
          }
        }
      }
    if (best_train >= 0) best.push_back({q, best_train, best_distance});
  }
  std::vector<DescriptorMatch> out;
  for (std::size_t i = 0; i < best.size(); ++i) {
    bool keep = true;
    for (std::size_t j = 0; j < best.size(); ++j) {
      if (j == i || best[j].train != best[i].train) continue;
      if (best[j].distance < best[i].distance || (best[j].distance == best[i].distance && j < i)) keep = false;
    }
    if (keep) out.push_back(best[i]);
  }
  return out;
}

// A dense, duplicated model like the real one (several landmarks per physical point, near-equal descriptors),
// so ties and shared landmarks happen.
struct GuidedCase {
  cv::Mat query, train;
  std::vector<Eigen::Vector2f> query_pixels, projected;
};

GuidedCase denseCase(int descriptor_bytes, int seed) {
  GuidedCase c;
  cv::RNG rng(seed);
  const int points = 300;
  c.train.create(points * 3, descriptor_bytes, CV_8U);
  for (int p = 0; p < points; ++p) {
    const Eigen::Vector2f pixel(rng.uniform(-20.0f, 660.0f), rng.uniform(-20.0f, 500.0f));
    cv::Mat base(1, descriptor_bytes, CV_8U);
    rng.fill(base, cv::RNG::UNIFORM, 0, 256);
    for (int copy = 0; copy < 3; ++copy) {
      cv::Mat row = c.train.row(p * 3 + copy);
      base.copyTo(row);
      row.at<uchar>(0, copy) ^= static_cast<uchar>(copy);  // 0..2 bits apart
      c.projected.push_back(pixel + Eigen::Vector2f(rng.uniform(-3.0f, 3.0f), rng.uniform(-3.0f, 3.0f)));
    }
  }
  const int queries = 250;
  c.query.create(queries, descriptor_bytes, CV_8U);
  for (int q = 0; q < queries; ++q) {
    const int p = rng.uniform(0, points);
    cv::Mat row = c.query.row(q);
    c.train.row(p * 3).copyTo(row);
    for (int flip = 0; flip < rng.uniform(0, 12); ++flip) row.at<uchar>(0, rng.uniform(0, descriptor_bytes)) ^= 1;
    c.query_pixels.push_back(c.projected[p * 3] +
                             Eigen::Vector2f(rng.uniform(-25.0f, 25.0f), rng.uniform(-25.0f, 25.0f)));
  }
  return c;
}

void expectSame(const std::vector<DescriptorMatch>& a, const std::vector<DescriptorMatch>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].query, b[i].query) << i;
    EXPECT_EQ(a[i].train, b[i].train) << i;
    EXPECT_EQ(a[i].distance, b[i].distance) << i;
  }
}

}  // namespace

TEST(FastPaths, GuidedMatchingEqualsTheDocumentedSearch) {
  for (int bytes : {32, 61}) {  // popcount path (ORB) and the generic one (AKAZE's width)
    const GuidedCase c = denseCase(bytes, bytes);
    std::vector<DescriptorMatch> ours;
    matchDescriptorsGuided(c.query, c.query_pixels, c.train, c.projected, 30.0, 35, ours);
    const std::vector<DescriptorMatch> reference =
        referenceGuided(c.query, c.query_pixels, c.train, c.projected, 30.0, 35);
    EXPECT_GT(reference.size(), 100u);
    expectSame(ours, reference);
  }
}

// A query far away makes the queries span more cells than the flat index takes: the hashed index answers,
// with the same matches.
TEST(FastPaths, GuidedMatchingOverAHugeSpreadUsesTheHashedCellsAlike) {
  GuidedCase c = denseCase(32, 3);
  std::vector<DescriptorMatch> flat;
  matchDescriptorsGuided(c.query, c.query_pixels, c.train, c.projected, 30.0, 35, flat);
  cv::Mat far_query;
  cv::vconcat(c.query, c.query.row(0), far_query);
  c.query_pixels.push_back(Eigen::Vector2f(3.0e7f, -3.0e7f));
  std::vector<DescriptorMatch> hashed;
  matchDescriptorsGuided(far_query, c.query_pixels, c.train, c.projected, 30.0, 35, hashed);
  expectSame(hashed, flat);  // the far query finds nothing
}

// Hundreds of landmarks per pose take the radix sort; the model must list each landmark once, ascending, with
// its own position and descriptor row, after slots were culled and reused.
TEST(FastPaths, LocalModelOfThousandsIsSortedWithItsOwnRows) {
  LandmarkMap map;
  cv::RNG rng(11);
  LocalModelParams params;
  params.frames = 5;
  params.stride = 1;
  for (int frame = 0; frame < 30; ++frame) {
    const int n = 400;
    std::vector<Eigen::Vector3f> points;
    std::vector<int> matched(n, -1);
    cv::Mat descriptors(n, 32, CV_8U);
    rng.fill(descriptors, cv::RNG::UNIFORM, 0, 256);
    for (int i = 0; i < n; ++i) {
      points.emplace_back(rng.uniform(-1.0f, 1.0f), rng.uniform(-1.0f, 1.0f), rng.uniform(0.5f, 4.0f));
      if (frame > 0 && i % 3 == 0) matched[i] = rng.uniform(0, static_cast<int>(map.landmarks().size()));
    }
    map.addPose(frame, Eigen::Isometry3d::Identity(), points, descriptors, matched);
    map.cullStale(params.frames);
  }
  ASSERT_EQ(map.descriptors().rows, static_cast<int>(map.landmarks().size()));
  LocalModel model;
  map.extractLocalModel(params, model);
  ASSERT_GT(model.size(), 1000u);
  std::set<int> expected;
  for (std::size_t p = map.poseCount() - 5; p < map.poseCount(); ++p)
    expected.insert(map.poses()[p].landmark_ids.begin(), map.poses()[p].landmark_ids.end());
  EXPECT_EQ(std::vector<int>(expected.begin(), expected.end()), model.landmark_ids);
  for (std::size_t k = 0; k < model.size(); ++k) {
    const int id = model.landmark_ids[k];
    EXPECT_EQ(model.points[k], map.landmarks()[id].position);
    EXPECT_EQ(cv::norm(model.descriptors.row(static_cast<int>(k)), map.descriptors().row(id), cv::NORM_INF), 0.0);
  }
}
