<!-- The simulator on a pseudo-terminal and the bridge connected to it. -->
<launch>
  <arg name="device" default="/tmp/$(anon kobuki_sim)"/>
  <arg name="time_scale" default="1.0"/>
  <arg name="use_sim_time" default="false"/>
  <param name="/use_sim_time" value="$(arg use_sim_time)"/>

  <node pkg="kobuki_bridge" type="kobuki_sim" name="kobuki_sim" output="screen">
    <param name="device" value="$(arg device)"/>
    <param name="time_scale" value="$(arg time_scale)"/>
    <param name="publish_clock" value="$(arg use_sim_time)"/>
  </node>
  <include file="$(find kobuki_bridge)/launch/kobuki_bridge.launch">
    <arg name="port" value="$(arg device)"/>
  </include>
</launch>
