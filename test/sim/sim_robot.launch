<!-- A simulated TurtleBot run: robot.launch with the stand-in Kinect serving a rendered scenario (once, no loop)
     and the Kobuki bridge (base:=true) on kobuki_sim, which follows the scenario's base trajectory in step with the
     frames (sim_recorder.py tells it when frame 0 was); the recorder saves the trajectories and ends the run.
       roslaunch test/sim/sim_robot.launch dataset:=DIR out:=DIR      (DIR from render_scenario.py)
     test/sim/run_experiments.py runs this for every scenario and evaluates. -->
<launch>
  <arg name="dataset"/>                            <!-- rendered scenario (render_scenario.py) -->
  <arg name="out"/>                                <!-- recordings go here -->
  <arg name="config" default="default"/>           <!-- VO configuration -->
  <arg name="map" default="true"/>
  <arg name="device" default="$(arg out)/kobuki_pty"/>  <!-- the simulator's pseudo-terminal link (out must exist) -->
  <arg name="seed" default="1"/>                   <!-- the simulated base's noise seed -->

  <include file="$(find kinect_vo_bringup)/launch/robot.launch">
    <arg name="base" value="true"/>
    <arg name="port" value="$(arg device)"/>
    <arg name="standin" value="$(arg dataset)"/>
    <arg name="standin_loop" value="false"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="map" value="$(arg map)"/>
  </include>

  <node pkg="kobuki_bridge" type="kobuki_sim" name="kobuki_sim" output="screen">
    <param name="device" value="$(arg device)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="script" value="$(arg dataset)/base_script.txt"/>
  </node>

  <node pkg="kinect_vo_bringup" type="sim_recorder.py" name="sim_recorder" output="screen" required="true">
    <param name="dataset" value="$(arg dataset)"/>
    <param name="out" value="$(arg out)"/>
  </node>
</launch>
