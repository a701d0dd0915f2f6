#pragma once

// The project's one way to write a file and to accept a path or a text from outside. It lives in the
// lowest package that writes files (octomap_sink's ROS-free core); kinect_vo and the recorders use it.

#include <string>
#include <utility>
#include <vector>

namespace octomap_sink {
/// Replaces the file at `path` by `bytes` so that readers see the old or the new content, never
/// a part: the bytes go to a new temporary file with a unique name in the same directory (rename
/// is atomic only within one file system), are flushed to disk, and the file is renamed over
/// `path`; then the directory is flushed too, so the rename survives a power cut. Every step works
/// on one open handle of the directory, so swapping a directory for a symlink half-way changes
/// nothing. The old file's permission bits (and, where allowed, owner) are kept; a new file gets
/// 0644. Refused: a `path` that is a symlink (even one into the same directory: the link would be
/// replaced, not followed, which is never what the caller meant), a directory, a device, a pipe or
/// a socket. Returns an empty string on success, else the reason with the system's error text; on
/// failure the temporary file is removed and `path` is untouched. With `flush_to_disk` false the two
/// fsyncs are left out (for streams of many files, e.g. camera frames at 30 Hz, where a power cut may
/// lose the last few but never leaves a part of one); everything else is the same.
std::string writeFileAtomically(const std::string& path, const std::string& bytes, bool flush_to_disk = true);

/// Several files (path, bytes) replaced as one save: every temporary file is written and flushed
/// before the first rename, so a failure (full disk, unwritable directory, a refused target)
/// replaces none of them. The renames then run in the given order; a crash between two of them
/// leaves the earlier files new and the later ones old, so a reader of a set of files must check
/// that they belong together (kinect_vo's landmark pair carries a common save id for that).
std::string writeFilesAtomically(const std::vector<std::pair<std::string, std::string>>& files,
                                 bool flush_to_disk = true);

/// Resolves `requested` (absolute, or relative to `directory`) and accepts it only if the result lies
/// inside `directory` once `..` components and the symlinks of every existing component are resolved;
/// the last component need not exist yet. On success stores the resolved path in `resolved` and returns
/// an empty string, else returns the reason (e.g. "'../x' resolves outside the output directory 'D'").
/// `directory` must exist. The check and a later write are two steps: whoever can replace a directory
/// inside `directory` by a symlink in between can still redirect the write (writeFileAtomically then
/// refuses a symlinked target, not a symlinked parent).
std::string resolveInsideDirectory(const std::string& directory, const std::string& requested, std::string& resolved);

/// `text` without control characters, for text from outside (frame ids, dataset names) that is
/// written into a file: a newline in a frame id must never start a new line. Removed: bytes
/// 0x00-0x1f and 0x7f, and the UTF-8 encodings of the C1 controls (U+0080-U+009F, among them NEL)
/// and of U+2028 / U+2029 (line and paragraph separator), which some readers also break lines at.
/// Other bytes are kept as they are.
std::string withoutControlCharacters(const std::string& text);

/// The output directory the save services use when none is configured: `$ROS_HOME/kinect_vo`, else
/// `$HOME/.ros/kinect_vo` (ROS's own default home), else `.ros/kinect_vo` below the working directory (never a
/// fixed path in a world-writable directory such as /tmp, where another user could plant a symlink).
std::string defaultOutputDirectory();

}  // namespace octomap_sink
