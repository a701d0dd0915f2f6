// libFuzzer target: the OctoMap readers of the map server. The first byte picks the path (0: a .bt
// file, 1: an .ot file, both through OccupancyMap::load; 2 / 3: a binary / full Octomap message
// payload through fromBinaryBytes / fromFullBytes with the resolution in the next 8 bytes); the rest
// is the file or the payload. Invariants (abort on violation): a refused input leaves the map as it
// was, and an accepted one gives a map whose payloads read back to the same tree.
#include <octomap_sink/occupancy_map.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <unistd.h>
#include <vector>

namespace {
void require(bool condition) {
  if (!condition) std::abort();
}

std::string scratch_directory;

void writeScratch(const std::string& path, const std::uint8_t* data, std::size_t size) {
  FILE* f = std::fopen(path.c_str(), "wb");
  require(f != nullptr);
  require(std::fwrite(data, 1, size, f) == size);
  require(std::fclose(f) == 0);
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/map_file_fuzzer_XXXXXX";
  require(::mkdtemp(pattern.data()) != nullptr);
  scratch_directory = pattern;
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 9) return 0;
  const unsigned mode = data[0] & 3u;
  double resolution = 0.0;
  std::memcpy(&resolution, data + 1, sizeof(resolution));
  const std::uint8_t* content = data + 9;
  const std::size_t content_size = size - 9;

  octomap_sink::OccupancyMap map;  // empty, 0.10 m
  const std::vector<std::int8_t> before = map.toFullBytes();
  std::string why;
  if (mode <= 1) {
    const std::string path = scratch_directory + (mode == 0 ? "/input.bt" : "/input.ot");
    writeScratch(path, content, content_size);
    why = map.load(path);
  } else {
    const std::vector<std::int8_t> bytes(content, content + content_size);
    why = mode == 2 ? map.fromBinaryBytes(bytes, resolution) : map.fromFullBytes(bytes, resolution);
  }
  if (!why.empty()) {
    require(map.toFullBytes() == before);
    require(map.resolution() == 0.10);
    return 0;
  }
  require(map.resolution() >= 0.001 && map.resolution() <= 1000.0);
  // Whatever was accepted is a tree the rest of the server can use and send.
  const octomap_sink::LeafCounts counts = map.leafCounts();
  octomap_sink::OccupancyMap binary_copy, full_copy;
  require(binary_copy.fromBinaryBytes(map.toBinaryBytes(), map.resolution()).empty());
  require(full_copy.fromFullBytes(map.toFullBytes(), map.resolution()).empty());
  require(full_copy.toFullBytes() == map.toFullBytes());
  require(binary_copy.leafCounts().occupied + binary_copy.leafCounts().free > 0 || counts.occupied + counts.free == 0);
  map.projectedMap(-1.0, 2.0);
  map.occupiedCellsByDepth(12);
  return 0;
}
