# paper.yaml with the remedies that reject what lies at and above the 1 kHz loop's crossover
# (issue 14; docs/remedies.md compares them): the loop at 4 kHz (plant 40 kHz, one-sample delay
# = 0.25 ms), the proportional gains x3 (the corners kept: crossovers 203 / 222 Hz, GM 8.9 / 8.2
# dB, PM 44° / 46°), and friction feedforward from a 20-bit encoder with the true friction as
# its model (docs/remedies.md: ideal gyro 0.56 / 1.20 µrad above 1 Hz, at most 0.95 / 2.51 with
# the model 30 % off).
format: eots-gimbal-config/1
description: >-
  The paper's gimbal with a 4 kHz loop, x3 proportional gains and friction feedforward, inside
  paper.yaml's 5 Hz pointing loop.
loop_rate_hz: 4000.0
plant_rate_hz: 40000.0
delay_samples: 1
disturbance:
  profile: profiles/paper.yaml
  method: sines
  seed: 1
simulation:
  duration_s: 60.0
  settle_s: 5.0
  seed: 1
  # The jitter is reported above 1 Hz, the drift below it; with the pointing loop on,
  # `los_rms_urad` is the whole pointing error (no high-pass), both together.
  jitter_highpass_hz: 1.0
# An angle loop around the rate loops (issue 14): it holds the commanded LOS from the joint
# encoders on the drone's INS attitude, so the gyro's angle random walk does not make the LOS
# wander (a rate loop alone holds the integral of the measured rate). The nodes read the INS
# attitude from disturbance/imu and add this model's error to it.
pointing_loop:
  bandwidth_hz: 5.0              # well below the rate loops' crossovers (about 60 Hz)
  ins:                           # a GNSS-aided tactical INS: white attitude noise, no drift
    rate_hz: 200.0
    attitude_noise_rad: 2.0e-5
    drift_rad_s: 0.0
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
    kp_nm_s_per_rad: 0.81                # 3 x paper.yaml's
    integrator_hz: 30.0
    boost_hz: 8.0
    lead_zero_hz: 20.0
    lead_pole_hz: 60.0
  remedies:
    friction_compensation:
      coulomb_nm: 0.00144
      viscous_nm_s_per_rad: 0.0017
      smoothing_rad_s: 0.002
      encoder_resolution_rad: 5.992112452678286e-06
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
    kp_nm_s_per_rad: 0.348               # 3 x paper.yaml's
    integrator_hz: 20.0
    boost_hz: 12.0
    lead_zero_hz: 30.0
    lead_pole_hz: 90.0
  remedies:
    friction_compensation:
      coulomb_nm: 0.00144
      viscous_nm_s_per_rad: 0.0017
      smoothing_rad_s: 0.002
      encoder_resolution_rad: 5.992112452678286e-06
