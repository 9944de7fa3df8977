//! The gimbal's controller, one control period at a time: what it reads (the payload gyro, the
//! joint encoders, the drone's attitude from its INS, tracker frames) and the torque it
//! commands. `eots simulate` and the `stabilization_controller` node run this same code, so a
//! lockstep run over DDS computes the simulation's bits.
//!
//! Per period and axis: the pointing loop (when configured) turns its estimate of the LOS
//! error into the rate to follow ([`crate::pointing`]); the rate loop turns the rate error into
//! torque; the friction feedforward ([`crate::remedies`]) adds its torque from the encoder. In
//! 3-D the pan loop reads the payload gyro's cross-elevation axis over `cos θ`
//! ([`secant_pan_rate`]) and the estimate is the boresight on the INS attitude; in the
//! per-axis model it is the joint angle plus the INS's angle about the axis' base axis.

use nalgebra::{UnitQuaternion, Vector3};

use crate::controller::RateController;
use crate::gimbal_config::GimbalAxis;
use crate::kinematics::{
    AzEl, JointAngles, LosError, level_los, line_of_sight, payload_attitude, secant_pan_rate,
    tilt_bearing_rate,
};
use crate::pointing::{AxisPointing, InsError, PointingLoopConfig, TrackerFrame};
use crate::rate_loop::DiscreteRateController;
use crate::remedies::{BaseRateFeedforward, DisturbanceEstimator, FrictionCompensator};
use crate::series::BodyAxis;
use crate::simulate::AxisLoop;
use crate::streams;

/// One axis' inner loops: the rate loop and the friction feedforward, within the torque limit.
#[derive(Debug, Clone)]
pub struct AxisController {
    rate: DiscreteRateController,
    friction: Option<FrictionCompensator>,
    base_rate: Option<BaseRateFeedforward>,
    observer: Option<DisturbanceEstimator>,
    torque_limit_nm: f64,
}

impl AxisController {
    pub fn new(axis: &AxisLoop, loop_rate_hz: f64) -> Self {
        AxisController {
            rate: DiscreteRateController::new(axis.controller, loop_rate_hz, axis.torque_limit_nm),
            friction: axis
                .remedies
                .friction_compensation
                .map(|m| FrictionCompensator::new(m, loop_rate_hz)),
            base_rate: axis.remedies.base_rate_feedforward,
            observer: axis
                .remedies
                .disturbance_observer
                .map(|m| DisturbanceEstimator::new(m, loop_rate_hz)),
            torque_limit_nm: axis.torque_limit_nm,
        }
    }

    /// The torque for a period whose rate error is `rate_error_rad_s`, whose loop gyro reads
    /// `measured_rad_s`, whose encoder reads `joint_rad` and whose gyros give the bearing's
    /// relative rate `relative_rad_s` (the payload gyro less the drone's IMU), N·m: the rate
    /// loop's command plus the feedforwards, less the observed disturbance, within the limit
    /// (the command alone already is).
    pub fn command(
        &mut self,
        rate_error_rad_s: f64,
        measured_rad_s: f64,
        joint_rad: f64,
        relative_rad_s: f64,
    ) -> f64 {
        let command_nm = self.rate.update(rate_error_rad_s);
        let mut fed = self.friction.as_mut().map(|f| f.torque_nm(joint_rad));
        if let Some(b) = &self.base_rate {
            fed = Some(fed.unwrap_or(0.0) + b.torque_nm(relative_rad_s));
        }
        if let Some(o) = self.observer.as_mut() {
            fed = Some(fed.unwrap_or(0.0) - o.estimate_nm(measured_rad_s));
        }
        let total = match fed {
            Some(t) => (command_nm + t).clamp(-self.torque_limit_nm, self.torque_limit_nm),
            None => command_nm,
        };
        if let Some(o) = self.observer.as_mut() {
            o.issued(total);
        }
        total
    }

    /// New gains and limit, keeping the loop's state (a live parameter change).
    pub fn retune(&mut self, design: RateController, torque_limit_nm: f64) {
        self.rate.retune(design, torque_limit_nm);
        self.torque_limit_nm = torque_limit_nm;
    }
}

/// How the gimbal is modelled, which decides what the controller's inputs mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Geometry {
    /// Each axis on its own base axis (pan on yaw, tilt on pitch in the paper): joint angles
    /// relative to the pointing at t = 0, the base's angle about each axis' base axis.
    PerAxis { base_axes: [BodyAxis; 2] },
    /// Both axes in 3-D, pointed at `pointing` at t = 0: joint angles absolute, the base's
    /// attitude a quaternion; the pan gyro is the cross-elevation axis.
    ThreeD { pointing: JointAngles },
}

/// The drone's attitude at the period's start, as the INS reports it (before the INS error the
/// controller's model adds, [`InsError`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BaseAttitude {
    /// The base's angle about each gimbal axis' base axis since t = 0, rad ([pan, tilt]).
    PerAxis([f64; 2]),
    /// Body to world.
    ThreeD(UnitQuaternion<f64>),
}

/// What the controller reads at the start of control period `k`.
#[derive(Debug, Clone, Copy)]
pub struct PeriodInput<'a> {
    pub k: u64,
    /// The payload gyro, [pan, tilt] rad/s (3-D: pan is the cross-elevation axis).
    pub gyro_rad_s: [f64; 2],
    /// The joint encoders, [pan, tilt] rad.
    pub joints_rad: [f64; 2],
    /// Only read by the pointing loop.
    pub attitude: BaseAttitude,
    /// Tracker frames delivered for this period, [pan, tilt].
    pub frames: [&'a [TrackerFrame]; 2],
    /// The drone's body rate at the period's start, [roll, pitch, yaw] rad/s (the base-rate
    /// feedforward's input; zeros where the controller reads none).
    pub drone_rate_rad_s: [f64; 3],
    /// A rate both loops follow on top of the pointing loop's, [pan, tilt] rad/s (the node's
    /// rate command topic; 0 in a simulation).
    pub rate_target_rad_s: [f64; 2],
    /// Factor on the rate errors (a node's start ramp; 1 in a simulation).
    pub ramp: f64,
}

/// The pointing loop's INS error model and each axis' angle loop.
#[derive(Debug, Clone)]
struct Pointing {
    /// The INS error about each base axis (per axis: [pan's, tilt's]; 3-D: roll, pitch, yaw).
    ins: Vec<InsError>,
    axes: [AxisPointing; 2],
}

/// Both axes' controller, one control period at a time.
#[derive(Debug, Clone)]
pub struct GimbalController {
    axes: [AxisController; 2],
    geometry: Geometry,
    pointing: Option<Pointing>,
    /// The LOS the pointing loop holds (at first where the gimbal points at t = 0).
    commanded: AzEl,
    /// Per axis: the LOS angle the encoders and the INS gave at this controller's first period,
    /// which the command is taken from. The INS angle about an axis is integrated from where
    /// the controller began to read it, so a controller that (re)starts next to a running loop
    /// holds the LOS where it finds it instead of slewing by the drone's angle until then. (0
    /// from the first period of a run: the gimbal at rest where it points.)
    per_axis_origin: Option<[f64; 2]>,
    /// The most rate either loop is asked to follow, rad/s (a far LOS command slews at this).
    max_rate_rad_s: f64,
}

impl GimbalController {
    /// `loops`: pan, tilt. The INS error model draws from `seed` (the run's).
    pub fn new(
        loops: [&AxisLoop; 2],
        loop_rate_hz: f64,
        geometry: Geometry,
        pointing_loop: Option<&PointingLoopConfig>,
        seed: u64,
    ) -> Self {
        let ins = |b: BodyAxis, p: &PointingLoopConfig| {
            InsError::new(&p.ins, loop_rate_hz, seed, streams::ins_error(b))
        };
        let pointing = pointing_loop.map(|p| Pointing {
            ins: match geometry {
                Geometry::PerAxis { base_axes } => base_axes.iter().map(|&b| ins(b, p)).collect(),
                Geometry::ThreeD { .. } => BodyAxis::ALL.iter().map(|&b| ins(b, p)).collect(),
            },
            axes: GimbalAxis::ALL.map(|_| AxisPointing::new(p, loop_rate_hz)),
        });
        let commanded = match geometry {
            Geometry::PerAxis { .. } => AzEl::default(),
            Geometry::ThreeD { pointing } => level_los(pointing),
        };
        GimbalController {
            axes: loops.map(|l| AxisController::new(l, loop_rate_hz)),
            geometry,
            pointing,
            commanded,
            per_axis_origin: None,
            max_rate_rad_s: f64::INFINITY,
        }
    }

    /// Limits the rate the loops follow to ±`max_rad_s` (none by default).
    pub fn set_max_rate(&mut self, max_rad_s: f64) {
        self.max_rate_rad_s = max_rad_s;
    }

    pub fn has_pointing_loop(&self) -> bool {
        self.pointing.is_some()
    }

    /// The LOS the pointing loop holds: azimuth left of the world's x, elevation up (per axis:
    /// the pan LOS angle and minus the tilt LOS angle, each from where it was at this
    /// controller's first period: t = 0 in a run it starts with).
    pub fn commanded(&self) -> AzEl {
        self.commanded
    }

    pub fn set_commanded(&mut self, los: AzEl) {
        self.commanded = los;
    }

    /// Tracker frames skipped so far for an exposure the loop no longer (or never) knew.
    pub fn tracker_frames_skipped(&self) -> u64 {
        self.pointing
            .as_ref()
            .map_or(0, |p| p.axes.iter().map(|a| a.frames_skipped).sum())
    }

    pub fn retune(&mut self, axis: GimbalAxis, design: RateController, torque_limit_nm: f64) {
        self.axes[axis as usize].retune(design, torque_limit_nm);
    }

    /// The rates the two loops hold, [pan, tilt] rad/s, from the gyro: in 3-D the pan loop's
    /// is the cross-elevation rate over `cos θ`.
    pub fn loop_rates(&self, gyro_rad_s: [f64; 2], joints_rad: [f64; 2]) -> [f64; 2] {
        match self.geometry {
            Geometry::PerAxis { .. } => gyro_rad_s,
            Geometry::ThreeD { .. } => {
                [secant_pan_rate(gyro_rad_s[0], joints_rad[1]), gyro_rad_s[1]]
            }
        }
    }

    /// The torques of period `input.k`, [pan, tilt] N·m. Call once per period, in order.
    pub fn command(&mut self, input: &PeriodInput<'_>) -> [f64; 2] {
        let measured = self.loop_rates(input.gyro_rad_s, input.joints_rad);
        let held = self.pointing_rates(input);
        let j = input.joints_rad;
        let bearing = self.bearing_rates(input.drone_rate_rad_s, j);
        [0, 1].map(|i| {
            let setpoint = (held[i] + input.rate_target_rad_s[i])
                .clamp(-self.max_rate_rad_s, self.max_rate_rad_s);
            self.axes[i].command(
                input.ramp * (setpoint - measured[i]),
                measured[i],
                j[i],
                measured[i] - bearing[i],
            )
        })
    }

    /// The drone's rate about each bearing, [pan, tilt] rad/s: per axis its base axis; in 3-D
    /// yaw for pan, the pan frame's y for tilt.
    fn bearing_rates(&self, drone: [f64; 3], joints_rad: [f64; 2]) -> [f64; 2] {
        match self.geometry {
            Geometry::PerAxis { base_axes } => base_axes.map(|b| drone[b.index()]),
            Geometry::ThreeD { .. } => {
                let (sin_p, cos_p) = joints_rad[0].sin_cos();
                [
                    drone[2],
                    tilt_bearing_rate(sin_p, cos_p, drone[0], drone[1]),
                ]
            }
        }
    }

    /// The pointing loop's rate commands, [pan, tilt] rad/s in the loops' units (0 without it).
    fn pointing_rates(&mut self, input: &PeriodInput<'_>) -> [f64; 2] {
        let Some(p) = self.pointing.as_mut() else {
            return [0.0; 2];
        };
        let k = input.k;
        match (self.geometry, input.attitude) {
            (Geometry::PerAxis { .. }, BaseAttitude::PerAxis(base)) => {
                // The LOS angle the encoder and the INS give, from the commanded one (without
                // the INS error model's share: it is not the reading's).
                let origin = *self
                    .per_axis_origin
                    .get_or_insert([0, 1].map(|i| input.joints_rad[i] + base[i]));
                let commanded = [
                    origin[0] + self.commanded.azimuth_rad,
                    origin[1] - self.commanded.elevation_rad,
                ];
                [0, 1].map(|i| {
                    let estimate = per_axis_estimate(
                        input.joints_rad[i],
                        base[i],
                        p.ins[i].at(k),
                        commanded[i],
                    );
                    p.axes[i].rate_command(k, estimate, input.frames[i])
                })
            }
            (Geometry::ThreeD { .. }, BaseAttitude::ThreeD(attitude)) => {
                let ins_error = Vector3::new(p.ins[0].at(k), p.ins[1].at(k), p.ins[2].at(k));
                let on_ins = attitude * UnitQuaternion::from_scaled_axis(ins_error);
                let joints = JointAngles {
                    pan_rad: input.joints_rad[0],
                    tilt_rad: input.joints_rad[1],
                };
                let estimate = LosError::of(
                    &line_of_sight(&payload_attitude(&on_ins, joints)),
                    self.commanded,
                );
                let cross_elevation =
                    p.axes[0].rate_command(k, estimate.cross_elevation_rad, input.frames[0]);
                let depression =
                    p.axes[1].rate_command(k, -estimate.elevation_rad, input.frames[1]);
                [
                    secant_pan_rate(cross_elevation, joints.tilt_rad),
                    depression,
                ]
            }
            // A caller's mistake, not the user's: the geometry fixes the attitude's kind.
            _ => panic!("the attitude's kind does not match the controller's geometry"),
        }
    }
}

/// The per-axis pointing loop's estimate of the LOS error, rad: the encoder's joint angle plus
/// the INS's angle of the base (its true angle plus the INS error), from the commanded angle.
pub(crate) fn per_axis_estimate(
    joint_rad: f64,
    base_angle_rad: f64,
    ins_error_rad: f64,
    commanded_rad: f64,
) -> f64 {
    joint_rad + (base_angle_rad + ins_error_rad) - commanded_rad
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gimbal_config::GimbalConfig;
    use crate::pointing::InsModel;

    #[test]
    fn a_per_axis_controller_that_starts_late_holds_the_los_where_it_finds_it() {
        let mut cfg =
            GimbalConfig::from_yaml(include_str!("../../launch_configs/paper.yaml")).unwrap();
        let p = cfg.pointing_loop.as_mut().unwrap();
        p.ins = InsModel {
            attitude_noise_rad: 0.0,
            drift_rad_s: 0.0,
            ..p.ins
        };
        let loops = GimbalAxis::ALL.map(|a| cfg.axis_loop(a));
        let geometry = Geometry::PerAxis {
            base_axes: [BodyAxis::Yaw, BodyAxis::Pitch],
        };
        let controller = || {
            GimbalController::new(
                [&loops[0], &loops[1]],
                cfg.loop_rate_hz,
                geometry,
                cfg.pointing_loop.as_ref(),
                1,
            )
        };
        // The drone turned 20 mrad about yaw and -15 about pitch before this controller began
        // reading its INS; the rate loops held the LOS, so the encoders read the opposite.
        let input = |k: u64, base: [f64; 2]| PeriodInput {
            k,
            gyro_rad_s: [0.0; 2],
            joints_rad: [-0.020, 0.015],
            attitude: BaseAttitude::PerAxis(base),
            frames: [&[], &[]],
            drone_rate_rad_s: [0.0; 3],
            rate_target_rad_s: [0.0; 2],
            ramp: 1.0,
        };
        let mut late = controller();
        let first = late.command(&input(0, [0.0; 2]));
        let mut at_rest = controller();
        let still = at_rest.command(&PeriodInput {
            joints_rad: [0.0; 2],
            ..input(0, [0.0; 2])
        });
        assert_eq!(
            first, still,
            "no slew toward where the LOS was before it began"
        );
        // Later the INS says the drone turned a further 1 mrad about yaw with the encoder
        // unchanged: the LOS moved 1 mrad, and the loop drives it back (a negative rate).
        let moved = late.command(&input(1, [0.001, 0.0]));
        let held = at_rest.command(&PeriodInput {
            joints_rad: [0.0; 2],
            ..input(1, [0.0; 2])
        });
        assert!(moved[0] < held[0] - 1e-6, "{moved:?} vs {held:?}");
    }
}
