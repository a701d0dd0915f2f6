<!-- The Kobuki bridge in its own nodelet manager (or an existing one via manager:=...). -->
<launch>
  <arg name="port" default="/dev/kobuki"/>
  <arg name="manager" default="kobuki_manager"/>
  <arg name="standalone_manager" default="true"/>
  <arg name="config" default="$(find kobuki_bridge)/config/kobuki_bridge.yaml"/>

  <node if="$(arg standalone_manager)" pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen"/>
  <node pkg="nodelet" type="nodelet" name="kobuki_bridge" args="load kobuki_bridge/KobukiBridge $(arg manager)"
        output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <param name="port" value="$(arg port)"/>
  </node>
</launch>
