<!-- The twin of paper_launch.yaml for `ros2 launch` (Jazzy launch XML): the same nodes with the
     same parameters, in lockstep on paper.yaml (beside this file) for 20 simulated seconds, so the
     LOS summary equals that of `eots simulate` over 20 s. The run ends when the analyzer has written
     its summary. The executables must be installed as package eots_nodes (see nodes/README.md);
     `eots launch` needs none of this.
     Args: duration_s, config_file (config_file:='' is the embedded paper config), summary_path,
     bag_path. tests/python/test_launch_xml.py checks this file against
     what `eots launch` would start for paper_launch.yaml (see launch_configs/README.md). -->
<launch>
  <arg name="duration_s" default="20.0" description="simulated seconds"/>
  <arg name="config_file" default="$(dirname)/paper.yaml" description="gimbal config YAML"/>
  <arg name="summary_path" default="/tmp/eots_summary.json" description="the analyzer's run summary"/>
  <arg name="bag_path" default="bags/ros2_launch_run.mcap" description="the recorder's MCAP file"/>
  <node pkg="eots_nodes" exec="recorder" name="recorder" output="screen">
    <param name="use_sim_time" value="true"/>
    <param name="topics" value="[/disturbance/imu, /disturbance/imu_batch, /gimbal/gyro, /gimbal/joint_states, /gimbal/effort_command, /gimbal/los_error, /los/statistics, /los/psd]"/>
    <param name="path" value="$(var bag_path)"/>
  </node>
  <node pkg="eots_nodes" exec="los_analyzer" name="los_analyzer" output="screen" on_exit="shutdown">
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
</launch>
