#include "octomap_sink/safe_files.h"

#include <cerrno>
#include <climits>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <random>
#include <sys/stat.h>
#include <unistd.h>

namespace octomap_sink {
namespace {
std::string systemError(const std::string& what, int error) { return what + ": " + std::strerror(error); }

/// A file that is being replaced: its directory, held open, and the temporary file beside it.
struct PendingFile {
  std::string path;       // as the caller gave it, for messages
  std::string directory;  // directory part of path ("." when none)
  std::string name;       // last component of path
  std::string temp_name;  // temporary file in directory; empty once renamed or removed
  int directory_fd = -1;
};

void splitPath(const std::string& path, std::string& directory, std::string& name) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) {
    directory = ".";
    name = path;
    return;
  }
  directory = slash == 0 ? "/" : path.substr(0, slash);
  name = path.substr(slash + 1);
}

void discard(PendingFile& file) {
  if (!file.temp_name.empty() && file.directory_fd >= 0) ::unlinkat(file.directory_fd, file.temp_name.c_str(), 0);
  file.temp_name.clear();
  if (file.directory_fd >= 0) ::close(file.directory_fd);
  file.directory_fd = -1;
}

std::string writeAll(int fd, const std::string& bytes) {
  const char* p = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0) {
    const ssize_t written = ::write(fd, p, left);
    if (written < 0) {
      if (errno == EINTR) continue;
      return std::strerror(errno);
    }
    p += written;
    left -= std::size_t(written);
  }
  return {};
}

/// Writes `bytes` to a new temporary file beside file.path and flushes it; on failure nothing is left.
std::string prepare(const std::string& path, const std::string& bytes, bool flush_to_disk, PendingFile& file) {
  file.path = path;
  if (path.empty()) return "empty file name";
  if (path.find('\0') != std::string::npos) return "file name with a NUL byte";
  splitPath(path, file.directory, file.name);
  if (file.name.empty() || file.name == "." || file.name == "..") return "'" + path + "' does not name a file";
  // Without O_NOFOLLOW: a symlinked directory the caller chose (e.g. ~/.ros -> /data/ros) is fine;
  // what matters is that every later step uses this one directory.
  file.directory_fd = ::open(file.directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (file.directory_fd < 0) return systemError("cannot open the directory " + file.directory + " of " + path, errno);

  mode_t mode = 0644;
  struct stat existing;
  const bool exists = ::fstatat(file.directory_fd, file.name.c_str(), &existing, AT_SYMLINK_NOFOLLOW) == 0;
  if (exists) {
    // rename() would replace a device (/dev/full, /dev/null), a pipe or a symlink by a regular file.
    if (S_ISLNK(existing.st_mode)) return path + " is a symbolic link: not replaced";
    if (!S_ISREG(existing.st_mode)) return path + " exists and is not a regular file: not replaced";
    mode = existing.st_mode & 07777;
  } else if (errno != ENOENT) {
    return systemError("cannot inspect " + path, errno);
  }

  // O_EXCL | O_NOFOLLOW: a name somebody planted (a symlink to /etc/passwd) is never opened. The
  // random part makes two writers of the same file (two processes, two threads) never share one.
  static thread_local std::mt19937_64 random{std::random_device{}() ^ std::uint64_t(::getpid())};
  int fd = -1;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    char suffix[32];
    std::snprintf(suffix, sizeof(suffix), ".tmp.%012llx",
                  static_cast<unsigned long long>(random() & 0xffffffffffffULL));
    const std::string candidate = file.name + suffix;
    fd = ::openat(file.directory_fd, candidate.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
    if (fd >= 0)
      file.temp_name = candidate;
    else if (errno != EEXIST)
      return systemError("cannot create a temporary file in " + file.directory, errno);
  }
  if (fd < 0) return "cannot create a temporary file in " + file.directory + ": every name tried exists";

  auto fail = [&](const std::string& what, int error) {
    ::close(fd);
    discard(file);
    return systemError(what, error);
  };
  // Explicitly, not through open(): the umask must not narrow a mode the old file had.
  if (::fchmod(fd, mode) != 0) return fail("cannot set the mode of a temporary file for " + path, errno);
  // Root replacing a user's file keeps it theirs; others cannot give files away, which is fine.
  if (exists && (existing.st_uid != ::geteuid() || existing.st_gid != ::getegid())) {
    if (::fchown(fd, existing.st_uid, existing.st_gid) != 0 && ::geteuid() == 0)
      return fail("cannot keep the owner of " + path, errno);
  }
  const std::string write_error = writeAll(fd, bytes);
  if (!write_error.empty()) {
    ::close(fd);
    discard(file);
    return "cannot write a temporary file for " + path + ": " + write_error;
  }
  // Without fsync a crash after the rename can leave an empty file under the final name.
  if (flush_to_disk && ::fsync(fd) != 0) return fail("cannot flush to disk a temporary file for " + path, errno);
  if (::close(fd) != 0)  // network file systems report a full disk here
  {
    const int error = errno;
    discard(file);
    return systemError("cannot close a temporary file for " + path, error);
  }
  return {};
}

std::string commit(PendingFile& file, bool flush_to_disk) {
  // The target may have changed since prepare(): renameat never follows a symlink in the last
  // component, so the worst a racing peer achieves is that its link is replaced by our file.
  if (::renameat(file.directory_fd, file.temp_name.c_str(), file.directory_fd, file.name.c_str()) != 0) {
    const int error = errno;
    discard(file);
    return systemError("cannot rename the temporary file to " + file.path, error);
  }
  file.temp_name.clear();
  // Makes the rename itself durable. A failure here loses nothing already written: not an error.
  if (flush_to_disk) ::fsync(file.directory_fd);
  discard(file);
  return {};
}
}  // namespace

std::string writeFilesAtomically(const std::vector<std::pair<std::string, std::string>>& files, bool flush_to_disk) {
  std::vector<PendingFile> pending(files.size());
  for (std::size_t i = 0; i < files.size(); ++i) {
    const std::string why = prepare(files[i].first, files[i].second, flush_to_disk, pending[i]);
    if (!why.empty()) {
      for (std::size_t j = 0; j <= i; ++j) discard(pending[j]);
      return why;
    }
  }
  for (std::size_t i = 0; i < pending.size(); ++i) {
    const std::string why = commit(pending[i], flush_to_disk);
    if (!why.empty()) {
      for (std::size_t j = i + 1; j < pending.size(); ++j) discard(pending[j]);
      return why;
    }
  }
  return {};
}

std::string writeFileAtomically(const std::string& path, const std::string& bytes, bool flush_to_disk) {
  return writeFilesAtomically({{path, bytes}}, flush_to_disk);
}

namespace {
// realpath() of the longest existing prefix of `path`; the rest, which does not exist, is appended
// lexically and returned in `missing` too.
bool resolveExistingPrefix(const std::string& path, std::string& out, std::string& missing) {
  std::string prefix = path;
  std::string rest;
  while (true) {
    char buffer[PATH_MAX];
    if (::realpath(prefix.c_str(), buffer) != nullptr) {
      out = std::string(buffer) + rest;
      missing = rest;
      return true;
    }
    const auto slash = prefix.find_last_of('/');
    if (slash == std::string::npos || slash == 0) return false;
    rest = prefix.substr(slash) + rest;
    prefix = prefix.substr(0, slash);
  }
}
}  // namespace

std::string resolveInsideDirectory(const std::string& directory, const std::string& requested, std::string& resolved) {
  if (directory.empty()) return "no output directory is configured";
  if (requested.empty()) return "empty file name";
  for (const char c : requested) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x20 || byte == 0x7f) return "the file name holds a control character";
  }
  char buffer[PATH_MAX];
  if (::realpath(directory.c_str(), buffer) == nullptr) {
    const int error = errno;
    return systemError("output directory '" + directory + "' is not usable", error);
  }
  const std::string root(buffer);
  const std::string joined = requested.front() == '/' ? requested : root + "/" + requested;
  std::string candidate, missing;
  if (!resolveExistingPrefix(joined, candidate, missing)) return "'" + requested + "' cannot be resolved";
  // No component of the part that does not exist yet may be "." or "..": realpath cannot resolve
  // it, and a lexical ".." after a symlink would not mean what it says.
  std::size_t begin = 0;
  while (begin <= missing.size()) {
    const auto end = missing.find('/', begin);
    const std::string part = missing.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    if (part == ".." || part == ".")
      return "'" + requested + "' has a '" + part + "' component below a directory that does not exist";
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  // The first missing component may still be there as a dangling symlink (realpath fails on it):
  // writing through it would create a file wherever it points.
  if (!missing.empty()) {
    const auto next = missing.find('/', 1);
    const std::string first = candidate.substr(0, candidate.size() - missing.size()) +
                              missing.substr(0, next == std::string::npos ? std::string::npos : next);
    struct stat link;
    if (::lstat(first.c_str(), &link) == 0 && S_ISLNK(link.st_mode))
      return "'" + requested + "' goes through a symbolic link that leads nowhere (" + first + ")";
  }
  const std::string root_slash = root == "/" ? root : root + "/";
  if (candidate == root) return "'" + requested + "' is the output directory itself, not a file in it";
  if (candidate.compare(0, root_slash.size(), root_slash) != 0)
    return "'" + requested + "' resolves outside the output directory '" + root + "'";
  resolved = candidate;
  return {};
}

std::string withoutControlCharacters(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto byte = static_cast<unsigned char>(text[i]);
    if (byte < 0x20 || byte == 0x7f) continue;
    const auto next = i + 1 < text.size() ? static_cast<unsigned char>(text[i + 1]) : 0u;
    if (byte == 0xc2 && next >= 0x80 && next <= 0x9f)  // C1 control, e.g. NEL U+0085
    {
      ++i;
      continue;
    }
    if (byte == 0xe2 && next == 0x80 && i + 2 < text.size()) {
      const auto third = static_cast<unsigned char>(text[i + 2]);
      if (third == 0xa8 || third == 0xa9)  // U+2028, U+2029
      {
        i += 2;
        continue;
      }
    }
    out.push_back(text[i]);
  }
  return out;
}

std::string defaultOutputDirectory() {
  const char* ros_home = std::getenv("ROS_HOME");
  if (ros_home != nullptr && *ros_home != '\0') return std::string(ros_home) + "/kinect_vo";
  const char* home = std::getenv("HOME");
  if (home != nullptr && *home != '\0') return std::string(home) + "/.ros/kinect_vo";
  return ".ros/kinect_vo";
}

}  // namespace octomap_sink
