#include "kobuki_bridge/tum_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include <octomap_sink/SafeFiles.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace kobuki_bridge
{
namespace fs = std::filesystem;

namespace
{
std::string stampName(double t)
{
  char text[64];
  std::snprintf(text, sizeof(text), "%.6f", t);
  return text;
}

/// The dataset name as it may appear in the files: no control characters (a newline in it would add a
/// line to rgb.txt or a key to dataset.yaml), no quotes or backslashes (it is quoted in both).
std::string safeName(const std::string& name)
{
  std::string out;
  for (const char c : octomap_sink::withoutControlCharacters(name))
    if (c != '\'' && c != '"' && c != '\\')
      out.push_back(c);
  return out;
}

/// Creates `path` as a new, empty file: refuses one that exists already, a symlink included (an
/// ofstream would follow it and truncate whatever it points to).
bool createNewFile(const std::string& path, std::string& error)
{
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0)
  {
    error = "cannot create " + path + ": " + std::strerror(errno);
    return false;
  }
  ::close(fd);
  return true;
}

/// PNG bytes of `image`, written through the project's atomic writer: a reader (or a crash) never
/// sees half an image, and a planted symlink is not followed. Not flushed to disk one by one (at
/// 30 Hz that would stall the recorder); a power cut may lose the last frames, never mix them.
bool writePng(const std::string& path, const cv::Mat& image, std::string& error)
{
  // Fast PNG compression: the recorder must keep up with 30 Hz on a laptop CPU.
  const std::vector<int> png{cv::IMWRITE_PNG_COMPRESSION, 1};
  std::vector<uchar> bytes;
  if (!cv::imencode(".png", image, bytes, png))
  {
    error = "cannot encode " + path;
    return false;
  }
  error = octomap_sink::writeFileAtomically(path, std::string(bytes.begin(), bytes.end()), false);
  return error.empty();
}

cv::Mat depthToMillimetres(const cv::Mat& depth)
{
  if (depth.type() == CV_16UC1)
    return depth;
  cv::Mat mm(depth.size(), CV_16UC1, cv::Scalar(0));
  for (int r = 0; r < depth.rows; ++r)
  {
    const float* in = depth.ptr<float>(r);
    uint16_t* out = mm.ptr<uint16_t>(r);
    for (int c = 0; c < depth.cols; ++c)
    {
      const double m = in[c];
      out[c] = (std::isfinite(m) && m > 0.0 && m * 1000.0 <= 65535.0) ? static_cast<uint16_t>(std::lround(m * 1000.0)) : 0;
    }
  }
  return mm;
}
}  // namespace

TumWriter::~TumWriter() { close(); }

bool TumWriter::open(const std::string& directory, const std::string& name, std::string& error)
{
  close();
  std::error_code ec;
  const fs::path dir(directory);
  if (fs::exists(dir / "dataset.yaml", ec))
  {
    error = directory + " already holds a dataset (dataset.yaml); choose another output_dir";
    return false;
  }
  fs::create_directories(dir / "rgb", ec);
  if (!ec)
    fs::create_directories(dir / "depth", ec);
  if (ec)
  {
    error = "cannot create " + directory + ": " + ec.message();
    return false;
  }
  directory_ = directory;
  name_ = safeName(name);
  frames_ = 0;
  // The index files grow by a line per frame, so they are appended to, not replaced; each must be new.
  for (const char* index : {"rgb.txt", "depth.txt", "associations.txt", "odometry.txt"})
  {
    if (!createNewFile((dir / index).string(), error))
      return false;
  }
  rgb_txt_.open(dir / "rgb.txt", std::ios::app);
  depth_txt_.open(dir / "depth.txt", std::ios::app);
  associations_txt_.open(dir / "associations.txt", std::ios::app);
  odometry_txt_.open(dir / "odometry.txt", std::ios::app);
  if (!rgb_txt_ || !depth_txt_ || !associations_txt_ || !odometry_txt_)
  {
    error = "cannot write the index files in " + directory;
    return false;
  }
  rgb_txt_ << "# color images\n# file: '" << name_ << "'\n# timestamp filename\n";
  depth_txt_ << "# depth maps\n# file: '" << name_ << "'\n# timestamp filename\n";
  associations_txt_ << "# t_rgb rgb_file t_depth depth_file\n";
  odometry_txt_ << "# base odometry per frame: t x y theta [s m m rad]\n";
  for (std::ofstream* f : {&rgb_txt_, &depth_txt_, &associations_txt_, &odometry_txt_})
    f->flush();
  open_ = true;
  return writeYaml(error);
}

void TumWriter::setCamera(const CameraIntrinsics& intrinsics, bool depth_registered_to_rgb)
{
  camera_ = intrinsics;
  registered_ = depth_registered_to_rgb;
  std::string ignored;
  if (open_)
    writeYaml(ignored);
}

bool TumWriter::addFrame(double t_rgb, const cv::Mat& rgb, double t_depth, const cv::Mat& depth, const BasePose& pose,
                         std::string& error)
{
  if (!open_)
  {
    error = "dataset not open";
    return false;
  }
  if (rgb.empty() || rgb.type() != CV_8UC3)
  {
    error = "RGB frame must be 8-bit, 3 channels";
    return false;
  }
  if (depth.empty() || (depth.type() != CV_16UC1 && depth.type() != CV_32FC1))
  {
    error = "depth frame must be 16UC1 [mm] or 32FC1 [m]";
    return false;
  }
  const std::string rgb_file = "rgb/" + stampName(t_rgb) + ".png";
  const std::string depth_file = "depth/" + stampName(t_depth) + ".png";
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);  // imwrite expects BGR
  const fs::path dir(directory_);
  try
  {
    if (!writePng((dir / rgb_file).string(), bgr, error) ||
        !writePng((dir / depth_file).string(), depthToMillimetres(depth), error))
      return false;
  }
  catch (const cv::Exception& e)
  {
    error = std::string("PNG encoding failed: ") + e.what();
    return false;
  }
  rgb_txt_ << stampName(t_rgb) << ' ' << rgb_file << '\n';
  depth_txt_ << stampName(t_depth) << ' ' << depth_file << '\n';
  associations_txt_ << stampName(t_rgb) << ' ' << rgb_file << ' ' << stampName(t_depth) << ' ' << depth_file << '\n';
  odometry_txt_ << stampName(t_rgb) << ' ' << std::setprecision(9) << pose.x << ' ' << pose.y << ' ' << pose.theta
                << '\n';
  for (std::ofstream* f : {&rgb_txt_, &depth_txt_, &associations_txt_, &odometry_txt_})
    f->flush();
  if (!camera_)
  {
    CameraIntrinsics size_only;
    size_only.width = rgb.cols;
    size_only.height = rgb.rows;
    camera_ = size_only;
  }
  ++frames_;
  return writeYaml(error);
}

bool TumWriter::writeYaml(std::string& error) const
{
  const fs::path path = fs::path(directory_) / "dataset.yaml";
  std::ostringstream yaml;
  const CameraIntrinsics c = camera_ ? *camera_ : CameraIntrinsics();
  yaml << std::setprecision(10);
  yaml << "name: \"" << name_ << "\"\n";
  yaml << "frames: " << frames_ << "\n";
  yaml << "width: " << c.width << "\n";
  yaml << "height: " << c.height << "\n";
  yaml << "fx: " << c.fx << "\n";
  yaml << "fy: " << c.fy << "\n";
  yaml << "cx: " << c.cx << "\n";
  yaml << "cy: " << c.cy << "\n";
  yaml << "distortion: [" << c.distortion[0] << ", " << c.distortion[1] << ", " << c.distortion[2] << ", "
       << c.distortion[3] << ", " << c.distortion[4] << "]\n";
  yaml << "depth_scale: " << kDepthScale << "  # depth PNG units per metre (16-bit millimetres)\n";
  yaml << "depth_invalid: 0\n";
  yaml << "depth_registered_to_rgb: " << (registered_ ? "true" : "false") << "\n";
  // Atomic: a reader never sees half a file.
  error = octomap_sink::writeFileAtomically(path.string(), yaml.str());
  return error.empty();
}

void TumWriter::close()
{
  if (!open_)
    return;
  std::string ignored;
  writeYaml(ignored);
  for (std::ofstream* f : {&rgb_txt_, &depth_txt_, &associations_txt_, &odometry_txt_})
    f->close();
  open_ = false;
}
}  // namespace kobuki_bridge
