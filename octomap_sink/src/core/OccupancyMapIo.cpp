// Serialisation of OccupancyMap: Octomap message payloads and .bt/.ot files.
#include <octomap_sink/OccupancyMap.h>

#include "octomap_sink/SafeFiles.h"
#include "TreeStreams.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace octomap_sink
{
namespace
{
std::vector<std::int8_t> toBytes(const std::string& s)
{
  return std::vector<std::int8_t>(s.begin(), s.end());
}

bool endsWith(const std::string& s, const std::string& suffix)
{
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string checkResolution(double resolution)
{
  if (std::isfinite(resolution) && resolution > 0.0)
    return {};
  std::ostringstream why;
  why << "resolution must be > 0 m, got " << resolution;
  return why.str();
}
}  // namespace

bool OccupancyMap::writeBinary(std::ostream& out) const
{
  tree_->writeBinaryData(out);
  return bool(out);
}

std::vector<std::int8_t> OccupancyMap::toBinaryBytes() const
{
  std::ostringstream out;
  writeBinary(out);
  return toBytes(out.str());
}

bool OccupancyMap::writeFull(std::ostream& out) const
{
  // An empty tree writes nothing, which the readers below take as an empty map.
  if (tree_->getRoot() != nullptr)
    tree_->writeData(out);
  return bool(out);
}

std::vector<std::int8_t> OccupancyMap::toFullBytes() const
{
  std::ostringstream out;
  writeFull(out);
  return toBytes(out.str());
}

std::string OccupancyMap::fromBinaryBytes(const std::vector<std::int8_t>& bytes, double resolution)
{
  std::string why = checkResolution(resolution);
  if (why.empty() && !bytes.empty())
    why = detail::checkBinaryStream(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  if (!why.empty())
    return why;
  auto tree = makeTree(resolution);
  if (!bytes.empty())
  {
    std::istringstream in(std::string(bytes.begin(), bytes.end()));
    tree->readBinaryData(in);
    if (!in)
      return "OctoMap could not read the binary octree stream";
  }
  adopt(std::move(tree));
  return {};
}

std::string OccupancyMap::fromFullBytes(const std::vector<std::int8_t>& bytes, double resolution)
{
  std::string why = checkResolution(resolution);
  if (why.empty() && !bytes.empty())
    why = detail::checkFullStream(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  if (!why.empty())
    return why;
  auto tree = makeTree(resolution);
  if (!bytes.empty())
  {
    std::istringstream in(std::string(bytes.begin(), bytes.end()));
    tree->readData(in);
    if (!in)
      return "OctoMap could not read the full octree stream";
  }
  adopt(std::move(tree));
  return {};
}

std::string OccupancyMap::saveBt(const std::string& path) const
{
  // writeBinaryConst, not writeBinary: the latter prunes and thresholds the live tree.
  std::ostringstream out;
  if (!tree_->writeBinaryConst(out))
    return "OctoMap could not serialise the map";
  return writeFileAtomically(path, out.str());
}

std::string OccupancyMap::saveOt(const std::string& path) const
{
  std::ostringstream out;
  if (!tree_->write(out))
    return "OctoMap could not serialise the map";
  return writeFileAtomically(path, out.str());
}

std::string OccupancyMap::load(const std::string& path)
{
  const bool binary = endsWith(path, ".bt");
  if (!binary && !endsWith(path, ".ot"))
    return "unknown map file type (expected .bt or .ot): " + path;
  std::ifstream file(path, std::ios::binary);
  if (!file)
  {
    const int error = errno;
    return "cannot open " + path + ": " + std::strerror(error);
  }
  std::ostringstream whole;
  whole << file.rdbuf();
  const std::string content = whole.str();

  // Both formats are a text header ending in a "data" line, then the tree stream. The stream is
  // checked first because OctoMap's readers run past the end of a truncated file.
  const std::string marker = "\ndata\n";
  const std::size_t header_end = content.find(marker);
  if (header_end == std::string::npos)
    return "not an OctoMap " + std::string(binary ? ".bt" : ".ot") + " file (no data section): " + path;
  const char* data = content.data() + header_end + marker.size();
  const std::size_t size = content.size() - header_end - marker.size();
  const std::string why = binary ? detail::checkBinaryStream(data, size) : detail::checkFullStream(data, size);
  if (!why.empty())
    return why + " in " + path;

  std::istringstream in(content);
  if (binary)
  {
    auto tree = makeTree(params_.resolution);  // the file's resolution replaces this one
    if (!tree->readBinary(in))
      return "not a readable OctoMap binary file: " + path;
    adopt(std::move(tree));
    return {};
  }
  std::unique_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(in));
  if (!any)
    return "not a readable OctoMap .ot file: " + path;
  auto* tree = dynamic_cast<octomap::OcTree*>(any.get());
  if (tree == nullptr)
    return "the tree in " + path + " is a " + any->getTreeType() + ", expected " + kTreeId;
  any.release();
  adopt(std::unique_ptr<octomap::OcTree>(tree));
  return {};
}

}  // namespace octomap_sink
