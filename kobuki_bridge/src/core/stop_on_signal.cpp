#include "kobuki_bridge/stop_on_signal.h"

#include <algorithm>
#include <atomic>
#include <csignal>
#include <ctime>

#include <unistd.h>

namespace kobuki_bridge {
namespace stop_on_signal {
namespace {
std::atomic<int> g_stop_fd{-1};
std::atomic<bool> g_terminating{false};
uint8_t g_stop_packet[16];
std::size_t g_stop_packet_size = 0;
struct sigaction g_previous_sigterm;

void writeStopAndTerminate(int signal) {
  g_terminating = true;
  const int fd = g_stop_fd.load();
  if (fd >= 0 && g_stop_packet_size > 0) {
    const ssize_t written = ::write(fd, g_stop_packet, g_stop_packet_size);
    (void)written;  // nothing more can be done from here
    // The I/O thread may have checked terminating() just before the flag was set and be writing a command it
    // had built: a second stop after it has had 5 ms to finish makes the stop the last word on the wire.
    // (nanosleep and write are async-signal-safe.)
    const timespec pause{0, 5 * 1000 * 1000};
    nanosleep(&pause, nullptr);
    const ssize_t again = ::write(fd, g_stop_packet, g_stop_packet_size);
    (void)again;
  }
  // Then whatever would have happened without us.
  sigaction(signal, &g_previous_sigterm, nullptr);
  raise(signal);
}
}  // namespace

void install(const std::vector<uint8_t>& stop) {
  static bool installed = false;
  if (installed) return;
  installed = true;
  g_stop_packet_size = std::min(stop.size(), sizeof(g_stop_packet));
  std::copy(stop.begin(), stop.begin() + g_stop_packet_size, g_stop_packet);
  struct sigaction action = {};
  action.sa_handler = writeStopAndTerminate;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;
  sigaction(SIGTERM, &action, &g_previous_sigterm);
}

void arm(int fd) { g_stop_fd = fd; }
void disarm() { g_stop_fd = -1; }
bool terminating() { return g_terminating; }
}  // namespace stop_on_signal
}  // namespace kobuki_bridge
