# Parameters of the kobuki_bridge/KobukiBridge nodelet (private namespace). Every value below is
# the default. Format: name: default   # type, unit: meaning
#
# Topics (relative, so namespaces and remaps work): publishes odom (nav_msgs/Odometry),
# odom_encoder (only with publish_encoder_odom), imu/data and imu/data_raw (sensor_msgs/Imu,
# REP-145), sensors/state (kobuki_bridge/SensorState: bumper, cliff, wheel drop, buttons, ...),
# sensors/battery (sensor_msgs/BatteryState, 1 Hz), /diagnostics, TF odom_frame -> base_frame;
# subscribes cmd_vel (geometry_msgs/Twist); action server motion (kobuki_bridge/Motion).
#
# Safety (issue 12):
# - Limits are checked at load. A negative, zero or non-finite limit, or one beyond the base (0.7 m/s at a
#   wheel), is REFUSED: the bridge logs an ERROR naming every bad parameter, keeps publishing odometry,
#   sensors and diagnostics ("Parameters" ERROR), but never drives: every command sent is a stop, cmd_vel
#   and motion goals are refused with the reason. Fix the value and restart the bridge. (Link timeouts and
#   battery thresholds do not move the base: bad ones fall back to their defaults with a warning.)
# - Every timeout (cmd_vel watchdog, sensor_timeout, link) runs on the host's steady clock, never on ROS
#   time: a clock step, a restarted simulation or a looping bag cannot disable them.
# - No wheel ever exceeds the limit of the command's source: cmd_vel/max_linear_speed for cmd_vel (a
#   faster request is scaled down along the same curve), motion/max_linear_speed for the motion commands
#   (the heading correction takes its share from the forward speed).
# - A stop is sent right after the port opens, before it is closed (disconnect, shutdown) and from a
#   SIGTERM handler; the firmware keeps driving at the last command it received otherwise.

port: /dev/kobuki                # string: serial device (the udev rule creates /dev/kobuki); 115200 8N1 raw
odom_frame: odom                 # string: frame of the odometry pose
base_frame: base_footprint       # string: child frame of the odometry (the base owns odom -> base_footprint)
imu_frame: base_link             # string: frame of the IMU messages (the gyro is fixed in the base)
publish_tf: true                 # bool: broadcast odom_frame -> base_frame
publish_encoder_odom: false      # bool: also publish encoder-heading odometry on odom_encoder (comparison)

odometry:
  heading_source: gyro           # string, "gyro" | "encoder": heading of odom (gyro is far better on the real base)
  max_plausible_wheel_speed: 1.5 # double, m/s: a sample implying a faster wheel is dropped as corrupt
  max_plausible_angular_speed: 6.0  # double, rad/s: a sample implying a faster turn (gyro) is dropped as corrupt
  max_sample_gap: 1.0            # double, s: a longer gap in firmware time re-references instead of integrating

robot:
  wheel_base: 0.230              # double, m: distance between the wheels
  wheel_radius: 0.035            # double, m
  ticks_per_wheel_revolution: 2578.33  # double, ticks: 52 per motor revolution * 49.583 gear

sensor_timeout: 0.2              # double, s, (0, cmd_vel/timeout]: without a basic-sensors sub-payload whose firmware
                                 #   timestamp moved for this long, hazards and odometry are stale: the base is stopped
                                 #   and a running motion command aborts

cmd_vel:
  timeout: 0.6                   # double, s, (0, 5]: watchdog; the base stops when no cmd_vel came for this long
  max_linear_speed: 0.7          # double, m/s, (0, 0.7]: cmd_vel is clamped to this, and so is each wheel (hardware limit 0.7)
  max_angular_speed: 1.9         # double, rad/s, (0, 2*0.7/wheel_base]: cmd_vel is clamped to this (gyro reliable below 110 deg/s = 1.92)

motion:                          # the motion commands (action "motion"): P controller on position, gyro heading;
                                 # every value finite and > 0 unless said otherwise, else refused
  max_linear_speed: 0.4          # double, m/s, (0, 0.7]: thesis limit (wheel slip above); no wheel exceeds it
  max_angular_speed: 1.5708      # double, rad/s: thesis limit 0.5*pi
  linear_acceleration: 0.5       # double, m/s^2: start ramp
  angular_acceleration: 2.0      # double, rad/s^2: start ramp
  linear_gain: 1.5               # double, 1/s: P gain on the remaining distance
  angular_gain: 2.0              # double, 1/s: P gain on the remaining angle
  heading_gain: 3.0              # double, 1/s: P gain holding the start heading while driving straight
  max_heading_correction: 0.3    # double, rad/s, >= 0, * wheel_base/2 < max_linear_speed: limit of that correction
  min_linear_speed: 0.02         # double, m/s: floor of the P output so the goal is reached
  min_angular_speed: 0.1         # double, rad/s: floor of the P output so the goal is reached
  distance_tolerance: 0.003      # double, m: done when this close
  angle_tolerance: 0.0035        # double, rad: done when this close (0.2 deg)
  timeout_factor: 3.0            # double, -: abort after factor * nominal duration + margin
  timeout_margin: 5.0            # double, s, >= 0
  max_distance: 5.0              # double, m: straight goals longer than this are refused
  max_angle: 12.5664             # double, rad: rotation goals larger than this (two turns, 4 pi) are refused
  max_overshoot_distance: 0.1    # double, m: a straight goal aborts once the base is this much farther from its start
                                 #   (in any direction) than the goal asked for
  max_overshoot_angle: 0.35      # double, rad: a rotation aborts once it turned this much more than asked for

link:
  timeout: 0.1                   # double, s: the link counts as alive while valid packets came within this
  reconnect_timeout: 1.0         # double, s: no valid packet for this long -> close and reopen the port
  retry_period: 0.5              # double, s: time between open attempts while the device is missing

covariance:                      # diagonal covariances of odom and imu/data
  pose_xy: 0.001                 # double, m^2
  pose_yaw: 0.001                # double, rad^2
  twist_linear: 0.001            # double, (m/s)^2
  twist_angular: 0.001           # double, (rad/s)^2

battery:
  full_voltage: 16.5             # double, V: 100 %
  low_voltage: 14.0              # double, V: diagnostics warn below
  dangerous_voltage: 13.2        # double, V: 0 %, diagnostics error below

diagnostic_period: 1.0           # double, s: diagnostic_updater publishing period
