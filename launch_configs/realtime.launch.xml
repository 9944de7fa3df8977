<!-- The twin of realtime_launch.yaml for `ros2 launch` (Jazzy launch XML): the same nodes with
     the same parameters; the plant at 1 kHz on the wall clock, paper.yaml (beside this file),
     15 s, the standardized disturbance synthesized. Next to a drone stack, relay its rates instead:
       ros2 launch eots_nodes realtime.launch.xml mode:=relay duration_s:=0
     relays PX4's /fmu/out/vehicle_angular_velocity until Ctrl-C (input_type:=imu
     input_topic:=/your/imu relays any sensor_msgs/Imu). The run ends when the analyzer stops.
     The executables must be installed as package eots_nodes (see nodes/README.md).
     tests/python/test_launch_xml.py checks this file against
     what `eots launch` would start for realtime_launch.yaml (see launch_configs/README.md). -->
<launch>
  <arg name="duration_s" default="15.0" description="wall-clock seconds (0: until stopped)"/>
  <arg name="config_file" default="$(dirname)/paper.yaml" description="gimbal config YAML"/>
  <arg name="mode" default="synth" description="synth: the config's disturbance profile; relay: a drone stack's rates from input_topic">
    <choice value="synth"/>
    <choice value="relay"/>
  </arg>
  <arg name="input_type" default="px4" description="relay: px4 (VehicleAngularVelocity) or imu (sensor_msgs/Imu)">
    <choice value="px4"/>
    <choice value="imu"/>
  </arg>
  <arg name="input_topic" default="/fmu/out/vehicle_angular_velocity" description="relay: topic to relay"/>
  <arg name="summary_path" default="/tmp/eots_realtime_summary.json" description="the analyzer's run summary"/>
  <arg name="bag_path" default="bags/ros2_launch_realtime.mcap" description="the recorder's MCAP file"/>
  <node pkg="eots_nodes" exec="recorder" name="recorder" output="screen">
    <param name="use_sim_time" value="false"/>
    <param name="topics" value="[/gimbal/gyro, /gimbal/joint_states, /gimbal/effort_command, /gimbal/los_error, /los/statistics]"/>
    <param name="path" value="$(var bag_path)"/>
  </node>
  <node pkg="eots_nodes" exec="los_analyzer" name="los_analyzer" output="screen" on_exit="shutdown">
    <param name="use_sim_time" value="false"/>
    <param name="config_file" value="$(var config_file)"/>
    <param name="duration_s" value="$(var duration_s)"/>
    <param name="summary_path" value="$(var summary_path)"/>
  </node>
  <node pkg="eots_nodes" exec="stabilization_controller" name="stabilization_controller" output="screen">
    <param name="use_sim_time" value="false"/>
    <param name="config_file" value="$(var config_file)"/>
  </node>
  <node pkg="eots_nodes" exec="gimbal_plant" name="gimbal_plant" output="screen">
    <param name="use_sim_time" value="false"/>
    <param name="config_file" value="$(var config_file)"/>
    <param name="lockstep" value="false"/>
    <param name="duration_s" value="$(var duration_s)"/>
  </node>
  <node pkg="eots_nodes" exec="disturbance_source" name="disturbance_source" output="screen">
    <param name="use_sim_time" value="false"/>
    <param name="config_file" value="$(var config_file)"/>
    <param name="mode" value="$(var mode)"/>
    <param name="input_type" value="$(var input_type)"/>
    <param name="input_topic" value="$(var input_topic)"/>
  </node>
</launch>
