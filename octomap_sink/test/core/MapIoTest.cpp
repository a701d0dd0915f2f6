#include <octomap_sink/occupancy_map.h>

#include "synthetic_scenes.h"

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <csignal>
#include <functional>
#include <grp.h>
#include <pwd.h>
#include <sys/wait.h>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

using octomap_sink::MapParams;
using octomap_sink::OccupancyMap;
namespace fs = std::filesystem;
namespace st = octomap_sink::test;

namespace {
OccupancyMap wallMap(const MapParams& params = MapParams()) {
  const Eigen::Isometry3d camera = st::opticalPose(Eigen::Vector3d::Zero());
  st::Cloud cloud;
  st::addWallX(cloud, camera, 2.05, -0.495, 0.495, -0.495, 0.495, 0.01);
  st::addPlaneZ(cloud, camera, -0.55, 0.5, 3.0, -1.0, 1.0, 0.02);  // and a floor
  OccupancyMap map(params);
  map.insertCloud(cloud.data(), st::pointCount(cloud), 3, camera);
  return map;
}

std::size_t occupiedLeaves(const octomap::OcTree& tree) {
  std::size_t n = 0;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) n += tree.isNodeOccupied(*it) ? 1 : 0;
  return n;
}

/// A fresh directory under the system's temporary directory, removed at the end of the test.
class MapIo : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "octomap_sink_test_XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override {
    std::error_code ignored;
    fs::permissions(dir_, fs::perms::owner_all, fs::perm_options::add, ignored);
    for (const auto& entry : fs::recursive_directory_iterator(dir_, ignored))
      fs::permissions(entry.path(), fs::perms::owner_all, fs::perm_options::add, ignored);
    fs::remove_all(dir_, ignored);
  }
  std::size_t filesIn(const fs::path& dir) const {
    return std::size_t(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
  }
  fs::path dir_;
};
}  // namespace

TEST_F(MapIo, SavedBtReopensInOctomapWithTheSameOccupiedCount) {
  const OccupancyMap map = wallMap();
  const std::string path = (dir_ / "map.bt").string();
  ASSERT_EQ(map.saveBt(path), "");
  octomap::OcTree reopened(path);
  EXPECT_DOUBLE_EQ(reopened.getResolution(), 0.10);
  EXPECT_EQ(occupiedLeaves(reopened), map.leafCounts().occupied);
  EXPECT_GT(map.leafCounts().occupied, 100u);
  EXPECT_EQ(filesIn(dir_), 1u);  // no temporary file left behind
  EXPECT_EQ(fs::status(path).permissions() & fs::perms::others_read, fs::perms::others_read);
}

TEST_F(MapIo, LoadBtAndOtRestoreTheMap) {
  const OccupancyMap map = wallMap();
  const std::string bt = (dir_ / "map.bt").string();
  const std::string ot = (dir_ / "map.ot").string();
  ASSERT_EQ(map.saveBt(bt), "");
  ASSERT_EQ(map.saveOt(ot), "");

  OccupancyMap from_bt;
  ASSERT_EQ(from_bt.load(bt), "");
  EXPECT_EQ(from_bt.leafCounts().occupied, map.leafCounts().occupied);
  EXPECT_EQ(from_bt.toBinaryBytes(), map.toBinaryBytes());

  OccupancyMap from_ot;
  ASSERT_EQ(from_ot.load(ot), "");
  EXPECT_EQ(from_ot.leafCounts().occupied, map.leafCounts().occupied);
  EXPECT_EQ(from_ot.leafCounts().free, map.leafCounts().free);
  EXPECT_EQ(from_ot.toFullBytes(), map.toFullBytes());  // log-odds survive a .ot
}

TEST_F(MapIo, LoadTakesTheFileResolution) {
  MapParams fine;
  fine.resolution = 0.05;
  const std::string path = (dir_ / "fine.bt").string();
  ASSERT_EQ(wallMap(fine).saveBt(path), "");
  OccupancyMap map;  // 0.10 m
  ASSERT_EQ(map.load(path), "");
  EXPECT_DOUBLE_EQ(map.resolution(), 0.05);
  EXPECT_DOUBLE_EQ(map.params().resolution, 0.05);
}

TEST_F(MapIo, SavingIntoAnUnwritableDirectoryFailsAndKeepsTheMap) {
  OccupancyMap map = wallMap();
  const auto before = map.leafCounts();
  const std::vector<std::int8_t> bytes_before = map.toFullBytes();

  const std::string missing_dir = (dir_ / "no_such_dir" / "map.bt").string();
  EXPECT_NE(map.saveBt(missing_dir), "");
  EXPECT_NE(map.saveOt((dir_ / "no_such_dir" / "map.ot").string()), "");

  // A regular file where the directory should be: fails even for root.
  std::ofstream(dir_ / "plain_file") << "x";
  EXPECT_NE(map.saveBt((dir_ / "plain_file" / "map.bt").string()), "");

  EXPECT_EQ(map.leafCounts().occupied, before.occupied);
  EXPECT_EQ(map.leafCounts().free, before.free);
  EXPECT_EQ(map.toFullBytes(), bytes_before);
  EXPECT_EQ(filesIn(dir_), 1u);
}

/// Runs `check` as an unprivileged user and returns what it returned (a reason, empty when fine). As
/// root (CI runs as root, and root writes into read-only directories) it forks, and the child drops
/// to `nobody` before the check; otherwise the check runs in this process, already unprivileged.
static std::string asUnprivilegedUser(const std::function<std::string()>& check) {
  if (::geteuid() != 0) return check();
  const passwd* nobody = ::getpwnam("nobody");
  const uid_t uid = nobody != nullptr ? nobody->pw_uid : 65534;
  const gid_t gid = nobody != nullptr ? nobody->pw_gid : 65534;
  int result_pipe[2];
  if (::pipe(result_pipe) != 0) return "pipe failed";
  const pid_t child = ::fork();
  if (child < 0) return "fork failed";
  if (child == 0) {
    ::close(result_pipe[0]);
    std::string answer;
    if (::setgroups(0, nullptr) != 0 || ::setgid(gid) != 0 || ::setuid(uid) != 0 || ::geteuid() == 0)
      answer = "could not drop to the user nobody";
    else
      answer = check();
    const ssize_t ignored = ::write(result_pipe[1], answer.data(), answer.size());
    (void)ignored;
    ::_exit(0);
  }
  ::close(result_pipe[1]);
  std::string answer;
  char buffer[512];
  for (ssize_t n; (n = ::read(result_pipe[0], buffer, sizeof(buffer))) > 0;) answer.append(buffer, std::size_t(n));
  ::close(result_pipe[0]);
  int status = 0;
  ::waitpid(child, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return "the unprivileged check did not finish";
  return answer;
}

TEST_F(MapIo, SavingIntoAReadOnlyDirectoryFails) {
  const fs::path locked = dir_ / "locked";
  fs::create_directory(locked);
  // Everyone may enter the test directory, nobody may write into `locked`.
  fs::permissions(dir_, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec | fs::perms::others_read |
                            fs::perms::others_exec);
  fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                              fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  const OccupancyMap map = wallMap();
  const std::string target = (locked / "map.bt").string();
  const std::string why = asUnprivilegedUser([&] {
    const std::string reason = map.saveBt(target);
    return reason.empty() ? std::string("saved into a read-only directory") : reason;
  });
  EXPECT_NE(why.find("Permission denied"), std::string::npos) << why;
  EXPECT_EQ(filesIn(locked), 0u);
}

TEST_F(MapIo, FailedRenameKeepsTheOldFileAndLeavesNoTemporary) {
  // The target is a non-empty directory: refused (it is not a regular file), nothing written.
  const fs::path target = dir_ / "map.bt";
  fs::create_directory(target);
  std::ofstream(target / "keep") << "old";
  const std::string why = wallMap().saveBt(target.string());
  EXPECT_NE(why, "");
  EXPECT_TRUE(fs::is_directory(target));
  EXPECT_TRUE(fs::exists(target / "keep"));
  EXPECT_EQ(filesIn(dir_), 1u);
}

TEST_F(MapIo, SaveReplacesAnExistingFile) {
  const std::string path = (dir_ / "map.bt").string();
  std::ofstream(path) << "old content";
  const OccupancyMap map = wallMap();
  ASSERT_EQ(map.saveBt(path), "");
  octomap::OcTree reopened(path);
  EXPECT_EQ(occupiedLeaves(reopened), map.leafCounts().occupied);
}

TEST_F(MapIo, LoadFailuresLeaveTheMapUnchanged) {
  OccupancyMap map = wallMap();
  const std::vector<std::int8_t> before = map.toFullBytes();
  EXPECT_NE(map.load((dir_ / "missing.bt").string()), "");
  EXPECT_NE(map.load((dir_ / "map.txt").string()), "");
  std::ofstream(dir_ / "garbage.bt") << "not an octree\n";
  EXPECT_NE(map.load((dir_ / "garbage.bt").string()), "");
  std::ofstream(dir_ / "garbage.ot") << "not an octree\n";
  EXPECT_NE(map.load((dir_ / "garbage.ot").string()), "");

  // A map file cut short, as a crash during a non-atomic copy leaves it.
  for (const char* name : {"cut.bt", "cut.ot"}) {
    const fs::path path = dir_ / name;
    const std::string ext = path.extension().string();
    ASSERT_EQ(ext == ".bt" ? map.saveBt(path.string()) : map.saveOt(path.string()), "");
    fs::resize_file(path, fs::file_size(path) - 7);
    const std::string why = map.load(path.string());
    EXPECT_NE(why.find("truncated"), std::string::npos) << why;
  }
  EXPECT_EQ(map.toFullBytes(), before);
}

TEST(MapBytes, BinaryRoundTrip) {
  const OccupancyMap map = wallMap();
  const std::vector<std::int8_t> bytes = map.toBinaryBytes();
  ASSERT_FALSE(bytes.empty());
  std::ostringstream stream;
  ASSERT_TRUE(map.writeBinary(stream));
  EXPECT_EQ(stream.str().size(), bytes.size());

  OccupancyMap copy;
  ASSERT_EQ(copy.fromBinaryBytes(bytes, map.resolution()), "");
  EXPECT_EQ(copy.toBinaryBytes(), bytes);
  EXPECT_EQ(copy.leafCounts().occupied, map.leafCounts().occupied);
  EXPECT_EQ(copy.leafCounts().free, map.leafCounts().free);
  // What a receiver of the message does: a plain OctoMap tree reads the same payload.
  octomap::OcTree plain(map.resolution());
  std::istringstream in(std::string(bytes.begin(), bytes.end()));
  plain.readBinaryData(in);
  EXPECT_EQ(occupiedLeaves(plain), map.leafCounts().occupied);
  EXPECT_STREQ(OccupancyMap::kTreeId, plain.getTreeType().c_str());
}

TEST(MapBytes, FullRoundTripKeepsLogOdds) {
  const OccupancyMap map = wallMap();
  const std::vector<std::int8_t> bytes = map.toFullBytes();
  OccupancyMap copy;
  ASSERT_EQ(copy.fromFullBytes(bytes, map.resolution()), "");
  EXPECT_EQ(copy.toFullBytes(), bytes);
  const octomap::OcTreeNode* a = map.tree().search(1.0, 0.05, 0.05);
  const octomap::OcTreeNode* b = copy.tree().search(1.0, 0.05, 0.05);
  ASSERT_TRUE(a && b);
  EXPECT_FLOAT_EQ(a->getLogOdds(), b->getLogOdds());
}

TEST(MapBytes, EmptyMapIsEmptyBytes) {
  OccupancyMap empty;
  EXPECT_TRUE(empty.toBinaryBytes().empty());
  EXPECT_TRUE(empty.toFullBytes().empty());
  OccupancyMap map = wallMap();
  ASSERT_EQ(map.fromBinaryBytes({}, 0.1), "");
  EXPECT_EQ(map.leafCounts().occupied + map.leafCounts().free, 0u);
}

TEST(MapBytes, MalformedBytesAreRefusedAndTheMapKept) {
  OccupancyMap map = wallMap();
  const std::vector<std::int8_t> before = map.toFullBytes();
  std::vector<std::int8_t> binary = map.toBinaryBytes();
  std::vector<std::int8_t> full = map.toFullBytes();

  std::vector<std::int8_t> truncated(binary.begin(), binary.end() - 1);
  EXPECT_NE(map.fromBinaryBytes(truncated, 0.1), "");
  std::vector<std::int8_t> trailing = binary;
  trailing.push_back(0);
  EXPECT_NE(map.fromBinaryBytes(trailing, 0.1), "");
  EXPECT_NE(map.fromBinaryBytes(std::vector<std::int8_t>(100, -1), 0.1), "");  // deeper than 16
  EXPECT_NE(map.fromBinaryBytes(binary, 0.0), "");

  std::vector<std::int8_t> full_truncated(full.begin(), full.end() - 3);
  EXPECT_NE(map.fromFullBytes(full_truncated, 0.1), "");
  EXPECT_NE(map.fromFullBytes(full, -1.0), "");

  EXPECT_EQ(map.toFullBytes(), before);
}

/// Lowers the file size limit for the scope (a disk that fills up: writes past it fail with EFBIG, also for
/// root, and SIGXFSZ is ignored so the write returns the error instead of killing the test).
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

TEST_F(MapIo, AFullDiskFailsTheSaveAndKeepsTheOldFileAndTheMap) {
  const std::string path = (dir_ / "map.bt").string();
  std::ofstream(path) << "old content";
  OccupancyMap map = wallMap();
  const std::vector<std::int8_t> bytes_before = map.toFullBytes();
  std::string why_bt, why_ot;
  {
    const FileSizeLimit limit(64);  // far below any map
    why_bt = map.saveBt(path);
    why_ot = map.saveOt((dir_ / "map.ot").string());
  }
  EXPECT_NE(why_bt.find("File too large"), std::string::npos) << why_bt;
  EXPECT_NE(why_ot, "");
  std::ifstream in(path);
  std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(content, "old content");  // the old file is untouched
  EXPECT_EQ(filesIn(dir_), 1u);       // and no temporary file is left behind
  EXPECT_EQ(map.toFullBytes(), bytes_before);
  EXPECT_EQ(map.saveBt(path), "");  // the map in memory still saves once there is room
}

TEST_F(MapIo, ADeviceIsNeverReplaced) {
  struct stat st {};
  if (::stat("/dev/full", &st) != 0 || !S_ISCHR(st.st_mode)) GTEST_SKIP() << "no /dev/full";
  const OccupancyMap map = wallMap();
  const std::string why = map.saveBt("/dev/full");
  EXPECT_NE(why.find("not a regular file"), std::string::npos) << why;
  ASSERT_EQ(::stat("/dev/full", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));  // as root, a rename would have turned it into a regular file
}
