// libFuzzer target: a kinect_vo_msgs/KeyframeGraph with every field from the input, through what the map server
// does with one: convert::toKeyframePoses, then KeyframeStore::setGraph over a few recent frames, and a rebuild
// from the keyframe clouds at the graph's poses. Invariants (abort on violation): an accepted graph has equal array
// lengths, strictly ascending ids and finite rotation poses; a refused one leaves the previous graph as it was; the
// store never keeps more clouds than the graph names; the rebuild inserts only keyframes with a usable pose.
#include <octomap_sink/keyframe_map.h>
#include <octomap_sink/ros/conversions.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

namespace {
void require(bool condition) {
  if (!condition) std::abort();
}

/// Reads little pieces off the front of the input; zeros once it runs out.
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : p_(data), end_(data + size) {}
  template <typename T>
  T take() {
    T value{};
    const std::size_t n = std::min<std::size_t>(sizeof(T), std::size_t(end_ - p_));
    std::memcpy(&value, p_, n);
    p_ += n;
    return value;
  }
  std::size_t left() const { return std::size_t(end_ - p_); }

 private:
  const std::uint8_t* p_;
  const std::uint8_t* end_;
};

geometry_msgs::Pose takePose(Reader& in) {
  geometry_msgs::Pose pose;
  pose.position.x = in.take<double>();
  pose.position.y = in.take<double>();
  pose.position.z = in.take<double>();
  pose.orientation.x = in.take<double>();
  pose.orientation.y = in.take<double>();
  pose.orientation.z = in.take<double>();
  pose.orientation.w = in.take<double>();
  return pose;
}
}  // namespace

// Input: revision (u64), counts of ids, stamps and poses (u8 each, at most 16), the ids (i64), stamps (double),
// poses (7 doubles: x y z qx qy qz qw), the correction (7 doubles).
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace conv = octomap_sink::convert;
  Reader in(data, size);
  kinect_vo_msgs::KeyframeGraph msg;
  msg.revision = in.take<std::uint64_t>();
  const std::size_t n_ids = in.take<std::uint8_t>() % 17, n_stamps = in.take<std::uint8_t>() % 17,
                    n_poses = in.take<std::uint8_t>() % 17;
  for (std::size_t i = 0; i < n_ids; ++i) msg.ids.push_back(in.take<std::int64_t>());
  for (std::size_t i = 0; i < n_stamps; ++i) msg.stamps.push_back(in.take<double>());
  for (std::size_t i = 0; i < n_poses; ++i) msg.poses.push_back(takePose(in));
  msg.correction = takePose(in);

  // A store that already holds a graph and four recent frames (stamps 0, 1, 2, 3 s) of one point each.
  octomap_sink::KeyframeStore store;
  for (int i = 0; i < 4; ++i) store.addFrame(double(i), Eigen::Isometry3d::Identity(), {0.1f * i, 0.0f, 1.5f});
  octomap_sink::KeyframePoses previous;
  previous.revision = 7;
  previous.ids = {0};
  previous.stamps = {0.0};
  previous.poses = {Eigen::Isometry3d::Identity()};
  store.setGraph(previous);

  octomap_sink::KeyframePoses graph = previous;
  const std::string why = conv::toKeyframePoses(msg, graph);
  if (!why.empty()) {
    require(graph.revision == previous.revision && graph.ids == previous.ids);
    return 0;
  }
  require(graph.ids.size() == graph.stamps.size() && graph.ids.size() == graph.poses.size());
  require(octomap_sink::checkKeyframePoses(graph).empty());
  for (std::size_t i = 1; i < graph.ids.size(); ++i) require(graph.ids[i] > graph.ids[i - 1]);
  for (const Eigen::Isometry3d& pose : graph.poses) require(pose.matrix().allFinite());

  const std::size_t named = graph.ids.size();
  const octomap_sink::KeyframeStore::GraphChange change = store.setGraph(graph);
  require(store.keyframes().size() <= named);
  require(change.keyframes_waiting == store.keyframesWaiting());
  require(change.moved == (msg.revision != previous.revision));

  octomap_sink::OccupancyMap map;
  octomap_sink::RebuildStats stats;
  require(octomap_sink::rebuildFromSnapshot(store.snapshot(), map, nullptr, &stats));
  require(stats.keyframes_inserted + stats.keyframes_bad_pose + stats.keyframes_without_pose ==
          store.keyframes().size());
  require(!map.toBinaryBytes().empty() || map.leafCounts().occupied == 0);
  return 0;
}
