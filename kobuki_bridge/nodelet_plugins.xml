<library path="lib/libkobuki_bridge_nodelets">
  <class name="kobuki_bridge/KobukiBridge" type="kobuki_bridge::KobukiBridgeNodelet" base_class_type="nodelet::Nodelet">
    <description>
      Kobuki base bridge: serial protocol, odometry with gyro heading, TF, IMU, sensors, diagnostics,
      cmd_vel with watchdog, motion commands (action "motion"), reconnect after unplug.
    </description>
  </class>
</library>
