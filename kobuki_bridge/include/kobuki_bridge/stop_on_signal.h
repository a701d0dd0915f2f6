// A stop written to the base from a SIGTERM handler. SIGTERM (roslaunch's second step, systemd, kill) ends
// the process without unloading the nodelet, so the destructor's stop would never be written; the handler
// writes it itself: write() is async-signal-safe, the bytes are fixed, and the descriptor is armed only while
// the port is open. (SIGINT needs none of this: roscpp turns it into a shutdown that unloads the nodelet.)
// ROS-free; process-wide (one base per process).
#pragma once

#include <cstdint>
#include <vector>

namespace kobuki_bridge {
namespace stop_on_signal {
/// Installs the SIGTERM handler once per process; `stop` is the packet it writes (at most 16 bytes kept), twice,
/// 5 ms apart (a command the I/O thread was already writing cannot be the last). Then the handler restores the
/// previous disposition and raises the signal again.
void install(const std::vector<uint8_t>& stop);

/// The open port's descriptor the handler writes to; -1: none (the port is closed).
void arm(int fd);
void disarm();

/// True once the handler has run: from then on only stops may be written, so no command built before the
/// signal can follow the handler's stop onto the wire.
bool terminating();
}  // namespace stop_on_signal
}  // namespace kobuki_bridge
