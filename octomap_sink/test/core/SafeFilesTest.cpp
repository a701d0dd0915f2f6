// The one atomic writer, the output-directory check and the control-character filter.
#include <octomap_sink/safe_files.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <sys/stat.h>
#include <sys/types.h>
#include <thread>
#include <unistd.h>
#include <vector>

using octomap_sink::resolveInsideDirectory;
using octomap_sink::withoutControlCharacters;
using octomap_sink::writeFileAtomically;
using octomap_sink::writeFilesAtomically;
namespace fs = std::filesystem;

namespace {
class SafeFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "safe_files_test_XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = fs::canonical(pattern);
    outside_ = dir_ / "outside";
    inside_ = dir_ / "out";
    fs::create_directory(outside_);
    fs::create_directory(inside_);
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }
  static std::string readAll(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  static std::size_t filesIn(const fs::path& dir) {
    return std::size_t(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
  }
  static mode_t modeOf(const fs::path& path) {
    struct stat st {};
    ::lstat(path.c_str(), &st);
    return st.st_mode & 07777;
  }
  std::string resolve(const std::string& requested) {
    resolved_.clear();
    return resolveInsideDirectory(inside_.string(), requested, resolved_);
  }
  fs::path dir_, outside_, inside_;
  std::string resolved_;
};
}  // namespace

TEST_F(SafeFiles, NewFilesAre0644WhateverTheUmaskAndOldFilesKeepTheirMode) {
  const mode_t old_umask = ::umask(077);
  const fs::path fresh = inside_ / "fresh.txt";
  const std::string why = writeFileAtomically(fresh.string(), "new\n");
  ::umask(old_umask);
  ASSERT_EQ(why, "");
  EXPECT_EQ(readAll(fresh), "new\n");
  EXPECT_EQ(modeOf(fresh), mode_t(0644));

  const fs::path secret = inside_ / "secret.txt";
  std::ofstream(secret) << "old";
  ::chmod(secret.c_str(), 0600);
  ASSERT_EQ(writeFileAtomically(secret.string(), "replaced"), "");
  EXPECT_EQ(readAll(secret), "replaced");
  EXPECT_EQ(modeOf(secret), mode_t(0600));  // a private file never becomes world-readable
  ::chmod(secret.c_str(), 0751);
  ASSERT_EQ(writeFileAtomically(secret.string(), "again"), "");
  EXPECT_EQ(modeOf(secret), mode_t(0751));
  EXPECT_EQ(filesIn(inside_), 2u);  // no temporary file left
}

TEST_F(SafeFiles, ASymlinkTargetIsRefusedAndWhatItPointsToKept) {
  const fs::path victim = outside_ / "authorized_keys";
  std::ofstream(victim) << "ssh-ed25519 AAAA owner\n";
  const fs::path link = inside_ / "trajectory.txt";
  fs::create_symlink(victim, link);
  const std::string why = writeFileAtomically(link.string(), "attacker line\n");
  EXPECT_NE(why.find("symbolic link"), std::string::npos) << why;
  EXPECT_EQ(readAll(victim), "ssh-ed25519 AAAA owner\n");
  EXPECT_TRUE(fs::is_symlink(link));
  // A dangling link too: following it would create the file wherever it points.
  const fs::path dangling = inside_ / "map.bt";
  fs::create_symlink(outside_ / "created_by_us", dangling);
  EXPECT_NE(writeFileAtomically(dangling.string(), "x"), "");
  EXPECT_FALSE(fs::exists(outside_ / "created_by_us"));
  EXPECT_EQ(filesIn(inside_), 2u);
}

TEST_F(SafeFiles, NonRegularTargetsAreRefused) {
  const fs::path fifo = inside_ / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  EXPECT_NE(writeFileAtomically(fifo.string(), "x").find("not a regular file"), std::string::npos);
  EXPECT_EQ(fs::status(fifo).type(), fs::file_type::fifo);
  fs::create_directory(inside_ / "sub");
  EXPECT_NE(writeFileAtomically((inside_ / "sub").string(), "x"), "");
  EXPECT_TRUE(fs::is_directory(inside_ / "sub"));
  struct stat st {};
  if (::stat("/dev/null", &st) == 0 && S_ISCHR(st.st_mode)) {
    EXPECT_NE(writeFileAtomically("/dev/null", "x"), "");
    ASSERT_EQ(::stat("/dev/null", &st), 0);
    EXPECT_TRUE(S_ISCHR(st.st_mode));
  }
  EXPECT_NE(writeFileAtomically("", "x"), "");
  EXPECT_NE(writeFileAtomically((inside_ / "..").string(), "x"), "");
  EXPECT_NE(writeFileAtomically((inside_ / "missing" / "x").string(), "x").find("cannot open the directory"),
            std::string::npos);
  EXPECT_EQ(filesIn(inside_), 2u);
}

TEST_F(SafeFiles, ConcurrentWritersNeverMixOrShareATemporaryFile) {
  // Four threads replace one file 50 times each; every read sees one writer's whole content.
  const fs::path target = inside_ / "shared.txt";
  std::vector<std::thread> writers;
  std::vector<std::string> errors(4);
  for (int w = 0; w < 4; ++w) {
    writers.emplace_back([&, w] {
      const std::string content(4096, char('a' + w));
      for (int i = 0; i < 50 && errors[w].empty(); ++i) errors[w] = writeFileAtomically(target.string(), content);
    });
  }
  for (std::thread& t : writers) t.join();
  for (const std::string& e : errors) EXPECT_EQ(e, "");
  const std::string last = readAll(target);
  ASSERT_EQ(last.size(), 4096u);
  EXPECT_EQ(last.find_first_not_of(last[0]), std::string::npos);
  EXPECT_EQ(filesIn(inside_), 1u);
}

TEST_F(SafeFiles, ASetOfFilesIsReplacedWholeOrNotAtAll) {
  const fs::path a = inside_ / "a.pcd", b = inside_ / "a.desc";
  ASSERT_EQ(writeFilesAtomically({{a.string(), "A1"}, {b.string(), "B1"}}), "");
  EXPECT_EQ(readAll(a), "A1");
  EXPECT_EQ(readAll(b), "B1");
  // The second target cannot be written: the first is not replaced either.
  fs::create_directory(inside_ / "c.desc");
  EXPECT_NE(writeFilesAtomically({{a.string(), "A2"}, {(inside_ / "c.desc").string(), "C2"}}), "");
  EXPECT_EQ(readAll(a), "A1");
  EXPECT_EQ(filesIn(inside_), 3u);
}

TEST_F(SafeFiles, PathsInsideTheOutputDirectoryAreAccepted) {
  ASSERT_EQ(resolve("map.bt"), "");
  EXPECT_EQ(resolved_, (inside_ / "map.bt").string());
  fs::create_directory(inside_ / "run1");
  ASSERT_EQ(resolve("run1/map.bt"), "");
  EXPECT_EQ(resolved_, (inside_ / "run1" / "map.bt").string());
  ASSERT_EQ(resolve("run1/../map.bt"), "");  // '..' through an existing directory stays inside
  EXPECT_EQ(resolved_, (inside_ / "map.bt").string());
  ASSERT_EQ(resolve((inside_ / "run1" / "x.ot").string()), "");        // absolute, inside
  fs::create_directory_symlink(inside_ / "run1", inside_ / "latest");  // a link that stays inside
  ASSERT_EQ(resolve("latest/map.bt"), "");
  EXPECT_EQ(resolved_, (inside_ / "run1" / "map.bt").string());
}

TEST_F(SafeFiles, PathsLeadingOutAreRefusedWithTheReason) {
  std::string why = resolve("../outside/x.bt");
  EXPECT_NE(why.find("resolves outside the output directory"), std::string::npos) << why;
  EXPECT_EQ(resolved_, "");
  EXPECT_NE(resolve("../../../../../../../root/.ssh/authorized_keys"), "");
  EXPECT_NE(resolve((outside_ / "x.bt").string()).find("outside"), std::string::npos);
  EXPECT_NE(resolve("/etc/passwd"), "");
  EXPECT_NE(resolve("/"), "");
  // A symlink inside that leads out, as a directory and as the file itself.
  fs::create_directory_symlink(outside_, inside_ / "escape");
  why = resolve("escape/map.bt");
  EXPECT_NE(why.find("outside"), std::string::npos) << why;
  std::ofstream(outside_ / "target") << "keep";
  fs::create_symlink(outside_ / "target", inside_ / "file_link.bt");
  EXPECT_NE(resolve("file_link.bt"), "");
  // A dangling symlink that would create a file outside.
  fs::create_symlink(outside_ / "new_dir", inside_ / "dangling");
  why = resolve("dangling/map.bt");
  EXPECT_NE(why.find("leads nowhere"), std::string::npos) << why;
  EXPECT_NE(resolve("dangling"), "");
  // '..' below a directory that does not exist, the directory itself, control characters, nothing.
  EXPECT_NE(resolve("missing/../../outside/x.bt"), "");
  EXPECT_NE(resolve("."), "");
  EXPECT_NE(resolve("map\n.bt"), "");
  EXPECT_NE(resolve(""), "");
  EXPECT_NE(resolveInsideDirectory("", "map.bt", resolved_), "");
  EXPECT_NE(resolveInsideDirectory((dir_ / "no_such_dir").string(), "map.bt", resolved_), "");
  EXPECT_EQ(resolved_, "");
}

TEST(ControlCharacters, AreRemovedAndOtherTextKept) {
  EXPECT_EQ(withoutControlCharacters("odom\nssh-ed25519 AAAA attacker\n"), "odomssh-ed25519 AAAA attacker");
  EXPECT_EQ(withoutControlCharacters(std::string("a\0b\r\tc\x1b[2J\x7f", 11)), "abc[2J");
  EXPECT_EQ(withoutControlCharacters("x\xc2\x85y"), "xy");                    // NEL
  EXPECT_EQ(withoutControlCharacters("x\xe2\x80\xa8y\xe2\x80\xa9z"), "xyz");  // line / paragraph separator
  EXPECT_EQ(withoutControlCharacters("caf\xc3\xa9 \xe2\x86\x92 camera_rgb_optical_frame"),
            "caf\xc3\xa9 \xe2\x86\x92 camera_rgb_optical_frame");
  EXPECT_EQ(withoutControlCharacters("\xc2"), "\xc2");  // a cut sequence is not a control
  EXPECT_EQ(withoutControlCharacters(""), "");
}
