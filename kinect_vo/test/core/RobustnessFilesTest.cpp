// Saving the landmark map or a trajectory where it cannot be written: a full disk, a device, a path below a
// regular file. Each returns the reason, leaves the old file as it was and no temporary file behind, and
// what is in memory still saves afterwards. (Runs as root in CI, so no permission-based cases.)
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <dirent.h>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "kinect_vo/landmark_io.h"

using namespace kinect_vo;

namespace {

std::string tempDir() {
  std::string pattern = ::testing::TempDir() + "robustness_files_XXXXXX";
  const char* dir = ::mkdtemp(&pattern[0]);
  return dir ? dir : "";
}

std::string readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

int entries(const std::string& dir) {
  int n = 0;
  if (DIR* d = ::opendir(dir.c_str())) {
    while (dirent* e = ::readdir(d))
      if (std::string(e->d_name) != "." && std::string(e->d_name) != "..") ++n;
    ::closedir(d);
  }
  return n;
}

SavedLandmarks manyLandmarks(int n) {
  SavedLandmarks s;
  s.descriptors.create(n, 32, CV_8UC1);
  for (int i = 0; i < n; ++i) {
    s.positions.emplace_back(0.01f * i, -0.02f * i, 1.0f + 0.001f * i);
    s.observations.push_back(1 + i % 7);
    for (int c = 0; c < 32; ++c) s.descriptors.at<uint8_t>(i, c) = static_cast<uint8_t>(i + c);
  }
  return s;
}

// A disk that fills up: writes beyond the limit fail with EFBIG (also for root); SIGXFSZ is ignored so the
// write returns the error instead of killing the process.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    ::getrlimit(RLIMIT_FSIZE, &old_);
    old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit small = old_;
    small.rlim_cur = bytes;
    ::setrlimit(RLIMIT_FSIZE, &small);
  }
  ~FileSizeLimit() {
    ::setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, old_handler_);
  }

 private:
  rlimit old_{};
  void (*old_handler_)(int) = nullptr;
};

}  // namespace

TEST(RobustnessFiles, AFullDiskFailsTheSaveAndKeepsTheOldFilesAndTheMap) {
  const std::string dir = tempDir();
  const std::string pcd = dir + "/landmarks.pcd", trajectory = dir + "/trajectory.txt";
  const SavedLandmarks small = manyLandmarks(3), big = manyLandmarks(2000);
  ASSERT_EQ(saveLandmarks(pcd, small), "");
  ASSERT_EQ(writeFileAtomically(trajectory, "0 0 0 0 0 0 0 1\n"), "");
  const std::string pcd_before = readAll(pcd), desc_before = readAll(descriptorPathFor(pcd));
  std::string landmarks_error, trajectory_error;
  {
    const FileSizeLimit limit(1024);
    landmarks_error = saveLandmarks(pcd, big);
    trajectory_error = writeFileAtomically(trajectory, std::string(4096, 'x'));
  }
  EXPECT_NE(landmarks_error.find("File too large"), std::string::npos) << landmarks_error;
  EXPECT_NE(trajectory_error.find("File too large"), std::string::npos) << trajectory_error;
  EXPECT_EQ(readAll(pcd), pcd_before);
  EXPECT_EQ(readAll(descriptorPathFor(pcd)), desc_before);
  EXPECT_EQ(readAll(trajectory), "0 0 0 0 0 0 0 1\n");
  EXPECT_EQ(entries(dir), 3);  // landmarks.pcd, landmarks.desc, trajectory.txt: no temporaries left
  // Memory intact: the same landmarks save once there is room, and read back whole.
  ASSERT_EQ(saveLandmarks(pcd, big), "");
  SavedLandmarks back;
  ASSERT_EQ(loadLandmarks(pcd, back), "");
  EXPECT_EQ(back.size(), big.size());
}

TEST(RobustnessFiles, DevicesAndPathsBelowAFileAreRefused) {
  const std::string dir = tempDir();
  struct stat st {};
  if (::stat("/dev/full", &st) == 0 && S_ISCHR(st.st_mode)) {
    const std::string why = writeFileAtomically("/dev/full", "x");
    EXPECT_NE(why.find("not a regular file"), std::string::npos) << why;
    EXPECT_NE(saveLandmarks("/dev/full", manyLandmarks(3)), "");
    ASSERT_EQ(::stat("/dev/full", &st), 0);
    EXPECT_TRUE(S_ISCHR(st.st_mode));  // still the device: as root a rename would have replaced it
  }
  std::ofstream(dir + "/somefile") << "x";
  EXPECT_NE(writeFileAtomically(dir + "/somefile/trajectory.txt", "x"), "");
  EXPECT_NE(saveLandmarks(dir + "/somefile/landmarks.pcd", manyLandmarks(3)), "");
  EXPECT_EQ(readAll(dir + "/somefile"), "x");
  EXPECT_EQ(entries(dir), 1);
}

// A symlink planted where a save goes (e.g. trajectory.txt -> ~/.ssh/authorized_keys) is refused, for the
// trajectory and for both landmark files; what it points to is untouched.
TEST(RobustnessFiles, ASymlinkWhereASaveGoesIsRefusedAndItsTargetKept) {
  const std::string dir = tempDir();
  const std::string victim = dir + "/victim";
  std::ofstream(victim) << "keep\n";
  for (const char* name : {"trajectory.txt", "landmarks.pcd", "other.desc"})
    ASSERT_EQ(::symlink(victim.c_str(), (dir + "/" + name).c_str()), 0);
  EXPECT_NE(writeFileAtomically(dir + "/trajectory.txt", "x").find("symbolic link"), std::string::npos);
  EXPECT_NE(saveLandmarks(dir + "/landmarks.pcd", manyLandmarks(3)), "");
  EXPECT_NE(saveLandmarks(dir + "/other.pcd", manyLandmarks(3)), "");  // the .desc is the link
  EXPECT_EQ(readAll(victim), "keep\n");
  EXPECT_EQ(entries(dir), 4);  // the victim and three links: no temporaries, no .pcd beside a refused .desc
}
