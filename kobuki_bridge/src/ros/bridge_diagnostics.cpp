#include "kobuki_bridge/ros/bridge_diagnostics.h"

namespace kobuki_bridge {
namespace diagnostics {
void link(const LinkState& link, const KobukiDriver& driver, const std::string& port, double link_timeout,
          Status& stat) {
  const double age =
      link.last_valid_packet
          ? std::chrono::duration<double>(std::chrono::steady_clock::now() - *link.last_valid_packet).count()
          : -1.0;
  if (!link.port_open)
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "not connected: %s", link.error.c_str());
  else if (age < 0.0 || age > link_timeout)
    stat.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "port open but no valid packets");
  else
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "alive");
  stat.add("Port", port);
  stat.add("Last valid packet age [s]", age);
  stat.add("Valid packets", link.finder.packets);
  stat.add("Checksum errors", link.finder.checksum_errors);
  stat.add("Malformed packets", link.finder.malformed_packets);
  stat.add("Discarded bytes", link.finder.discarded_bytes);
  stat.add("Unparseable payloads", link.bad_payloads);
  stat.add("Reconnects", link.reconnects);
  stat.add("Rejected odometry samples", driver.odometry().rejectedSamples());
}

void battery(const LinkState& link, const convert::BatteryThresholds& thresholds, Status& stat) {
  if (link.battery_voltage < 0.0) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no data");
    return;
  }
  if (link.battery_voltage < thresholds.dangerous)
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "dangerously low: %.1f V", link.battery_voltage);
  else if (link.battery_voltage < thresholds.low)
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "low: %.1f V", link.battery_voltage);
  else
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "%.1f V", link.battery_voltage);
  stat.add("Voltage [V]", link.battery_voltage);
  stat.add("Charger state", static_cast<int>(link.charger));
}

void watchdog(const KobukiDriver& driver, double cmd_vel_timeout, double now, Status& stat) {
  if (driver.motionRunning())
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "motion command running");
  else if (driver.watchdogTripped(now))
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "base stopped: no cmd_vel for more than %.2f s",
                  cmd_vel_timeout);
  else if (driver.lastCommandSource() == CommandSource::Velocity)
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "cmd_vel arriving");
  else
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "idle");
  stat.add("Timeout [s]", cmd_vel_timeout);
  stat.add("Trips", driver.watchdogTrips());
}

void firmware(const KobukiDriver& driver, Status& stat) {
  const std::string fw = driver.firmwareVersion() ? driver.firmwareVersion()->toString() : "unknown";
  const std::string hw = driver.hardwareVersion() ? driver.hardwareVersion()->toString() : "unknown";
  switch (driver.firmwareState()) {
    case FirmwareState::Accepted:
      stat.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "firmware %s", fw.c_str());
      break;
    case FirmwareState::Refused:
      stat.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "unsupported firmware %s (major version must be 1)",
                    fw.c_str());
      break;
    case FirmwareState::Unknown:
      stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "firmware version not reported yet");
      break;
  }
  stat.add("Firmware", fw);
  stat.add("Hardware", hw);
  stat.add("Unique id", driver.uniqueId() ? driver.uniqueId()->toString() : std::string("unknown"));
}

void safety(const KobukiDriver& driver, Status& stat) {
  const Hazards& h = driver.hazards();
  if (h.any())
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::WARN, "base held: %s", h.describe().c_str());
  else
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "clear");
  stat.add("Bumper", h.bumper);
  stat.add("Cliff", h.cliff);
  stat.add("Wheel drop", h.wheel_drop);
}

void motion(const LinkState& link, const KobukiDriver& driver, Status& stat) {
  if (driver.motionRunning())
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::OK, "running, %.3f to go", driver.motionRemaining());
  else
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "idle");
  stat.add("Last result", link.last_motion_result);
  stat.add("Block reason", driver.blockReason());
}

void parameters(const KobukiDriver& driver, Status& stat) {
  if (driver.configError().empty())
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "limits valid");
  else
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "parameters refused, base held still: %s",
                  driver.configError().c_str());
}
}  // namespace diagnostics
}  // namespace kobuki_bridge
