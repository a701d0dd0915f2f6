#pragma once

// Internal helpers on OctoMap's two tree streams (not installed):
//  - binary (writeBinaryData): per inner node, pre-order, 2 bytes holding a 2-bit code per child
//    (00 unknown, 10 free leaf, 01 occupied leaf, 11 inner node; low bit first);
//  - full (writeData): per node, pre-order, its float log-odds then 1 byte with a bit per
//    existing child.

#include <octomap/OcTree.h>

#include <cstddef>
#include <ostream>
#include <string>

namespace octomap_sink::detail {
/// Writes `tree` in the full stream format as if every node at `cut_depth` were a leaf; such a
/// node keeps its own log-odds, the maximum of its children's.
void writeFullCut(const octomap::OcTree& tree, unsigned cut_depth, std::ostream& out);

/// Checks that `size` bytes are exactly one well-formed binary / full stream of a depth-16 tree,
/// before OctoMap reads it (its readers trust the input: a truncated stream makes them read
/// uninitialised bytes). Empty string when fine, else what is wrong.
std::string checkBinaryStream(const char* data, std::size_t size);
std::string checkFullStream(const char* data, std::size_t size);

}  // namespace octomap_sink::detail
