#include "tree_streams.h"

#include <cmath>
#include <cstring>

namespace octomap_sink::detail {
namespace {
constexpr unsigned kTreeDepth = 16;

void writeCutNode(const octomap::OcTree& tree, const octomap::OcTreeNode* node, unsigned depth, unsigned cut_depth,
                  std::ostream& out) {
  const float log_odds = node->getLogOdds();
  out.write(reinterpret_cast<const char*>(&log_odds), sizeof(log_odds));
  unsigned char children = 0;
  if (depth < cut_depth) {
    for (unsigned i = 0; i < 8; ++i)
      if (tree.nodeChildExists(node, i)) children |= static_cast<unsigned char>(1u << i);
  }
  out.put(static_cast<char>(children));
  for (unsigned i = 0; i < 8; ++i)
    if (children & (1u << i)) writeCutNode(tree, tree.getNodeChild(node, i), depth + 1, cut_depth, out);
}

/// Walks one binary record at `depth` and its inner children; false when the data runs out or
/// the tree would be deeper than 16.
bool walkBinary(const unsigned char*& p, const unsigned char* end, unsigned depth) {
  if (end - p < 2) return false;
  const unsigned codes = unsigned(p[0]) | (unsigned(p[1]) << 8);
  p += 2;
  for (unsigned i = 0; i < 8; ++i) {
    if (((codes >> (2 * i)) & 3u) != 3u) continue;
    if (depth + 1 >= kTreeDepth || !walkBinary(p, end, depth + 1)) return false;
  }
  return true;
}

bool walkFull(const unsigned char*& p, const unsigned char* end, unsigned depth) {
  if (end - p < 5) return false;
  float log_odds;
  std::memcpy(&log_odds, p, sizeof(log_odds));
  const unsigned char children = p[4];
  p += 5;
  if (!std::isfinite(log_odds) || (children != 0 && depth >= kTreeDepth)) return false;
  for (unsigned i = 0; i < 8; ++i)
    if ((children & (1u << i)) && !walkFull(p, end, depth + 1)) return false;
  return true;
}

template <typename Walk>
std::string checkStream(const char* data, std::size_t size, Walk walk, const char* kind) {
  const auto* p = reinterpret_cast<const unsigned char*>(data);
  const auto* end = p + size;
  if (!walk(p, end, 0))
    return std::string("malformed or truncated ") + kind + " octree stream (" + std::to_string(size) + " bytes)";
  if (p != end) return std::to_string(end - p) + " bytes after the end of the " + kind + " octree stream";
  return {};
}
}  // namespace

void writeFullCut(const octomap::OcTree& tree, unsigned cut_depth, std::ostream& out) {
  if (tree.getRoot() != nullptr) writeCutNode(tree, tree.getRoot(), 0, cut_depth, out);
}

std::string checkBinaryStream(const char* data, std::size_t size) {
  return checkStream(data, size, walkBinary, "binary");
}

std::string checkFullStream(const char* data, std::size_t size) { return checkStream(data, size, walkFull, "full"); }

}  // namespace octomap_sink::detail
