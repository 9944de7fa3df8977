# The paper's gimbal (paper.yaml) pointed away from straight ahead, simulated in 3-D: at these
# joint angles the drone's roll drags the tilt bearing and swings the LOS sideways (issue 14).
format: eots-gimbal-config/1
description: >-
  The paper's gimbal pointed 45° to the left and 30° down on a drone turning in roll, pitch and
  yaw of the paper profile: both axes in 3-D, the roll coupling into both (eots simulate).
loop_rate_hz: 1000.0
plant_rate_hz: 10000.0
delay_samples: 1
disturbance:
  profile: profiles/paper.yaml
  method: sines
  seed: 1
simulation:
  duration_s: 60.0
  settle_s: 5.0
  seed: 1
  # LOS jitter is measured above 1 Hz: below it the tracker holds the LOS, and the gyro's angle
  # random walk would grow with the run length.
  jitter_highpass_hz: 1.0
# Both axes together on the drone's roll, pitch and yaw (core/src/gimbal_sim.rs), the gimbal
# pointed at these joint angles (REP-103: pan to the left of straight ahead, tilt down).
kinematics:
  pan_rad: 0.7853981633974483   # 45°
  tilt_rad: 0.5235987755982988  # 30°
pan:
  base_axis: yaw
  plant:
    inertia_kg_m2: 0.001670          # Table 4 (printed kg.mm², kg.m² meant)
    friction:
      static_nm: 0.00144             # Table 4 static friction (breakaway, Eq. 5)
      coulomb_nm: 0.00144            # not in the paper: taken equal to the breakaway torque
      viscous_nm_s_per_rad: 0.0017   # Table 4 viscous friction
  actuator:
    torque_limit_nm: 0.5
    torque_constant_nm_per_a: 0.1
  gyro:
    noise_density_rad_s_sqrt_hz: 1.4e-4 # tactical MEMS (ADIS16470 class: 0.008 deg/s/sqrt(Hz))
    bias_rad_s: 0.0
    bandwidth_hz: 400.0
  controller:
    shape: pi_lpf_lead
    kp_nm_s_per_rad: 0.27
    integrator_hz: 30.0
    boost_hz: 8.0
    lead_zero_hz: 20.0
    lead_pole_hz: 60.0
tilt:
  base_axis: pitch
  plant:
    inertia_kg_m2: 0.000622
    friction:
      static_nm: 0.00144
      coulomb_nm: 0.00144
      viscous_nm_s_per_rad: 0.0017
  actuator:
    torque_limit_nm: 0.5
    torque_constant_nm_per_a: 0.1
  gyro:
    noise_density_rad_s_sqrt_hz: 1.4e-4 # tactical MEMS (ADIS16470 class: 0.008 deg/s/sqrt(Hz))
    bias_rad_s: 0.0
    bandwidth_hz: 400.0
  controller:
    shape: pi_lpf_lead
    kp_nm_s_per_rad: 0.116
    integrator_hz: 20.0
    boost_hz: 12.0
    lead_zero_hz: 30.0
    lead_pole_hz: 90.0
