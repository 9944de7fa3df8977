# The default run of the node suite (`eots launch` with no file): the paper gimbal
# (paper.yaml) under its standardized disturbance, in lockstep so the run is deterministic and
# its LOS figures equal `eots simulate --duration 20` of the same config.
# paper.launch.xml is its twin for `ros2 launch` (same nodes and parameters, tested).
format: eots-launch/1
description: >-
  Standardized paper profile -> disturbance_source -> gimbal_plant <-> stabilization_controller,
  los_analyzer on the true LOS error, recorder writing the loop's topics to bags/.
gimbal_config: paper.yaml       # relative to this file
time: lockstep                  # lockstep (deterministic, as fast as it goes) or realtime (1 kHz wall clock)
duration_s: 20.0                # simulated seconds
discovery_range: localhost      # DDS stays on loopback unless this says subnet
record:
  enabled: true
  out_dir: ../bags              # a folder run-<date>-<time> is made inside
  topics:
    - /disturbance/imu               # the drone's rate, a sample per message (real time)
    - /disturbance/imu_batch         # ... a control period per message (lockstep)
    - /gimbal/gyro
    - /gimbal/joint_states
    - /gimbal/effort_command
    - /gimbal/los_error
    - /los/statistics
    - /los/psd
nodes:
  - executable: los_analyzer
    restart: never
  - executable: stabilization_controller
    restart: never
  - executable: gimbal_plant
    restart: never
  - executable: disturbance_source
    restart: never
    parameters:
      mode: synth
