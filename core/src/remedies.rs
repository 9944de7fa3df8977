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

use serde::{Deserialize, Serialize};

/// The remedies of one axis (the config's `<axis>.remedies`; each absent: off).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct AxisRemedies {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_compensation: Option<FrictionCompensation>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_rate_feedforward: Option<BaseRateFeedforward>,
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
}
