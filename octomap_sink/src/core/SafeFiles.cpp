#include "octomap_sink/SafeFiles.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <climits>
#include <cstdlib>
#include <vector>

namespace octomap_sink
{
namespace
{
std::string systemError(const std::string& what, int error)
{
  return what + ": " + std::strerror(error);
}

std::string directoryOf(const std::string& path)
{
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos)
    return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}
}  // namespace

std::string writeFileAtomically(const std::string& path, const std::string& bytes)
{
  if (path.empty())
    return "empty file name";
  // rename() would replace a device (/dev/full, /dev/null), a pipe or a symlinked special file by a regular file
  // when run as root: refuse anything that exists and is not a regular file.
  struct stat existing;
  if (::stat(path.c_str(), &existing) == 0 && !S_ISREG(existing.st_mode))
    return path + " exists and is not a regular file: not replaced";
  std::vector<char> temp_name(path.begin(), path.end());
  const std::string suffix = ".tmp.XXXXXX";
  temp_name.insert(temp_name.end(), suffix.begin(), suffix.end());
  temp_name.push_back('\0');

  const int fd = ::mkstemp(temp_name.data());
  if (fd < 0)
  {
    const int error = errno;
    return systemError("cannot create a temporary file in " + directoryOf(path), error);
  }
  const std::string temp(temp_name.data());
  // Takes errno first: building the message could change it.
  auto fail = [&](int error, const char* what, const std::string& file, bool close_fd) {
    if (close_fd)
      ::close(fd);
    ::unlink(temp.c_str());
    return systemError(what + file, error);
  };

  // mkstemp creates 0600; a map file is meant to be read by other tools and users.
  if (::fchmod(fd, 0644) != 0)
    return fail(errno, "cannot set the mode of ", temp, true);
  const char* p = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0)
  {
    const ssize_t written = ::write(fd, p, left);
    if (written < 0)
    {
      if (errno == EINTR)
        continue;
      return fail(errno, "cannot write ", temp, true);
    }
    p += written;
    left -= std::size_t(written);
  }
  // Without fsync a crash after the rename can leave an empty file under the final name.
  if (::fsync(fd) != 0)
    return fail(errno, "cannot flush to disk ", temp, true);
  if (::close(fd) != 0)  // network file systems report a full disk here
    return fail(errno, "cannot close ", temp, false);
  if (::rename(temp.c_str(), path.c_str()) != 0)
    return fail(errno, "cannot rename the temporary file to ", path, false);

  // Make the rename itself durable; a failure here loses nothing already written, so ignore it.
  const int dir_fd = ::open(directoryOf(path).c_str(), O_RDONLY | O_DIRECTORY);
  if (dir_fd >= 0)
  {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
  return {};
}

namespace
{
// realpath() of the longest existing prefix of `path`, with the rest appended lexically.
bool resolveExistingPrefix(const std::string& path, std::string& out)
{
  std::string prefix = path;
  std::string rest;
  while (true)
  {
    char buffer[PATH_MAX];
    if (::realpath(prefix.c_str(), buffer) != nullptr)
    {
      out = std::string(buffer) + rest;
      return true;
    }
    const auto slash = prefix.find_last_of('/');
    if (slash == std::string::npos || slash == 0)
      return false;
    rest = prefix.substr(slash) + rest;
    prefix = prefix.substr(0, slash);
  }
}
}  // namespace

std::string resolveInsideDirectory(const std::string& directory, const std::string& requested,
                                   std::string& resolved)
{
  if (directory.empty())
    return "no output directory is configured";
  if (requested.empty())
    return "empty file name";
  char buffer[PATH_MAX];
  if (::realpath(directory.c_str(), buffer) == nullptr)
    return systemError("output directory '" + directory + "' is not usable", errno);
  const std::string root(buffer);
  const std::string joined = requested.front() == '/' ? requested : root + "/" + requested;
  // No component of the part that does not exist yet may be "..": realpath cannot resolve it, and a
  // lexical ".." after a symlink would not mean what it says.
  std::string candidate;
  if (!resolveExistingPrefix(joined, candidate))
    return "'" + requested + "' cannot be resolved";
  std::size_t begin = 0;
  while (begin <= candidate.size())
  {
    const auto end = candidate.find('/', begin);
    const std::string part = candidate.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    if (part == ".." || part == ".")
      return "'" + requested + "' has a '" + part + "' component below a directory that does not exist";
    if (end == std::string::npos)
      break;
    begin = end + 1;
  }
  const std::string root_slash = root == "/" ? root : root + "/";
  if (candidate.compare(0, root_slash.size(), root_slash) != 0 || candidate.size() == root_slash.size())
    return "'" + requested + "' resolves outside the output directory '" + root + "'";
  resolved = candidate;
  return {};
}

std::string withoutControlCharacters(const std::string& text)
{
  std::string out;
  out.reserve(text.size());
  for (const char c : text)
  {
    const auto byte = static_cast<unsigned char>(c);
    if (byte >= 0x20 && byte != 0x7f)
      out.push_back(c);
  }
  return out;
}

}  // namespace octomap_sink
