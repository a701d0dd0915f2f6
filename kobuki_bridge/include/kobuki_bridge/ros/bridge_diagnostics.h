// The KobukiBridge nodelet's diagnostics (Link, Battery, Watchdog, Firmware, Safety, Motion, Parameters): each a
// function of the driver and the link's state, so the nodelet only registers them.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include <diagnostic_updater/DiagnosticStatusWrapper.h>

#include "kobuki_bridge/ros/conversions.h"
#include "kobuki_bridge/kobuki_driver.h"
#include "kobuki_bridge/packet_finder.h"

namespace kobuki_bridge {
/// What the I/O thread knows of the serial link (written by it, read by the diagnostics, under one lock).
struct LinkState {
  bool port_open = false;
  std::string error = "not opened yet";
  std::optional<std::chrono::steady_clock::time_point> last_valid_packet;
  std::chrono::steady_clock::time_point connected_at;
  uint64_t reconnects = 0;
  uint64_t bad_payloads = 0;
  protocol::PacketFinder::Statistics finder;
  double battery_voltage = -1.0;  ///< [V]; < 0: no reading yet
  uint8_t charger = 0;
  std::string last_motion_result;
};

namespace diagnostics {
using Status = diagnostic_updater::DiagnosticStatusWrapper;
void link(const LinkState& link, const KobukiDriver& driver, const std::string& port, double link_timeout, Status& s);
void battery(const LinkState& link, const convert::BatteryThresholds& thresholds, Status& s);
void watchdog(const KobukiDriver& driver, double cmd_vel_timeout, double now, Status& s);
void firmware(const KobukiDriver& driver, Status& s);
void safety(const KobukiDriver& driver, Status& s);
void motion(const LinkState& link, const KobukiDriver& driver, Status& s);
void parameters(const KobukiDriver& driver, Status& s);
}  // namespace diagnostics
}  // namespace kobuki_bridge
