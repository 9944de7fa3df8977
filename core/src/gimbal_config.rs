//! The gimbal configuration: plant, actuator, gyro and controller per axis, loop timing and
//! disturbance source. One YAML schema (`eots-gimbal-config/1`), read by the CLI and the nodes;
//! every refusal names the field and the reason.

use serde::{Deserialize, Serialize};

use crate::controller::{ControllerShape, LinearAxis, RateController};
use crate::isolator::IsolatorConfig;
use crate::plant::AxisPlant;
use crate::pointing::PointingLoopConfig;
use crate::rate_loop::LoopModel;
use crate::remedies::AxisRemedies;
use crate::series::BodyAxis;
use crate::simulate::{AxisLoop, GyroModel, SimTiming};
use crate::synth::SynthMethod;

pub const CONFIG_FORMAT: &str = "eots-gimbal-config/1";

/// The motor driving an axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Actuator {
    /// Saturation of the commanded torque, N·m.
    pub torque_limit_nm: f64,
    /// Motor torque constant, N·m/A (turns currents of identification experiments into torque).
    pub torque_constant_nm_per_a: f64,
}

/// One stabilized axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisConfig {
    /// The drone body axis whose rate disturbs this gimbal axis (pan ← yaw, tilt ← pitch).
    pub base_axis: BodyAxis,
    pub plant: AxisPlant,
    pub actuator: Actuator,
    pub gyro: GyroModel,
    pub controller: RateController,
    /// Disturbance rejection beyond the loop's gain, each with its own model (absent: none).
    #[serde(default, skip_serializing_if = "is_default")]
    pub remedies: AxisRemedies,
}

fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

/// Where the drone's rate comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceConfig {
    /// Profile YAML, relative to the config file, or `embedded:paper`.
    pub profile: String,
    pub method: SynthMethod,
    /// Seed of the disturbance's random phases.
    pub seed: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationConfig {
    pub duration_s: f64,
    /// Start-up transient left out of the statistics, s.
    pub settle_s: f64,
    /// Seed of the gyro noise.
    pub seed: u64,
    /// LOS jitter is measured above this frequency, Hz (0: about the mean, all frequencies).
    #[serde(default)]
    pub jitter_highpass_hz: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GimbalConfig {
    pub format: String,
    pub description: String,
    /// Controller (and gyro sampling) rate, Hz.
    pub loop_rate_hz: f64,
    /// Plant integration rate, Hz; a whole multiple of `loop_rate_hz`.
    pub plant_rate_hz: f64,
    /// Control periods between gyro sample and torque (computation delay).
    pub delay_samples: u32,
    pub disturbance: DisturbanceConfig,
    pub simulation: SimulationConfig,
    pub pan: AxisConfig,
    pub tilt: AxisConfig,
    /// Bounds of the plant set `eots tune --robust` tunes against (absent: the defaults).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust_tuning: Option<VariantBounds>,
    /// Both axes on a base turning in roll, pitch and yaw, the gimbal pointed at these joint
    /// angles (absent: each axis alone on its `base_axis`, the paper's model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kinematics: Option<KinematicsConfig>,
    /// An angle loop around the rate loops that holds the LOS where it pointed at t = 0, from
    /// the encoders on the INS attitude (absent: the rate loops alone, the paper's model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pointing_loop: Option<PointingLoopConfig>,
    /// A passive vibration isolator between the drone and the gimbal's base (absent: the base
    /// is the drone, the paper's model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub isolator: Option<IsolatorConfig>,
}

/// The 3-D model of [`crate::gimbal_sim`]: where the gimbal points relative to the drone at
/// t = 0, as joint angles (REP-103: pan about the drone's up axis, to the left; tilt about the
/// pan frame's y, down). The LOS error is taken against that direction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KinematicsConfig {
    pub pan_rad: f64,
    pub tilt_rad: f64,
}

impl KinematicsConfig {
    pub fn joints(&self) -> crate::kinematics::JointAngles {
        crate::kinematics::JointAngles {
            pan_rad: self.pan_rad,
            tilt_rad: self.tilt_rad,
        }
    }
}

/// How far the plant may be from the config's, for `eots tune --robust`
/// ([`crate::tune::robust::variants`]); the config's `robust_tuning` section, defaults below.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantBounds {
    /// ± fraction of the inertia (0.2: ±20 %).
    pub inertia: f64,
    /// ± fraction of the breakaway and of the Coulomb friction (each drawn on its own; Coulomb
    /// is kept at most the breakaway).
    pub static_friction: f64,
    pub coulomb_friction: f64,
    /// ± fraction of the viscous friction.
    pub viscous: f64,
    /// Gyro noise density × [min, max], drawn log-uniformly.
    pub gyro_noise_min: f64,
    pub gyro_noise_max: f64,
    /// Extra samples of delay a variant may have (each variant: 0 or this, evenly).
    pub extra_delay_samples: u32,
}

impl Default for VariantBounds {
    fn default() -> Self {
        VariantBounds {
            inertia: 0.2,
            static_friction: 0.5,
            coulomb_friction: 0.5,
            viscous: 0.5,
            gyro_noise_min: 0.5,
            gyro_noise_max: 2.0,
            extra_delay_samples: 1,
        }
    }
}

/// The two gimbal axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GimbalAxis {
    Pan,
    Tilt,
}

impl GimbalAxis {
    pub const ALL: [GimbalAxis; 2] = [GimbalAxis::Pan, GimbalAxis::Tilt];

    pub fn name(self) -> &'static str {
        match self {
            GimbalAxis::Pan => "pan",
            GimbalAxis::Tilt => "tilt",
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("config is not valid YAML for {CONFIG_FORMAT}: {0}")]
    Yaml(String),
    #[error("config: {field}: {reason}")]
    Invalid { field: String, reason: String },
}

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

fn positive(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("must be a finite number > 0 (got {v})"),
        ))
    }
}

fn non_negative(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("must be a finite number >= 0 (got {v})"),
        ))
    }
}

impl GimbalConfig {
    pub fn from_yaml(text: &str) -> Result<Self, ConfigError> {
        let c: GimbalConfig = serde_yaml_ng::from_str(text)
            .map_err(|e| ConfigError::Yaml(e.to_string().replace('\n', " ")))?;
        c.validate()?;
        Ok(c)
    }

    pub fn to_yaml(&self) -> String {
        // Only maps with non-string keys fail to serialize; this struct has none.
        serde_yaml_ng::to_string(self).unwrap_or_default()
    }

    pub fn axis(&self, axis: GimbalAxis) -> &AxisConfig {
        match axis {
            GimbalAxis::Pan => &self.pan,
            GimbalAxis::Tilt => &self.tilt,
        }
    }

    pub fn axis_mut(&mut self, axis: GimbalAxis) -> &mut AxisConfig {
        match axis {
            GimbalAxis::Pan => &mut self.pan,
            GimbalAxis::Tilt => &mut self.tilt,
        }
    }

    pub fn timing(&self) -> SimTiming {
        SimTiming {
            loop_rate_hz: self.loop_rate_hz,
            plant_rate_hz: self.plant_rate_hz,
            settle_s: self.simulation.settle_s,
        }
    }

    pub fn axis_loop(&self, axis: GimbalAxis) -> AxisLoop {
        let a = self.axis(axis);
        AxisLoop {
            plant: a.plant,
            controller: a.controller,
            torque_limit_nm: a.actuator.torque_limit_nm,
            gyro: a.gyro,
            delay_samples: self.delay_samples,
            remedies: a.remedies,
        }
    }

    /// The linear loop of `axis` the margins are taken on. A friction feedforward's viscous
    /// term (either kind) pushes with the bearing's relative rate, so the plant's damping is the true viscous
    /// friction less the model's (negative, an unstable plant, when the model overestimates it).
    pub fn loop_model(&self, axis: GimbalAxis) -> LoopModel {
        let a = self.axis(axis);
        let fed_forward = a.remedies.fed_forward_viscous_nm_s_per_rad();
        LoopModel {
            inertia_kg_m2: a.plant.inertia_kg_m2,
            viscous_nm_s_per_rad: a.plant.friction.viscous_nm_s_per_rad - fed_forward,
            loop_rate_hz: self.loop_rate_hz,
            delay_samples: self.delay_samples,
            gyro_bandwidth_hz: a.gyro.bandwidth_hz,
            disturbance_observer: a.remedies.disturbance_observer,
        }
    }

    pub fn linear_axis(&self, axis: GimbalAxis) -> LinearAxis {
        let a = self.axis(axis);
        LinearAxis {
            inertia_kg_m2: a.plant.inertia_kg_m2,
            viscous_nm_s_per_rad: a.plant.friction.viscous_nm_s_per_rad,
        }
    }

    /// Check every value; the error names the field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.format != CONFIG_FORMAT {
            return Err(invalid(
                "format",
                format!("expected '{CONFIG_FORMAT}', got '{}'", self.format),
            ));
        }
        positive("loop_rate_hz", self.loop_rate_hz)?;
        positive("plant_rate_hz", self.plant_rate_hz)?;
        if let Some(b) = &self.robust_tuning {
            for (field, v) in [
                ("robust_tuning.inertia", b.inertia),
                ("robust_tuning.static_friction", b.static_friction),
                ("robust_tuning.coulomb_friction", b.coulomb_friction),
                ("robust_tuning.viscous", b.viscous),
            ] {
                if !(0.0..=0.95).contains(&v) {
                    return Err(invalid(field, format!("a fraction in [0, 0.95], got {v}")));
                }
            }
            positive("robust_tuning.gyro_noise_min", b.gyro_noise_min)?;
            if !(b.gyro_noise_max.is_finite() && b.gyro_noise_max >= b.gyro_noise_min) {
                return Err(invalid(
                    "robust_tuning.gyro_noise_max",
                    format!("at least gyro_noise_min, got {}", b.gyro_noise_max),
                ));
            }
            if b.extra_delay_samples > 10 {
                return Err(invalid(
                    "robust_tuning.extra_delay_samples",
                    format!("at most 10, got {}", b.extra_delay_samples),
                ));
            }
        }
        if let Some(k) = &self.kinematics {
            if !(k.pan_rad.is_finite() && k.pan_rad.abs() <= std::f64::consts::TAU) {
                return Err(invalid(
                    "kinematics.pan_rad",
                    format!("a finite angle within ±2π, got {}", k.pan_rad),
                ));
            }
            // The pan loop's secant correction, 1/cos θ, grows without bound toward the zenith
            // and the nadir (gimbal lock); 80° is already a gain of 5.8.
            let max_tilt = 80f64.to_radians();
            if !(k.tilt_rad.is_finite() && k.tilt_rad.abs() <= max_tilt) {
                return Err(invalid(
                    "kinematics.tilt_rad",
                    format!(
                        "within ±{max_tilt:.3} rad (80°: the pan loop's secant correction grows \
                         without bound toward ±90°), got {}",
                        k.tilt_rad
                    ),
                ));
            }
            for (axis, want) in [
                (GimbalAxis::Pan, BodyAxis::Yaw),
                (GimbalAxis::Tilt, BodyAxis::Pitch),
            ] {
                if self.axis(axis).base_axis != want {
                    return Err(invalid(
                        format!("{}.base_axis", axis.name()),
                        format!(
                            "with kinematics the base axes follow from the geometry ({} ← {}); got {}",
                            axis.name(),
                            want.name(),
                            self.axis(axis).base_axis.name()
                        ),
                    ));
                }
            }
        }
        if let Some(i) = &self.isolator {
            positive("isolator.natural_hz", i.natural_hz)?;
            // The bilinear transform holds the mount's response where the plant rate is 20x it.
            if i.natural_hz > self.plant_rate_hz / 20.0 {
                return Err(invalid(
                    "isolator.natural_hz",
                    format!(
                        "above plant_rate_hz / 20 ({} Hz)",
                        self.plant_rate_hz / 20.0
                    ),
                ));
            }
            if !(i.damping > 0.0 && i.damping <= 2.0) {
                return Err(invalid("isolator.damping", "must be in (0, 2]"));
            }
        }
        if let Some(p) = &self.pointing_loop {
            positive("pointing_loop.bandwidth_hz", p.bandwidth_hz)?;
            // The angle loop must stay well inside the rate loop: loop_rate_hz / 50 (20 Hz at
            // 1 kHz) is a third of the crossover a one-sample delay allows under the margins.
            if p.bandwidth_hz > self.loop_rate_hz / 50.0 {
                return Err(invalid(
                    "pointing_loop.bandwidth_hz",
                    format!(
                        "{} Hz: at most loop_rate_hz / 50 ({} Hz), well inside the rate loop",
                        p.bandwidth_hz,
                        self.loop_rate_hz / 50.0
                    ),
                ));
            }
            positive("pointing_loop.ins.rate_hz", p.ins.rate_hz)?;
            non_negative(
                "pointing_loop.ins.attitude_noise_rad",
                p.ins.attitude_noise_rad,
            )?;
            non_negative("pointing_loop.ins.drift_rad_s", p.ins.drift_rad_s)?;
            if p.ins.rate_hz > self.loop_rate_hz {
                return Err(invalid(
                    "pointing_loop.ins.rate_hz",
                    format!("above loop_rate_hz ({})", self.loop_rate_hz),
                ));
            }
            if let Some(t) = &p.tracker {
                positive("pointing_loop.tracker.rate_hz", t.rate_hz)?;
                non_negative("pointing_loop.tracker.latency_s", t.latency_s)?;
                non_negative("pointing_loop.tracker.noise_rad", t.noise_rad)?;
                positive("pointing_loop.tracker.correction_hz", t.correction_hz)?;
                if t.rate_hz > self.loop_rate_hz {
                    return Err(invalid(
                        "pointing_loop.tracker.rate_hz",
                        format!("above loop_rate_hz ({})", self.loop_rate_hz),
                    ));
                }
                if t.latency_s > 1.0 {
                    return Err(invalid("pointing_loop.tracker.latency_s", "more than 1 s"));
                }
            }
        }
        // A gimbal loop runs at kHz; a simulated second must stay a few million plant steps.
        for (field, v, max) in [
            ("loop_rate_hz", self.loop_rate_hz, 100e3),
            ("plant_rate_hz", self.plant_rate_hz, 1e6),
        ] {
            if v > max {
                return Err(invalid(
                    field,
                    format!("{v} Hz is more than the {max} Hz allowed"),
                ));
            }
        }
        let ratio = self.plant_rate_hz / self.loop_rate_hz;
        if ratio < 1.0 || (ratio - ratio.round()).abs() > 1e-9 {
            return Err(invalid(
                "plant_rate_hz",
                format!(
                    "must be a whole multiple of loop_rate_hz ({})",
                    self.loop_rate_hz
                ),
            ));
        }
        if self.delay_samples > 100 {
            return Err(invalid("delay_samples", "more than 100 control periods"));
        }
        positive("simulation.duration_s", self.simulation.duration_s)?;
        non_negative("simulation.settle_s", self.simulation.settle_s)?;
        non_negative(
            "simulation.jitter_highpass_hz",
            self.simulation.jitter_highpass_hz,
        )?;
        if self.simulation.jitter_highpass_hz >= self.loop_rate_hz / 2.0 {
            return Err(invalid(
                "simulation.jitter_highpass_hz",
                "must be below the loop's Nyquist frequency",
            ));
        }
        if self.simulation.settle_s >= self.simulation.duration_s {
            return Err(invalid(
                "simulation.settle_s",
                "must be shorter than simulation.duration_s",
            ));
        }
        if self.disturbance.profile.trim().is_empty() {
            return Err(invalid("disturbance.profile", "empty"));
        }
        let nyquist = self.loop_rate_hz / 2.0;
        for axis in GimbalAxis::ALL {
            let a = self.axis(axis);
            let f = |name: &str| format!("{}.{name}", axis.name());
            positive(&f("plant.inertia_kg_m2"), a.plant.inertia_kg_m2)?;
            non_negative(&f("plant.friction.static_nm"), a.plant.friction.static_nm)?;
            non_negative(&f("plant.friction.coulomb_nm"), a.plant.friction.coulomb_nm)?;
            non_negative(
                &f("plant.friction.viscous_nm_s_per_rad"),
                a.plant.friction.viscous_nm_s_per_rad,
            )?;
            if a.plant.friction.coulomb_nm > a.plant.friction.static_nm {
                return Err(invalid(
                    f("plant.friction.coulomb_nm"),
                    "kinetic friction above the breakaway (static) friction",
                ));
            }
            positive(&f("actuator.torque_limit_nm"), a.actuator.torque_limit_nm)?;
            positive(
                &f("actuator.torque_constant_nm_per_a"),
                a.actuator.torque_constant_nm_per_a,
            )?;
            non_negative(
                &f("gyro.noise_density_rad_s_sqrt_hz"),
                a.gyro.noise_density_rad_s_sqrt_hz,
            )?;
            if !a.gyro.bias_rad_s.is_finite() {
                return Err(invalid(f("gyro.bias_rad_s"), "must be finite"));
            }
            if let Some(bw) = a.gyro.bandwidth_hz {
                positive(&f("gyro.bandwidth_hz"), bw)?;
            }
            if let Some(fc) = &a.remedies.friction_compensation {
                let g = |name: &str| f(&format!("remedies.friction_compensation.{name}"));
                non_negative(&g("coulomb_nm"), fc.coulomb_nm)?;
                non_negative(&g("viscous_nm_s_per_rad"), fc.viscous_nm_s_per_rad)?;
                positive(&g("smoothing_rad_s"), fc.smoothing_rad_s)?;
                non_negative(&g("encoder_resolution_rad"), fc.encoder_resolution_rad)?;
            }
            if let Some(b) = &a.remedies.base_rate_feedforward {
                let g = |name: &str| f(&format!("remedies.base_rate_feedforward.{name}"));
                non_negative(&g("coulomb_nm"), b.coulomb_nm)?;
                non_negative(&g("viscous_nm_s_per_rad"), b.viscous_nm_s_per_rad)?;
                positive(&g("smoothing_rad_s"), b.smoothing_rad_s)?;
            }
            if let Some(o) = &a.remedies.disturbance_observer {
                let g = |name: &str| f(&format!("remedies.disturbance_observer.{name}"));
                positive(&g("inertia_kg_m2"), o.inertia_kg_m2)?;
                non_negative(&g("viscous_nm_s_per_rad"), o.viscous_nm_s_per_rad)?;
                positive(&g("q_hz"), o.q_hz)?;
                if o.q_hz >= 0.45 * self.loop_rate_hz {
                    return Err(invalid(g("q_hz"), "must be below 45 % of loop_rate_hz"));
                }
                if o.delay_samples > 100 {
                    return Err(invalid(g("delay_samples"), "must be at most 100"));
                }
            }
            let c = &a.controller;
            positive(&f("controller.kp_nm_s_per_rad"), c.kp_nm_s_per_rad)?;
            let shape = c.shape;
            if shape.has_integrator() {
                positive(&f("controller.integrator_hz"), c.integrator_hz)?;
            }
            if shape.has_boost() {
                positive(&f("controller.boost_hz"), c.boost_hz)?;
            }
            if shape.has_lead() {
                positive(&f("controller.lead_zero_hz"), c.lead_zero_hz)?;
                positive(&f("controller.lead_pole_hz"), c.lead_pole_hz)?;
                if c.lead_pole_hz <= c.lead_zero_hz {
                    return Err(invalid(
                        f("controller.lead_pole_hz"),
                        "must be above lead_zero_hz",
                    ));
                }
                if c.lead_pole_hz >= nyquist {
                    return Err(invalid(
                        f("controller.lead_pole_hz"),
                        format!("must be below the loop's Nyquist frequency ({nyquist} Hz)"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Shapes in the order the CLI lists them.
pub fn shape_from_key(key: &str) -> Option<ControllerShape> {
    ControllerShape::ALL.into_iter().find(|s| s.key() == key)
}
