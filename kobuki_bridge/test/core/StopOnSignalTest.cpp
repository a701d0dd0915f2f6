#include <csignal>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "kobuki_bridge/kobuki_driver.h"
#include "kobuki_bridge/stop_on_signal.h"

namespace kobuki_bridge {
namespace {
// In a child process (the handler is process-wide): install, arm a pipe as the "port", take a SIGTERM. The
// parent reads what reached the pipe and how the child ended.
std::vector<uint8_t> bytesWrittenOnSigterm(bool arm, int& how_it_ended) {
  int pipe_fds[2];
  EXPECT_EQ(pipe(pipe_fds), 0);
  const pid_t child = fork();
  if (child == 0) {
    close(pipe_fds[0]);
    stop_on_signal::install(KobukiDriver::stopPacket());
    if (arm) stop_on_signal::arm(pipe_fds[1]);
    raise(SIGTERM);
    _exit(0);  // not reached: the handler re-raises with the default action
  }
  close(pipe_fds[1]);
  std::vector<uint8_t> bytes;
  uint8_t buffer[64];
  ssize_t n = 0;
  while ((n = read(pipe_fds[0], buffer, sizeof(buffer))) > 0) bytes.insert(bytes.end(), buffer, buffer + n);
  close(pipe_fds[0]);
  int status = 0;
  waitpid(child, &status, 0);
  how_it_ended = status;
  return bytes;
}

TEST(StopOnSignal, SigtermWritesTheStopTwiceThenEndsTheProcessBySigterm) {
  int status = 0;
  const std::vector<uint8_t> bytes = bytesWrittenOnSigterm(true, status);
  const std::vector<uint8_t> stop = KobukiDriver::stopPacket();
  std::vector<uint8_t> twice = stop;
  twice.insert(twice.end(), stop.begin(), stop.end());
  EXPECT_EQ(bytes, twice);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGTERM);
}

TEST(StopOnSignal, NothingIsWrittenWhileThePortIsClosed) {
  int status = 0;
  EXPECT_TRUE(bytesWrittenOnSigterm(false, status).empty());
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGTERM);
}

TEST(StopOnSignal, NotTerminatingUntilTheSignal) { EXPECT_FALSE(stop_on_signal::terminating()); }
}  // namespace
}  // namespace kobuki_bridge
