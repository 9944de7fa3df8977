# The node suite paced by the wall clock, as next to hardware: the plant steps at 1 kHz, the
# source publishes the standardized disturbance at 10 kHz in real time, the controller answers
# each gyro sample. The analyzer's figures then include real transport delay and jitter.
# realtime.launch.xml is its twin for `ros2 launch` (same nodes and parameters, tested).
format: eots-launch/1
description: >-
  Real-time paper gimbal: disturbance_source (synth, wall clock) -> gimbal_plant (1 kHz) <->
  stabilization_controller, los_analyzer, recorder.
gimbal_config: paper.yaml
time: realtime
duration_s: 15.0                # wall-clock seconds
discovery_range: localhost
record:
  enabled: true
  out_dir: ../bags
  topics: [/gimbal/gyro, /gimbal/joint_states, /gimbal/effort_command, /gimbal/los_error, /los/statistics]
nodes:
  - executable: los_analyzer
    restart: never
  - executable: stabilization_controller
    restart: on-failure
    max_restarts: 3
  - executable: gimbal_plant
    restart: on-failure
    max_restarts: 3
  - executable: disturbance_source
    restart: on-failure
    max_restarts: 3
    parameters:
      mode: synth                                     # relay: a drone stack's rates instead
      input_type: px4                                 # relay: px4 (VehicleAngularVelocity) or imu
      input_topic: /fmu/out/vehicle_angular_velocity  # relay: the topic to relay
