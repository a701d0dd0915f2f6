<!-- The Kobuki bridge in a process of its own (`nodelet standalone`), respawned if it dies. It never shares a
     nodelet manager: a crash of the Kinect driver, the visual odometry or the map server must not take the base
     with it, since the firmware keeps driving at the last command it received. On every (re)start the bridge
     sends a stop first; the command watchdog stops the base 0.6 s after the last cmd_vel. -->
<launch>
  <arg name="port" default="/dev/kobuki"/>
  <arg name="config" default="$(find kobuki_bridge)/config/kobuki_bridge.yaml"/>
  <arg name="respawn" default="true"/>
  <arg name="respawn_delay" default="0.2"/>   <!-- [s] before a dead bridge is started again: after a SIGKILL the base keeps its last command until the new bridge stops it, so short -->

  <node pkg="nodelet" type="nodelet" name="kobuki_bridge" args="standalone kobuki_bridge/KobukiBridge"
        respawn="$(arg respawn)" respawn_delay="$(arg respawn_delay)" output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <param name="port" value="$(arg port)"/>
  </node>
</launch>
