#pragma once

#include <string>

namespace octomap_sink::detail
{
/// Replaces the file at `path` by `bytes` so that readers see the old or the new content, never
/// a part: the bytes go to a temporary file in the same directory (rename is atomic only within
/// one file system), are flushed to disk, and the file is renamed over `path` (mode 0644).
/// Returns an empty string on success, else the reason with the system's error text; on failure
/// the temporary file is removed and `path` is untouched.
std::string writeFileAtomically(const std::string& path, const std::string& bytes);

}  // namespace octomap_sink::detail
