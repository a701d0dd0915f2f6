#pragma once

// The project's one way to write a file and to accept a path or a text from outside. It lives in the
// lowest package that writes files (octomap_sink's ROS-free core); kinect_vo and the recorders use it.

#include <string>

namespace octomap_sink
{
/// Replaces the file at `path` by `bytes` so that readers see the old or the new content, never
/// a part: the bytes go to a temporary file in the same directory (rename is atomic only within
/// one file system), are flushed to disk, and the file is renamed over `path` (mode 0644).
/// Returns an empty string on success, else the reason with the system's error text; on failure
/// the temporary file is removed and `path` is untouched.
std::string writeFileAtomically(const std::string& path, const std::string& bytes);

/// Resolves `requested` (absolute, or relative to `directory`) and accepts it only if the result lies
/// inside `directory` once `..` components and the symlinks of every existing component are resolved;
/// the last component need not exist yet. On success stores the resolved path in `resolved` and returns
/// an empty string, else returns the reason (e.g. "'../x' resolves outside the output directory 'D'").
std::string resolveInsideDirectory(const std::string& directory, const std::string& requested,
                                   std::string& resolved);

/// `text` without control characters (bytes 0x00-0x1f and 0x7f), for text from outside (frame ids,
/// dataset names) that is written into a file: a newline in a frame id must never start a new line.
std::string withoutControlCharacters(const std::string& text);

}  // namespace octomap_sink
