<!-- The same run as paper_launch.yaml, for `ros2 launch`: lockstep, the embedded paper gimbal
     config, 20 s. The executables must be installed as package eots_nodes (see nodes/README.md);
     `eots launch` needs none of this. Args: duration_s, config_file, summary_path. -->
<launch>
  <arg name="duration_s" default="20.0"/>
  <arg name="config_file" default=""/>
  <arg name="summary_path" default="/tmp/eots_summary.json"/>
  <node pkg="eots_nodes" exec="los_analyzer" name="los_analyzer" output="screen">
    <param name="use_sim_time" value="true"/>
    <param name="config_file" value="$(var config_file)"/>
    <param name="duration_s" value="$(var duration_s)"/>
    <param name="summary_path" value="$(var summary_path)"/>
  </node>
  <node pkg="eots_nodes" exec="stabilization_controller" name="stabilization_controller" output="screen">
    <param name="use_sim_time" value="true"/>
    <param name="config_file" value="$(var config_file)"/>
  </node>
  <node pkg="eots_nodes" exec="gimbal_plant" name="gimbal_plant" output="screen">
    <param name="use_sim_time" value="true"/>
    <param name="config_file" value="$(var config_file)"/>
    <param name="lockstep" value="true"/>
    <param name="duration_s" value="$(var duration_s)"/>
  </node>
  <node pkg="eots_nodes" exec="disturbance_source" name="disturbance_source" output="screen">
    <param name="use_sim_time" value="true"/>
    <param name="config_file" value="$(var config_file)"/>
    <param name="mode" value="synth"/>
  </node>
  <node pkg="eots_nodes" exec="recorder" name="recorder" output="screen">
    <param name="path" value="bags/ros2_launch_run.mcap"/>
  </node>
</launch>
