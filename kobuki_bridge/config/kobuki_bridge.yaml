# Parameters of the kobuki_bridge/KobukiBridge nodelet (private namespace). Every value below is
# the default. Format: name: default   # type, unit: meaning
#
# Topics (relative, so namespaces and remaps work): publishes odom (nav_msgs/Odometry),
# odom_encoder (only with publish_encoder_odom), imu/data and imu/data_raw (sensor_msgs/Imu,
# REP-145), sensors/state (kobuki_bridge/SensorState: bumper, cliff, wheel drop, buttons, ...),
# sensors/battery (sensor_msgs/BatteryState, 1 Hz), /diagnostics, TF odom_frame -> base_frame;
# subscribes cmd_vel (geometry_msgs/Twist); action server motion (kobuki_bridge/Motion).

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

cmd_vel:
  timeout: 0.6                   # double, s: watchdog; the base stops when no cmd_vel came for this long
  max_linear_speed: 0.7          # double, m/s: cmd_vel is clamped to this (hardware limit 0.7)
  max_angular_speed: 1.9         # double, rad/s: cmd_vel is clamped to this (gyro reliable below 110 deg/s = 1.92)

motion:                          # the motion commands (action "motion"): P controller on position, gyro heading
  max_linear_speed: 0.4          # double, m/s: thesis limit (wheel slip above)
  max_angular_speed: 1.5708      # double, rad/s: thesis limit 0.5*pi
  linear_acceleration: 0.5       # double, m/s^2: start ramp
  angular_acceleration: 2.0      # double, rad/s^2: start ramp
  linear_gain: 1.5               # double, 1/s: P gain on the remaining distance
  angular_gain: 2.0              # double, 1/s: P gain on the remaining angle
  heading_gain: 3.0              # double, 1/s: P gain holding the start heading while driving straight
  max_heading_correction: 0.3    # double, rad/s: limit of that correction
  min_linear_speed: 0.02         # double, m/s: floor of the P output so the goal is reached
  min_angular_speed: 0.1         # double, rad/s: floor of the P output so the goal is reached
  distance_tolerance: 0.003      # double, m: done when this close
  angle_tolerance: 0.0035        # double, rad: done when this close (0.2 deg)
  timeout_factor: 3.0            # double, -: abort after factor * nominal duration + margin
  timeout_margin: 5.0            # double, s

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
