#include "kobuki_bridge/odometry.h"

#include <cmath>

namespace kobuki_bridge {
double normalizeAngle(double angle) {
  if (!std::isfinite(angle)) return 0.0;
  angle = std::remainder(angle, 2.0 * M_PI);  // [-pi, pi]
  return angle <= -M_PI ? angle + 2.0 * M_PI : angle;
}

DiffDriveOdometry::DiffDriveOdometry(const OdometryConfig& config) : config_(config) {}

double DiffDriveOdometry::metresPerTick() const {
  return 2.0 * M_PI * config_.wheel_radius / config_.ticks_per_wheel_revolution;
}

void DiffDriveOdometry::resynchronise() {
  referenced_ = false;
  consecutive_rejections_ = 0;
  twist_ = Twist2D();
}

void DiffDriveOdometry::reset(const Pose2D& pose) {
  pose_ = pose;
  pose_.theta = normalizeAngle(pose.theta);
  heading_ = pose_.theta;
  resynchronise();
}

DiffDriveOdometry::Result DiffDriveOdometry::update(const OdometrySample& sample) {
  if (!referenced_) {
    last_ = sample;
    referenced_ = true;
    consecutive_rejections_ = 0;
    twist_ = Twist2D();
    return Result::Referenced;
  }

  const double dt = wrappedDelta(sample.timestamp, last_.timestamp) / 1000.0;  // [s]
  const double metres_per_tick = metresPerTick();
  const double d_left = wrappedDelta(sample.left_encoder, last_.left_encoder) * metres_per_tick;
  const double d_right = wrappedDelta(sample.right_encoder, last_.right_encoder) * metres_per_tick;
  const bool use_gyro = config_.heading_source == HeadingSource::Gyro && sample.has_gyro && last_.has_gyro;
  const double d_theta =
      use_gyro ? normalizeAngle(sample.gyro_angle - last_.gyro_angle) : (d_right - d_left) / config_.wheel_base;

  if (dt > config_.max_sample_gap) {
    // Too long without data (link loss or a rebooted base): the counters cannot be trusted.
    last_ = sample;
    consecutive_rejections_ = 0;
    twist_ = Twist2D();
    return Result::Referenced;
  }

  const bool moved = d_left != 0.0 || d_right != 0.0 || d_theta != 0.0;
  const double limit_dt = dt > 0.0 ? dt : 0.0;
  const bool plausible = dt >= 0.0 && (dt > 0.0 || !moved) &&
                         std::fabs(d_left) <= config_.max_plausible_wheel_speed * limit_dt &&
                         std::fabs(d_right) <= config_.max_plausible_wheel_speed * limit_dt &&
                         std::fabs(d_theta) <= config_.max_plausible_angular_speed * limit_dt;
  if (!plausible) {
    ++rejected_total_;
    if (++consecutive_rejections_ > config_.max_consecutive_rejections) {
      // The reference itself was probably the bad one: start over from this sample.
      last_ = sample;
      consecutive_rejections_ = 0;
      twist_ = Twist2D();
      return Result::Referenced;
    }
    return Result::Rejected;
  }
  consecutive_rejections_ = 0;

  const double ds = (d_left + d_right) / 2.0;
  const double mid_heading = heading_ + d_theta / 2.0;
  pose_.x += ds * std::cos(mid_heading);
  pose_.y += ds * std::sin(mid_heading);
  heading_ += d_theta;
  pose_.theta = normalizeAngle(heading_);
  elapsed_ += dt;
  travelled_ += std::fabs(ds);
  if (dt > 0.0) {
    twist_.linear = ds / dt;
    twist_.angular = use_gyro ? sample.gyro_rate : d_theta / dt;
  }
  last_ = sample;
  return Result::Updated;
}
}  // namespace kobuki_bridge
