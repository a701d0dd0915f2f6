// Serialisation of OccupancyMap: Octomap message payloads and .bt/.ot files.
#include <octomap_sink/occupancy_map.h>

#include "octomap_sink/safe_files.h"
#include "tree_streams.h"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

namespace octomap_sink {
namespace {
std::vector<std::int8_t> toBytes(const std::string& s) { return std::vector<std::int8_t>(s.begin(), s.end()); }

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// What a map may be made of: MapParams' lower bound, and an upper one no sensor map comes near
// (beyond it a voxel key computation could overflow a float nothing else checks).
constexpr double kMinResolution = 0.001;   // [m]
constexpr double kMaxResolution = 1000.0;  // [m]

std::string checkResolution(double resolution) {
  if (std::isfinite(resolution) && resolution >= kMinResolution && resolution <= kMaxResolution) return {};
  std::ostringstream why;
  why << "resolution must be in [" << kMinResolution << ", " << kMaxResolution << "] m, got " << resolution;
  return why.str();
}

/// The text header of a .bt / .ot file as OctoMap writes it: the format line, comment lines, then
/// "id <type>", "size <nodes>", "res <m>" and a "data" line, after which the tree stream starts.
struct FileHeader {
  std::string id;
  std::uint64_t size = 0;
  double resolution = 0.0;
  std::size_t data_begin = 0;  // offset of the tree stream in the file
};

/// Parses the header itself rather than trusting OctoMap's reader, so that the stream checked below
/// is exactly the one OctoMap reads (its reader is token based: "res 0.1 data" on one line would
/// start the data elsewhere than a search for a "data" line finds).
std::string parseFileHeader(const std::string& content, bool binary, FileHeader& header) {
  const std::string format = binary ? "# Octomap OcTree binary file" : "# Octomap OcTree file";
  std::size_t pos = content.find('\n');
  if (pos == std::string::npos || content.compare(0, format.size(), format) != 0)
    return "the first line is not '" + format + "'";
  ++pos;
  bool have_id = false, have_size = false, have_resolution = false;
  for (int lines = 0; pos < content.size(); ++lines) {
    if (lines > 1000) return "no data line in the first 1000 header lines";
    const std::size_t end = content.find('\n', pos);
    if (end == std::string::npos) return "no data section";
    std::string line = content.substr(pos, end - pos);
    pos = end + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string key, value, extra;
    words >> key;
    if (key == "data") {
      if (words >> extra) return "text after 'data'";
      if (!have_id || !have_size || !have_resolution) return "the header lacks id, size or res";
      header.data_begin = pos;
      return {};
    }
    if (!(words >> value) || (words >> extra)) return "header line '" + line.substr(0, 40) + "' is not '<key> <value>'";
    if (key == "id") {
      header.id = value;
      have_id = true;
    } else if (key == "size") {
      if (value.empty() || value.size() > 19 || value.find_first_not_of("0123456789") != std::string::npos)
        return "size '" + value.substr(0, 20) + "' is not a node count";
      header.size = std::stoull(value);
      have_size = true;
    } else if (key == "res") {
      char* rest = nullptr;
      header.resolution = std::strtod(value.c_str(), &rest);
      if (rest == value.c_str() || *rest != '\0') return "res '" + value.substr(0, 20) + "' is not a number";
      const std::string why = checkResolution(header.resolution);
      if (!why.empty()) return why;
      have_resolution = true;
    } else {
      return "unknown header key '" + key.substr(0, 20) + "'";
    }
  }
  return "no data section";
}
}  // namespace

bool OccupancyMap::writeBinary(std::ostream& out) const {
  tree_->writeBinaryData(out);
  return bool(out);
}

std::vector<std::int8_t> OccupancyMap::toBinaryBytes() const {
  std::ostringstream out;
  writeBinary(out);
  return toBytes(out.str());
}

bool OccupancyMap::writeFull(std::ostream& out) const {
  // An empty tree writes nothing, which the readers below take as an empty map.
  if (tree_->getRoot() != nullptr) tree_->writeData(out);
  return bool(out);
}

std::vector<std::int8_t> OccupancyMap::toFullBytes() const {
  std::ostringstream out;
  writeFull(out);
  return toBytes(out.str());
}

std::string OccupancyMap::fromBinaryBytes(const std::vector<std::int8_t>& bytes, double resolution) {
  std::string why = checkResolution(resolution);
  if (why.empty() && !bytes.empty())
    why = detail::checkBinaryStream(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  if (!why.empty()) return why;
  auto tree = makeTree(resolution);
  if (!bytes.empty()) {
    std::istringstream in(std::string(bytes.begin(), bytes.end()));
    tree->readBinaryData(in);
    if (!in) return "OctoMap could not read the binary octree stream";
  }
  adopt(std::move(tree));
  return {};
}

std::string OccupancyMap::fromFullBytes(const std::vector<std::int8_t>& bytes, double resolution) {
  std::string why = checkResolution(resolution);
  if (why.empty() && !bytes.empty())
    why = detail::checkFullStream(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  if (!why.empty()) return why;
  auto tree = makeTree(resolution);
  if (!bytes.empty()) {
    std::istringstream in(std::string(bytes.begin(), bytes.end()));
    tree->readData(in);
    if (!in) return "OctoMap could not read the full octree stream";
  }
  adopt(std::move(tree));
  return {};
}

std::string OccupancyMap::saveBt(const std::string& path) const {
  // writeBinaryConst, not writeBinary: the latter prunes and thresholds the live tree.
  std::ostringstream out;
  if (!tree_->writeBinaryConst(out)) return "OctoMap could not serialise the map";
  return writeFileAtomically(path, out.str());
}

std::string OccupancyMap::saveOt(const std::string& path) const {
  std::ostringstream out;
  if (!tree_->write(out)) return "OctoMap could not serialise the map";
  return writeFileAtomically(path, out.str());
}

std::string OccupancyMap::load(const std::string& path) {
  const bool binary = endsWith(path, ".bt");
  if (!binary && !endsWith(path, ".ot")) return "unknown map file type (expected .bt or .ot): " + path;
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    const int error = errno;
    return "cannot open " + path + ": " + std::strerror(error);
  }
  std::ostringstream whole;
  whole << file.rdbuf();
  if (file.bad()) return "cannot read " + path;
  const std::string content = whole.str();

  const char* kind = binary ? ".bt" : ".ot";
  FileHeader header;
  std::string why = parseFileHeader(content, binary, header);
  if (!why.empty()) return "not an OctoMap " + std::string(kind) + " file (" + why + "): " + path;
  if (header.id != kTreeId) return "the tree in " + path + " is a " + header.id.substr(0, 40) + ", expected " + kTreeId;
  // The stream is checked first because OctoMap's readers trust it: a truncated one makes them read
  // uninitialised bytes, a deep one recurses without bound.
  const char* data = content.data() + header.data_begin;
  const std::size_t size = content.size() - header.data_begin;
  if ((header.size == 0) != (size == 0))
    return "the size line of " + path + " (" + std::to_string(header.size) + " nodes) does not match its " +
           std::to_string(size) + " bytes of tree";
  if (size > 0) why = binary ? detail::checkBinaryStream(data, size) : detail::checkFullStream(data, size);
  if (!why.empty()) return why + " in " + path;

  // OctoMap reads a header it cannot misread: the values checked above, then the checked stream.
  std::ostringstream canonical;
  canonical.precision(17);
  canonical << (binary ? "# Octomap OcTree binary file" : "# Octomap OcTree file") << "\nid " << kTreeId << "\nsize "
            << header.size << "\nres " << header.resolution << "\ndata\n";
  std::istringstream in(canonical.str() + content.substr(header.data_begin));
  if (binary) {
    auto tree = makeTree(header.resolution);
    if (!tree->readBinary(in))
      return "not a readable OctoMap binary file (its size line does not match its tree): " + path;
    adopt(std::move(tree));
    return {};
  }
  std::unique_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(in));
  if (!any) return "not a readable OctoMap .ot file: " + path;
  auto* tree = dynamic_cast<octomap::OcTree*>(any.get());
  if (tree == nullptr) return "the tree in " + path + " is a " + any->getTreeType() + ", expected " + kTreeId;
  if (tree->size() != header.size) return "the size line of " + path + " does not match its tree";
  any.release();
  adopt(std::unique_ptr<octomap::OcTree>(tree));
  return {};
}

}  // namespace octomap_sink
