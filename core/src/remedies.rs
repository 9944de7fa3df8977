//! Disturbance rejection beyond what the rate loop's gain gives: each remedy is switched on in
//! an axis' config with model parameters of its own, kept apart from the plant's true ones so
//! that a model error can be set (issue 14, item 3).
//!
//! - [`FrictionCompensation`]: the bearing friction the encoders' relative rate predicts (a
//!   smoothed Coulomb term plus viscous), fed forward into the motor torque. Coulomb friction
//!   reversing with the drone's vibration is most of the jitter of the paper gimbal, and it
//!   acts at and above the crossover, where the loop cannot reject it.
//! - [`BaseRateFeedforward`]: the same friction model on the relative rate the gyros give, the
//!   payload gyro's rate less the drone's rate about the bearing from `disturbance/imu`: no
//!   encoder quantization and no differencing lag, but the drone's IMU is on the drone, so an
//!   isolator's deflection (and the drone IMU's own error) enters it.
//! - [`DisturbanceObserver`]: the torque the gyro says acted on the payload beyond the motor's
//!   (the nominal plant's inverse on the measured rate, less the torque applied), through a
//!   Q-filter, subtracted from the command: it rejects whatever the friction does, with no
//!   friction model, up to the Q-filter's bandwidth (which the loop's delay bounds).

use serde::{Deserialize, Serialize};

/// The remedies of one axis (the config's `<axis>.remedies`; each absent: off).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct AxisRemedies {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_compensation: Option<FrictionCompensation>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_rate_feedforward: Option<BaseRateFeedforward>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance_observer: Option<DisturbanceObserver>,
}

impl AxisRemedies {
    /// The names of the remedies switched on, for reports.
    pub fn names(&self) -> Vec<&'static str> {
        let mut on = Vec::new();
        if self.friction_compensation.is_some() {
            on.push("friction_compensation");
        }
        if self.base_rate_feedforward.is_some() {
            on.push("base_rate_feedforward");
        }
        if self.disturbance_observer.is_some() {
            on.push("disturbance_observer");
        }
        on
    }

    /// The viscous friction the feedforwards push with (the loop's damping less this is what
    /// the margins see), N·m·s/rad.
    pub fn fed_forward_viscous_nm_s_per_rad(&self) -> f64 {
        self.friction_compensation
            .map_or(0.0, |f| f.viscous_nm_s_per_rad)
            + self
                .base_rate_feedforward
                .map_or(0.0, |f| f.viscous_nm_s_per_rad)
    }
}

/// Friction feedforward from the gyros: `T_ff = F_c · tanh(ω̂ / ω_s) + c · ω̂` with `ω̂` the
/// payload gyro's rate (the rate the loop holds) less the drone's rate about the bearing, both
/// at the period's start. The model is the user's, not the plant's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseRateFeedforward {
    pub coulomb_nm: f64,
    pub viscous_nm_s_per_rad: f64,
    /// The rate over which the Coulomb term turns from −F_c to +F_c, rad/s.
    pub smoothing_rad_s: f64,
}

impl BaseRateFeedforward {
    /// The feedforward torque for the relative rate `relative_rad_s`, N·m.
    pub fn torque_nm(&self, relative_rad_s: f64) -> f64 {
        self.coulomb_nm * (relative_rad_s / self.smoothing_rad_s).tanh()
            + self.viscous_nm_s_per_rad * relative_rad_s
    }
}

/// Friction feedforward from the encoder: `T_ff = F_c · tanh(ω_rel / ω_s) + c · ω_rel`, with
/// `ω_rel` the joint rate from two successive encoder readings (quantized to
/// `encoder_resolution_rad`). The model's `coulomb_nm` and `viscous_nm_s_per_rad` are what the
/// user believes (identified, say), not the plant's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionCompensation {
    pub coulomb_nm: f64,
    pub viscous_nm_s_per_rad: f64,
    /// The rate over which the Coulomb term turns from −F_c to +F_c, rad/s: a pure sign would
    /// chatter on the encoder's quantization and on the bearing's stick.
    pub smoothing_rad_s: f64,
    /// One encoder count, rad (0: ideal).
    pub encoder_resolution_rad: f64,
}

/// A friction compensator running at the loop rate.
#[derive(Debug, Clone)]
pub struct FrictionCompensator {
    model: FrictionCompensation,
    loop_rate_hz: f64,
    last_count: Option<f64>,
}

impl FrictionCompensator {
    pub fn new(model: FrictionCompensation, loop_rate_hz: f64) -> Self {
        FrictionCompensator {
            model,
            loop_rate_hz,
            last_count: None,
        }
    }

    /// The feedforward torque for the period whose encoder reads `joint_rad`, N·m.
    pub fn torque_nm(&mut self, joint_rad: f64) -> f64 {
        let m = &self.model;
        let reading = if m.encoder_resolution_rad > 0.0 {
            (joint_rad / m.encoder_resolution_rad).round() * m.encoder_resolution_rad
        } else {
            joint_rad
        };
        let rate = match self.last_count.replace(reading) {
            Some(last) => (reading - last) * self.loop_rate_hz,
            None => 0.0,
        };
        m.coulomb_nm * (rate / m.smoothing_rad_s).tanh() + m.viscous_nm_s_per_rad * rate
    }
}

/// A disturbance observer on the payload gyro. Each period `k` it takes the torque the nominal
/// plant `J_n ω̇ + c_n ω` needed over the last period, `J_n (ω_k − ω_{k−1}) f_s + c_n (ω_k +
/// ω_{k−1}) / 2`, less the torque the motor applied then (the command of `delay_samples`
/// periods before it), as the disturbance torque `d`; its estimate `d̂ = Q(z) d` is taken off
/// the command. `Q` is a second-order Butterworth low-pass at `q_hz` (unit gain at DC, so a
/// constant disturbance goes entirely). The model (`inertia_kg_m2`, `viscous_nm_s_per_rad`,
/// `delay_samples`) is the user's, kept apart from the plant's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceObserver {
    pub inertia_kg_m2: f64,
    pub viscous_nm_s_per_rad: f64,
    /// The Q-filter's corner, Hz.
    pub q_hz: f64,
    /// Periods from a command to the torque it causes (the loop's computation delay).
    pub delay_samples: u32,
}

impl DisturbanceObserver {
    /// The Q-filter's coefficients at `loop_rate_hz`: `(b0, b1, b2, a1, a2)`, bilinear with
    /// pre-warping.
    pub fn q_coefficients(&self, loop_rate_hz: f64) -> [f64; 5] {
        let k = (std::f64::consts::PI * self.q_hz / loop_rate_hz).tan();
        let q = std::f64::consts::FRAC_1_SQRT_2;
        let norm = 1.0 / (1.0 + k / q + k * k);
        let b0 = k * k * norm;
        [
            b0,
            2.0 * b0,
            b0,
            2.0 * (k * k - 1.0) * norm,
            (1.0 - k / q + k * k) * norm,
        ]
    }
}

/// A disturbance observer running at the loop rate.
#[derive(Debug, Clone)]
pub struct DisturbanceEstimator {
    model: DisturbanceObserver,
    loop_rate_hz: f64,
    q: [f64; 5],
    /// The Q-filter's last two inputs and outputs.
    x: [f64; 2],
    y: [f64; 2],
    last_rate: Option<f64>,
    /// The commands issued, newest last (`delay_samples + 1` of them).
    issued: std::collections::VecDeque<f64>,
}

impl DisturbanceEstimator {
    pub fn new(model: DisturbanceObserver, loop_rate_hz: f64) -> Self {
        DisturbanceEstimator {
            model,
            loop_rate_hz,
            q: model.q_coefficients(loop_rate_hz),
            x: [0.0; 2],
            y: [0.0; 2],
            last_rate: None,
            issued: std::iter::repeat_n(0.0, model.delay_samples as usize + 1).collect(),
        }
    }

    /// The estimate `d̂` for the period whose gyro reads `measured_rad_s`, N·m (to be taken
    /// off the command).
    pub fn estimate_nm(&mut self, measured_rad_s: f64) -> f64 {
        let m = &self.model;
        let Some(last) = self.last_rate.replace(measured_rad_s) else {
            return 0.0;
        };
        // The command that drove the last period: issued delay_samples + 1 periods ago.
        let applied = self.issued.front().copied().unwrap_or(0.0);
        let d = m.inertia_kg_m2 * (measured_rad_s - last) * self.loop_rate_hz
            + m.viscous_nm_s_per_rad * 0.5 * (measured_rad_s + last)
            - applied;
        let [b0, b1, b2, a1, a2] = self.q;
        let y = b0 * d + b1 * self.x[0] + b2 * self.x[1] - a1 * self.y[0] - a2 * self.y[1];
        self.x = [d, self.x[0]];
        self.y = [y, self.y[0]];
        y
    }

    /// The command issued this period (with the estimate taken off, after the limit).
    pub fn issued(&mut self, command_nm: f64) {
        self.issued.pop_front();
        self.issued.push_back(command_nm);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gimbal_config::{GimbalAxis, GimbalConfig};
    use crate::paper::paper_profile;
    use crate::stabilization::run;

    /// The paper gimbal with an ideal gyro (so that friction is the jitter left), its friction
    /// compensated with `scale` × the true Coulomb and viscous friction (0: off).
    fn paper_compensated(scale: f64) -> Vec<f64> {
        let mut cfg =
            GimbalConfig::from_yaml(include_str!("../../launch_configs/paper.yaml")).unwrap();
        cfg.simulation.duration_s = 30.0;
        // The rate loops alone, as the README's friction figures.
        cfg.pointing_loop = None;
        for axis in GimbalAxis::ALL {
            let a = cfg.axis_mut(axis);
            a.gyro.noise_density_rad_s_sqrt_hz = 0.0;
            a.remedies.friction_compensation = (scale > 0.0).then(|| FrictionCompensation {
                coulomb_nm: scale * a.plant.friction.coulomb_nm,
                viscous_nm_s_per_rad: scale * a.plant.friction.viscous_nm_s_per_rad,
                smoothing_rad_s: 0.002,
                encoder_resolution_rad: 2.0 * std::f64::consts::PI / (1u64 << 20) as f64,
            });
        }
        cfg.validate().unwrap();
        run(&cfg, &paper_profile())
            .unwrap()
            .iter()
            .map(|r| r.summary.los_rms_urad)
            .collect()
    }

    /// Coulomb friction reversing with the vibration is most of the paper gimbal's jitter once
    /// the gyro is ideal; feeding the friction the 20-bit encoder's rate predicts forward takes
    /// out about 40 % of it, and still most of that with the model 30 % off either way
    /// (overcompensating costs more than undercompensating).
    #[test]
    fn friction_feedforward_takes_out_much_of_the_coulomb_jitter() {
        let off = paper_compensated(0.0);
        for scale in [1.0, 0.7, 1.3] {
            let on = paper_compensated(scale);
            println!(
                "model × {scale}: pan {:.2} → {:.2} µrad, tilt {:.2} → {:.2} µrad",
                off[0], on[0], off[1], on[1]
            );
            let bound = if scale == 1.0 { 0.65 } else { 0.8 };
            for (axis, (o, n)) in off.iter().zip(&on).enumerate() {
                assert!(n < &(bound * o), "axis {axis}, model × {scale}: {n} vs {o}");
            }
        }
    }

    #[test]
    fn the_feedforward_follows_the_encoder_rate() {
        let model = FrictionCompensation {
            coulomb_nm: 1e-3,
            viscous_nm_s_per_rad: 2e-3,
            smoothing_rad_s: 0.01,
            encoder_resolution_rad: 0.0,
        };
        let mut c = FrictionCompensator::new(model, 1000.0);
        assert_eq!(c.torque_nm(0.0), 0.0, "no rate from one reading");
        // 0.5 rad/s: Coulomb saturated, plus viscous.
        let t = c.torque_nm(0.0005);
        assert!(
            (t - (1e-3 * 50f64.tanh() + 2e-3 * 0.5)).abs() < 1e-15,
            "{t}"
        );
        // An encoder of 1e-3 rad per count reads 0.0004 rad as 0: no rate, no torque.
        let mut q = FrictionCompensator::new(
            FrictionCompensation {
                encoder_resolution_rad: 1e-3,
                ..model
            },
            1000.0,
        );
        q.torque_nm(0.0);
        assert_eq!(q.torque_nm(0.0004), 0.0);
    }

    /// The base-rate feedforward (gyro less the drone's rate) on the ideal-gyro paper gimbal
    /// takes out more of the Coulomb jitter than the encoder's (30 s: pan 8.29 → 3.6, tilt
    /// 23.74 → 10.0 µrad; docs/remedies.md over 10 seeds), and its viscous term is in the margin
    /// model.
    #[test]
    fn base_rate_feedforward_takes_out_more_than_the_encoders() {
        let mut cfg =
            GimbalConfig::from_yaml(include_str!("../../launch_configs/paper.yaml")).unwrap();
        cfg.simulation.duration_s = 30.0;
        cfg.pointing_loop = None;
        for axis in GimbalAxis::ALL {
            cfg.axis_mut(axis).gyro.noise_density_rad_s_sqrt_hz = 0.0;
        }
        let jitter = |cfg: &GimbalConfig| -> Vec<f64> {
            run(cfg, &paper_profile())
                .unwrap()
                .iter()
                .map(|r| r.summary.los_jitter_urad)
                .collect()
        };
        let plain = jitter(&cfg);
        let encoder = paper_compensated(1.0);
        let before = cfg.loop_model(GimbalAxis::Tilt).viscous_nm_s_per_rad;
        for axis in GimbalAxis::ALL {
            let a = cfg.axis_mut(axis);
            a.remedies.base_rate_feedforward = Some(BaseRateFeedforward {
                coulomb_nm: a.plant.friction.coulomb_nm,
                viscous_nm_s_per_rad: a.plant.friction.viscous_nm_s_per_rad,
                smoothing_rad_s: 0.002,
            });
        }
        assert_eq!(
            cfg.loop_model(GimbalAxis::Tilt).viscous_nm_s_per_rad,
            before - 0.0017
        );
        let gyros = jitter(&cfg);
        for i in 0..2 {
            println!(
                "axis {i}: {:.2} µrad plain, {:.2} encoder feedforward, {:.2} base-rate feedforward",
                plain[i], encoder[i], gyros[i]
            );
            assert!(
                gyros[i] < encoder[i] && gyros[i] < 0.5 * plain[i],
                "axis {i}"
            );
        }
    }

    #[test]
    fn the_disturbance_observer_takes_out_a_constant_torque() {
        // The plant the observer's model assumes exactly (J ω̇ = u + d, one period's delay),
        // at 1 kHz, the command nothing but the observer's: the estimate settles on d.
        let (j, fs, d) = (0.001, 1000.0, 0.003);
        let model = DisturbanceObserver {
            inertia_kg_m2: j,
            viscous_nm_s_per_rad: 0.0,
            q_hz: 30.0,
            delay_samples: 1,
        };
        let mut dob = DisturbanceEstimator::new(model, fs);
        let (mut rate, mut pending) = (0.0, std::collections::VecDeque::from([0.0]));
        let mut estimate = 0.0;
        for _ in 0..2000 {
            estimate = dob.estimate_nm(rate);
            let u = -estimate;
            dob.issued(u);
            pending.push_back(u);
            let applied = pending.pop_front().unwrap();
            rate += (applied + d) / j / fs;
        }
        assert!((estimate / d - 1.0).abs() < 1e-6, "{estimate} vs {d}");
    }

    /// The 4 kHz loop of paper_remedies.yaml without its friction feedforward, an ideal gyro,
    /// the rate loops alone, a disturbance observer at `q_hz` on `scale` x the true inertia and
    /// viscous friction (None: no observer).
    fn fast_loop(observer: Option<(f64, f64)>) -> GimbalConfig {
        let mut cfg =
            GimbalConfig::from_yaml(include_str!("../../launch_configs/paper_remedies.yaml"))
                .unwrap();
        cfg.simulation.duration_s = 20.0;
        cfg.pointing_loop = None;
        for axis in GimbalAxis::ALL {
            let a = cfg.axis_mut(axis);
            a.gyro.noise_density_rad_s_sqrt_hz = 0.0;
            a.remedies = AxisRemedies {
                disturbance_observer: observer.map(|(q_hz, scale)| DisturbanceObserver {
                    inertia_kg_m2: scale * a.plant.inertia_kg_m2,
                    viscous_nm_s_per_rad: scale * a.plant.friction.viscous_nm_s_per_rad,
                    q_hz,
                    delay_samples: 1,
                }),
                ..AxisRemedies::default()
            };
        }
        cfg
    }

    #[test]
    fn the_disturbance_observer_is_in_the_margins_and_the_stability_check() {
        let plain = fast_loop(None);
        let observed = fast_loop(Some((100.0, 1.0)));
        let too_fast = fast_loop(Some((800.0, 2.0)));
        for axis in GimbalAxis::ALL {
            let pm = |c: &GimbalConfig| c.loop_model(axis).margins(&c.axis(axis).controller);
            let stable = |c: &GimbalConfig| {
                crate::stability::loop_is_stable(&c.axis_loop(axis), &c.timing())
            };
            // Measured: PM 44 / 46° without, 36 / 41° with a 100 Hz Q-filter; a 800 Hz one on
            // twice the inertia leaves none (and the simulated loop runs away).
            let (p0, p1, p2) = (pm(&plain), pm(&observed), pm(&too_fast));
            assert!(
                p1.phase_margin_deg < p0.phase_margin_deg - 3.0,
                "{p0:?} {p1:?}"
            );
            assert!(p1.phase_margin_deg > 30.0 && stable(&observed), "{p1:?}");
            assert!(p2.phase_margin_deg < 0.0 && !stable(&too_fast), "{p2:?}");
        }
    }

    #[test]
    fn at_4_khz_the_disturbance_observer_lowers_the_friction_jitter() {
        // Measured (30 s): tilt 7.40 µrad without, 5.62 with a 100 Hz Q-filter on the true
        // model, 6.05 / 5.25 on a model 30 % under / over.
        let jitter = |cfg: &GimbalConfig| -> Vec<f64> {
            run(cfg, &paper_profile())
                .unwrap()
                .iter()
                .map(|r| r.summary.los_rms_urad)
                .collect()
        };
        let plain = jitter(&fast_loop(None));
        for scale in [0.7, 1.0, 1.3] {
            let observed = jitter(&fast_loop(Some((100.0, scale))));
            println!("model x{scale}: {plain:?} -> {observed:?} µrad");
            for i in 0..2 {
                assert!(observed[i] < 0.9 * plain[i], "axis {i}, model x{scale}");
            }
        }
    }
}
