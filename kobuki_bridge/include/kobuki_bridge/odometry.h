// Differential-drive odometry from the Kobuki's wrapping encoder counters, firmware clock and gyro.
#pragma once

#include <cstdint>

#include "kobuki_bridge/constants.h"

namespace kobuki_bridge {
/// Planar pose: position [m], heading [rad] in (-pi, pi].
struct Pose2D {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
};

/// Planar body velocity: forward [m/s], counter-clockwise [rad/s].
struct Twist2D {
  double linear = 0.0;
  double angular = 0.0;
};

/// Wraps an angle [rad] into (-pi, pi].
double normalizeAngle(double angle);

/// Signed difference now - before of two wrapping u16 counters (encoder ticks [ticks] or
/// firmware timestamps [ms]); correct while the true difference is within +-32767.
inline int16_t wrappedDelta(uint16_t now, uint16_t before) {
  return static_cast<int16_t>(static_cast<uint16_t>(now - before));
}

enum class HeadingSource {
  Gyro,     ///< heading = inertial angle minus its first reading (far better on the real base)
  Encoder,  ///< heading from the wheel tick difference
};

struct OdometryConfig {
  double wheel_base = kWheelBase;                                ///< [m]
  double wheel_radius = kWheelRadius;                            ///< [m]
  double ticks_per_wheel_revolution = kTicksPerWheelRevolution;  ///< [ticks]
  HeadingSource heading_source = HeadingSource::Gyro;
  /// A sample implying a faster wheel is rejected as corrupt [m/s].
  double max_plausible_wheel_speed = 1.5;
  /// A sample implying a faster turn (gyro) is rejected as corrupt [rad/s].
  double max_plausible_angular_speed = 6.0;
  /// A gap in firmware time longer than this re-references instead of integrating [s].
  double max_sample_gap = 1.0;
  /// After this many rejected samples in a row the next one becomes the new reference [-].
  int max_consecutive_rejections = 3;
};

/// One feedback sample: basic sensors plus, when the packet had it, the inertial sub-payload.
struct OdometrySample {
  uint16_t timestamp = 0;      ///< firmware clock [ms]
  uint16_t left_encoder = 0;   ///< [ticks]
  uint16_t right_encoder = 0;  ///< [ticks]
  bool has_gyro = false;
  double gyro_angle = 0.0;  ///< firmware heading [rad]
  double gyro_rate = 0.0;   ///< yaw rate [rad/s]
};

/// Integrates samples into a pose. Not thread-safe; copyable.
class DiffDriveOdometry {
 public:
  enum class Result {
    Referenced,  ///< sample taken as the new reference, no motion integrated
    Updated,     ///< motion integrated
    Rejected,    ///< implausible sample ignored (reference unchanged)
  };

  explicit DiffDriveOdometry(const OdometryConfig& config = OdometryConfig());

  Result update(const OdometrySample& sample);

  /// The next sample becomes the reference; the pose is kept (used after a reconnect, so odometry
  /// stays continuous even if the base rebooted and its counters restarted).
  void resynchronise();
  /// Sets the pose [m, rad] and re-references.
  void reset(const Pose2D& pose = Pose2D());

  const Pose2D& pose() const { return pose_; }
  const Twist2D& twist() const { return twist_; }
  /// Heading without wrapping, so full turns can be counted [rad].
  double unwrappedHeading() const { return heading_; }
  /// Firmware time integrated over accepted samples [s].
  double elapsed() const { return elapsed_; }
  /// Distance travelled by the base centre, summed as absolute values [m].
  double travelled() const { return travelled_; }
  uint64_t rejectedSamples() const { return rejected_total_; }
  const OdometryConfig& config() const { return config_; }
  double metresPerTick() const;

 private:
  OdometryConfig config_;
  bool referenced_ = false;
  OdometrySample last_;
  Pose2D pose_;
  Twist2D twist_;
  double heading_ = 0.0;
  double elapsed_ = 0.0;
  double travelled_ = 0.0;
  int consecutive_rejections_ = 0;
  uint64_t rejected_total_ = 0;
};
}  // namespace kobuki_bridge
