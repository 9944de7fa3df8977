<!-- Real-time run next to a drone stack, for `ros2 launch`: the plant at 1 kHz on the wall
     clock, the disturbance relayed from PX4's /fmu/out/vehicle_angular_velocity (set
     input_type:=imu and input_topic to relay any sensor_msgs/Imu instead). -->
<launch>
  <arg name="config_file" default=""/>
  <arg name="input_type" default="px4"/>
  <arg name="input_topic" default="/fmu/out/vehicle_angular_velocity"/>
  <node pkg="eots_nodes" exec="disturbance_source" name="disturbance_source" output="screen">
    <param name="mode" value="relay"/>
    <param name="input_type" value="$(var input_type)"/>
    <param name="input_topic" value="$(var input_topic)"/>
  </node>
  <node pkg="eots_nodes" exec="gimbal_plant" name="gimbal_plant" output="screen">
    <param name="config_file" value="$(var config_file)"/>
  </node>
  <node pkg="eots_nodes" exec="stabilization_controller" name="stabilization_controller" output="screen">
    <param name="config_file" value="$(var config_file)"/>
  </node>
  <node pkg="eots_nodes" exec="los_analyzer" name="los_analyzer" output="screen">
    <param name="config_file" value="$(var config_file)"/>
  </node>
</launch>
