<!-- Keyboard teleop in its own terminal window (needs xterm); or: rosrun kobuki_bridge kobuki_teleop_key -->
<launch>
  <node pkg="kobuki_bridge" type="kobuki_teleop_key" name="kobuki_teleop_key" launch-prefix="xterm -e" output="screen"/>
</launch>
