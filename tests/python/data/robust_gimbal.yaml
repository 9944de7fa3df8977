# The paper gimbal with lower-gain loops (crossover ~17 Hz, not ~65 Hz) for the real-time node
# tests: a loaded 2-core CI machine can deliver a command a few periods late, and these loops
# keep GM >= 6 dB and PM >= 40 deg with 4 ms of extra delay (the paper gains only tolerate ~2 ms).
format: eots-gimbal-config/1
description: >-
  Two-axis EOTS of the paper: Table 4 inertia and friction, pan driven by yaw (0.0559 rad/s RMS)
  and tilt by pitch (0.126 rad/s RMS) of the paper profile, PI(LPF) LEAD rate loops.
loop_rate_hz: 1000.0
plant_rate_hz: 10000.0
delay_samples: 1
disturbance:
  profile: embedded:paper
  method: sines
  seed: 1
simulation:
  duration_s: 60.0
  settle_s: 5.0
  seed: 1
  # LOS jitter is measured above 1 Hz: below it the tracker holds the LOS, and the gyro's angle
  # random walk would grow with the run length.
  jitter_highpass_hz: 1.0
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
    kp_nm_s_per_rad: 0.12
    integrator_hz: 10.0
    boost_hz: 3.0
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
    kp_nm_s_per_rad: 0.05
    integrator_hz: 8.0
    boost_hz: 3.0
    lead_zero_hz: 30.0
    lead_pole_hz: 90.0
