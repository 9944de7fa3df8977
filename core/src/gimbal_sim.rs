//! Both axes of the two-axis gimbal on a base that turns in roll, pitch and yaw, stepped
//! together: each axis' loop and plant as in [`crate::simulate`], coupled through the
//! kinematics of [`crate::kinematics`] at the joint angles of the moment.
//!
//! Per control period, at the joint angles `ψ`, `θ` the encoders read at its start:
//! - the pan bearing is dragged by the base's rate about `z_B` (yaw), the tilt bearing by its
//!   rate about the pan frame's `y` (`−sin ψ · roll + cos ψ · pitch`);
//! - the tilt loop reads the payload gyro's elevation axis (the tilt axis' inertial rate); the
//!   pan loop reads its cross-elevation axis over `cos θ` (secant correction), which adds
//!   `tan θ` times the pan frame's forward rate to the pan axis' inertial rate: the roll the pan
//!   motor must take out by turning, as no motor turns about that axis;
//! - the LOS is the payload's boresight on the base's attitude (integrated from its body rate),
//!   and its error is taken against where it pointed at t = 0, in the image's axes.
//!
//! Neglected, as in the paper's per-axis model: the payload's products of inertia and the
//! gyroscopic torques between the axes (second order in the µrad-level motions here), and the
//! change of the pan axis' inertia with the tilt angle.

use nalgebra::{UnitQuaternion, Vector3};

use crate::gimbal_config::GimbalAxis;
use crate::gimbal_controller::{BaseAttitude, Geometry, GimbalController, PeriodInput};
use crate::isolator::{Isolator, IsolatorConfig};
use crate::kinematics::{
    AttitudeIntegrator, AzEl, JointAngles, LosError, base_coupling, level_los, line_of_sight,
    payload_attitude, tilt_bearing_rate,
};
use crate::pointing::{PointingLoopConfig, TrackerCamera, TrackerFrame};
use crate::simulate::{AxisLoop, AxisSim, AxisTrace, SimError, SimTiming};
use crate::streams;

/// The base's body rates at the plant rate, rad/s, from t = 0 (REP-103 body axes).
#[derive(Debug, Clone, Copy)]
pub struct BaseRates<'a> {
    pub roll: &'a [f64],
    pub pitch: &'a [f64],
    pub yaw: &'a [f64],
}

impl BaseRates<'_> {
    fn len(&self) -> usize {
        self.roll.len().min(self.pitch.len()).min(self.yaw.len())
    }

    fn at(&self, i: usize) -> Vector3<f64> {
        Vector3::new(self.roll[i], self.pitch[i], self.yaw[i])
    }
}

/// A run of both axes: each axis' own trace (its `los_rad` the inertial angle about its gimbal
/// axis, as in the per-axis model), and per period the 3-D LOS error and the joint angles.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GimbalTrace {
    pub pan: AxisTrace,
    pub tilt: AxisTrace,
    /// LOS error against the LOS at t = 0, in the image: to the left (the pan sense), rad.
    pub los_cross_elevation_rad: Vec<f64>,
    /// LOS error below the LOS at t = 0 (the tilt sense, positive down), rad.
    pub los_depression_rad: Vec<f64>,
    pub joints: Vec<JointAngles>,
}

impl GimbalTrace {
    pub fn axis(&self, axis: GimbalAxis) -> &AxisTrace {
        match axis {
            GimbalAxis::Pan => &self.pan,
            GimbalAxis::Tilt => &self.tilt,
        }
    }

    /// The LOS error in `axis`' sense, rad per period: what its loop holds.
    pub fn los_error_rad(&self, axis: GimbalAxis) -> &[f64] {
        match axis {
            GimbalAxis::Pan => &self.los_cross_elevation_rad,
            GimbalAxis::Tilt => &self.los_depression_rad,
        }
    }
}

/// What the gimbal gives at the start of a control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantSample {
    /// The payload gyro: [cross-elevation, elevation] rad/s (the pan loop divides the first
    /// by `cos θ`).
    pub gyro_rad_s: [f64; 2],
    /// The encoders: absolute joint angles.
    pub joints: JointAngles,
    /// The joint rates, [pan, tilt] rad/s: each axis' inertial rate less the base's rate about
    /// its bearing (at these joint angles).
    pub joint_rate_rad_s: [f64; 2],
    /// The LOS error against the LOS at t = 0: [to the left, down], rad (what only a
    /// simulator knows; a tracker measures it).
    pub los_error_rad: [f64; 2],
}

/// The simulated two-axis gimbal on its moving base: both axes' plants, sensors and delay, the
/// base's attitude, and the kinematics between them. `simulate_gimbal` closes the loop around
/// it in-process; the `gimbal_plant` node closes it over DDS with the same calls.
#[derive(Debug, Clone)]
pub struct GimbalPlant {
    pan: AxisSim,
    tilt: AxisSim,
    pointing: JointAngles,
    /// Where the LOS pointed at t = 0: the reference of the LOS error.
    reference: AzEl,
    /// The base's attitude at the plant rate, integrated the way the `disturbance_source`
    /// node integrates what it publishes.
    attitude: AttitudeIntegrator,
    attitude_now: UnitQuaternion<f64>,
    /// The base's body rate at the period's start.
    base_now: Vector3<f64>,
    joints_now: JointAngles,
    tilt_base: Vec<f64>,
}

impl GimbalPlant {
    /// Both axes at rest pointed at `pointing`, on a level base turning at `first_base_rad_s`
    /// (its body rate at t = 0). The gyro noise of each axis uses `seed` with
    /// `gyro_streams[axis]`.
    pub fn new(
        loops: [&AxisLoop; 2],
        pointing: JointAngles,
        timing: &SimTiming,
        first_base_rad_s: Vector3<f64>,
        seed: u64,
        gyro_streams: [u64; 2],
    ) -> Result<Self, SimError> {
        let c0 = base_coupling(&first_base_rad_s, pointing.pan_rad);
        let pan = AxisSim::new(loops[0], timing, c0.pan_axis_rad_s, seed, gyro_streams[0])?;
        let tilt = AxisSim::new(loops[1], timing, c0.tilt_axis_rad_s, seed, gyro_streams[1])?;
        let mut attitude = AttitudeIntegrator::level(1.0 / timing.plant_rate_hz);
        let attitude_now = attitude.push(first_base_rad_s);
        let sub = pan.sub_steps();
        Ok(GimbalPlant {
            pan,
            tilt,
            pointing,
            reference: level_los(pointing),
            attitude,
            attitude_now,
            base_now: first_base_rad_s,
            joints_now: pointing,
            tilt_base: vec![0.0; sub + 1],
        })
    }

    /// Plant steps per control period.
    pub fn sub_steps(&self) -> usize {
        self.pan.sub_steps()
    }

    pub fn axis(&self, axis: GimbalAxis) -> &AxisSim {
        match axis {
            GimbalAxis::Pan => &self.pan,
            GimbalAxis::Tilt => &self.tilt,
        }
    }

    /// The base's attitude now (body to world).
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        self.attitude_now
    }

    /// The joint angles now: where they pointed at t = 0 plus each axis' turn on its bearing.
    pub fn joints(&self) -> JointAngles {
        JointAngles {
            pan_rad: self.pointing.pan_rad + self.pan.state().angle_rad - self.pan.base_angle_rad(),
            tilt_rad: self.pointing.tilt_rad + self.tilt.state().angle_rad
                - self.tilt.base_angle_rad(),
        }
    }

    /// The period's start: samples the gyro (call once per period, before
    /// [`advance`](Self::advance)), reads the encoders and the true LOS error.
    pub fn sample(&mut self) -> PlantSample {
        let joints = self.joints();
        self.joints_now = joints;
        let coupling = base_coupling(&self.base_now, joints.pan_rad);
        let (sin_t, cos_t) = joints.tilt_rad.sin_cos();
        let cross_elevation_rad_s =
            sin_t * coupling.pan_frame_x_rad_s + cos_t * self.pan.state().rate_rad_s;
        let gyro_rad_s = [
            self.pan.sample_gyro_sensing(cross_elevation_rad_s),
            self.tilt.sample_gyro(),
        ];
        let error = LosError::of(
            &line_of_sight(&payload_attitude(&self.attitude_now, joints)),
            self.reference,
        );
        let (sin_p, cos_p) = joints.pan_rad.sin_cos();
        let b = &self.base_now;
        let joint_rate_rad_s = [
            self.pan.state().rate_rad_s - b.z,
            self.tilt.state().rate_rad_s - tilt_bearing_rate(sin_p, cos_p, b.x, b.y),
        ];
        PlantSample {
            gyro_rad_s,
            joints,
            joint_rate_rad_s,
            los_error_rad: [error.cross_elevation_rad, -error.elevation_rad],
        }
    }

    /// Applies `command_nm` ([pan, tilt], after each axis' delay) over the period whose base
    /// rates are `base` (`sub_steps() + 1` samples from the period's start), at the joint
    /// angles [`sample`](Self::sample) read. With `record`, each axis' period is written to its
    /// trace (with what its gyro read).
    pub fn advance(
        &mut self,
        command_nm: [f64; 2],
        base: BaseRates<'_>,
        record: Option<([&mut AxisTrace; 2], [f64; 2])>,
    ) {
        let sub = self.sub_steps();
        // The pan bearing is dragged by yaw; the tilt bearing by the base's rate about the pan
        // frame's y at the period's pan angle.
        let (sin_p, cos_p) = self.joints_now.pan_rad.sin_cos();
        for (j, b) in self.tilt_base.iter_mut().enumerate() {
            *b = tilt_bearing_rate(sin_p, cos_p, base.roll[j], base.pitch[j]);
        }
        let axis_bases: [&[f64]; 2] = [&base.yaw[..=sub], &self.tilt_base];
        let sims = [&mut self.pan, &mut self.tilt];
        match record {
            Some((traces, measured)) => {
                for (i, (sim, t)) in sims.into_iter().zip(traces).enumerate() {
                    t.advance(sim, measured[i], command_nm[i], axis_bases[i]);
                }
            }
            None => {
                for (i, sim) in sims.into_iter().enumerate() {
                    sim.advance(command_nm[i], axis_bases[i]);
                }
            }
        }
        for j in 1..=sub {
            self.attitude_now = self.attitude.push(base.at(j));
        }
        self.base_now = base.at(sub);
    }
}

/// The simulated tracker of both axes (pan: cross-elevation, tilt: depression), when the
/// pointing loop has one.
pub fn tracker_cameras(
    pointing_loop: Option<&PointingLoopConfig>,
    loop_rate_hz: f64,
    seed: u64,
) -> Option<[TrackerCamera; 2]> {
    let t = pointing_loop?.tracker?;
    Some(
        GimbalAxis::ALL
            .map(|a| TrackerCamera::new(&t, loop_rate_hz, seed, streams::tracker_noise(a))),
    )
}

/// Simulate both axes (`loops`: pan, tilt) pointed at `pointing` on a drone turning at
/// `drone`, the gimbal's base on `isolator` if given (else on the drone). The gyro noise of each
/// axis uses `seed` with `gyro_streams[axis]`; the pointing loop reads the drone's attitude.
#[allow(clippy::too_many_arguments)]
pub fn simulate_gimbal(
    loops: [&AxisLoop; 2],
    pointing: JointAngles,
    drone: BaseRates<'_>,
    timing: &SimTiming,
    seed: u64,
    gyro_streams: [u64; 2],
    pointing_loop: Option<&PointingLoopConfig>,
    isolator: Option<&IsolatorConfig>,
) -> Result<GimbalTrace, SimError> {
    let n = drone.len();
    if n == 0 {
        return Err(SimError::TooShort(0));
    }
    let isolated: Option<[Vec<f64>; 3]> = isolator.map(|i| {
        [drone.roll, drone.pitch, drone.yaw]
            .map(|series| Isolator::filter(i, timing.plant_rate_hz, &series[..n]))
    });
    let base = match &isolated {
        Some([roll, pitch, yaw]) => BaseRates { roll, pitch, yaw },
        None => drone,
    };
    // The drone's attitude, integrated as the plant integrates its base's (and as the
    // disturbance source publishes it): what the INS reports.
    let mut drone_attitude = AttitudeIntegrator::level(1.0 / timing.plant_rate_hz);
    let mut drone_now = drone_attitude.push(drone.at(0));
    let mut plant = GimbalPlant::new(loops, pointing, timing, base.at(0), seed, gyro_streams)?;
    let sub = plant.sub_steps();
    if n < sub + 1 {
        return Err(SimError::TooShort(n));
    }
    let periods = (n - 1) / sub;
    let mut controller = GimbalController::new(
        loops,
        timing.loop_rate_hz,
        Geometry::ThreeD { pointing },
        pointing_loop,
        seed,
    );
    let mut cameras = tracker_cameras(pointing_loop, timing.loop_rate_hz, seed);
    let mut trace = GimbalTrace {
        pan: AxisTrace::with_capacity(timing.loop_rate_hz, periods),
        tilt: AxisTrace::with_capacity(timing.loop_rate_hz, periods),
        los_cross_elevation_rad: Vec::with_capacity(periods),
        los_depression_rad: Vec::with_capacity(periods),
        joints: Vec::with_capacity(periods),
    };
    trace.pan.pointing_loop = controller.has_pointing_loop();
    trace.tilt.pointing_loop = controller.has_pointing_loop();
    for k in 0..periods {
        let i0 = k * sub;
        let s = plant.sample();
        trace.los_cross_elevation_rad.push(s.los_error_rad[0]);
        trace.los_depression_rad.push(s.los_error_rad[1]);
        trace.joints.push(s.joints);
        let frames: [Vec<TrackerFrame>; 2] = match cameras.as_mut() {
            Some([pan, tilt]) => [
                pan.at(k as u64, s.los_error_rad[0]),
                tilt.at(k as u64, s.los_error_rad[1]),
            ],
            None => Default::default(),
        };
        let joints_rad = [s.joints.pan_rad, s.joints.tilt_rad];
        let command = controller.command(&PeriodInput {
            k: k as u64,
            gyro_rad_s: s.gyro_rad_s,
            joints_rad,
            attitude: BaseAttitude::ThreeD(drone_now),
            drone_rate_rad_s: [drone.roll[i0], drone.pitch[i0], drone.yaw[i0]],
            frames: [&frames[0], &frames[1]],
            rate_target_rad_s: [0.0; 2],
            ramp: 1.0,
        });
        let span = BaseRates {
            roll: &base.roll[i0..=i0 + sub],
            pitch: &base.pitch[i0..=i0 + sub],
            yaw: &base.yaw[i0..=i0 + sub],
        };
        plant.advance(
            command,
            span,
            Some(([&mut trace.pan, &mut trace.tilt], s.gyro_rad_s)),
        );
        for j in 1..=sub {
            drone_now = drone_attitude.push(drone.at(i0 + j));
        }
    }
    Ok(trace)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::simulate_axis;
    use crate::simulate::tests::{TIMING, pan_loop};
    use crate::stats::rms;
    use std::f64::consts::TAU;

    fn sine(n: usize, amp: f64, hz: f64, phase: f64) -> Vec<f64> {
        (0..n)
            .map(|i| amp * (TAU * hz * i as f64 / 1e4 + phase).sin())
            .collect()
    }

    fn tilt_loop() -> AxisLoop {
        let mut l = pan_loop(true);
        l.plant.inertia_kg_m2 = 0.000622;
        l.controller.kp_nm_s_per_rad *= 0.000622 / 0.00167;
        l
    }

    /// At zero joint angles and without roll, pan feels yaw and tilt feels pitch: the two-axis
    /// run is the per-axis model but for terms of second order in the joints' own motion (the
    /// pitch rate times the pan joint's and the tilt joint's excursions reaches the pan gyro;
    /// `cos ψ − 1` of the pan joint scales the tilt drag). With a linear plant the traces agree
    /// to 1e-3 of the LOS; with stick-slip friction, which turns such a difference into a
    /// different sticking instant now and then, the jitter the tools report (1 Hz high-pass)
    /// agrees to 0.5 %. Either way the 3-D LOS error is each axis' inertial angle to 2e-3 of the
    /// LOS, the order of the base's own pitch excursion (0.9 mrad here): the pan axis' inertial
    /// angle is about the drone's z, which the pitch tips.
    #[test]
    fn at_zero_angles_without_roll_it_is_the_per_axis_model() {
        let n = 10_000 * 8 + 1;
        let yaw = sine(n, 0.05, 3.1, 0.2);
        let pitch: Vec<f64> = sine(n, 0.04, 7.3, 1.0)
            .iter()
            .zip(sine(n, 0.01, 49.0, 0.3))
            .map(|(a, b)| a + b)
            .collect();
        let roll = vec![0.0; n];
        for friction in [false, true] {
            let p = pan_loop(friction);
            let mut t = tilt_loop();
            if !friction {
                t.plant.friction.static_nm = 0.0;
                t.plant.friction.coulomb_nm = 0.0;
            }
            let run = simulate_gimbal(
                [&p, &t],
                JointAngles::default(),
                BaseRates {
                    roll: &roll,
                    pitch: &pitch,
                    yaw: &yaw,
                },
                &TIMING,
                5,
                [0, 1],
                None,
                None,
            )
            .unwrap();
            for (axis, l, b, stream) in [
                (GimbalAxis::Pan, &p, &yaw, 0),
                (GimbalAxis::Tilt, &t, &pitch, 1),
            ] {
                let alone = simulate_axis(l, b, &TIMING, 5, stream).unwrap();
                let coupled = run.axis(axis);
                let scale = rms(&alone.los_rad);
                assert!(scale > 1e-6, "{axis:?}: the base moves the LOS ({scale})");
                let worst = |x: &[f64], y: &[f64]| {
                    x.iter()
                        .zip(y)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max)
                };
                let jitter = |los: &[f64]| {
                    crate::los_statistics::LosStatistics::of(los, 1000.0, 2.0, 1.0)
                        .unwrap()
                        .rms_rad
                };
                let (j_alone, j_3d) = (jitter(&alone.los_rad), jitter(run.los_error_rad(axis)));
                println!(
                    "{axis:?}, friction {friction}: jitter {:.4} µrad alone, {:.4} µrad 3-D; traces apart by {:.2e} rad",
                    j_alone * 1e6,
                    j_3d * 1e6,
                    worst(&coupled.los_rad, &alone.los_rad)
                );
                if !friction {
                    assert!(
                        worst(&coupled.los_rad, &alone.los_rad) < 1e-3 * scale,
                        "{axis:?}: inertial angle off by {}",
                        worst(&coupled.los_rad, &alone.los_rad)
                    );
                    assert!(
                        worst(&coupled.torque_nm, &alone.torque_nm) < 1e-3 * rms(&alone.torque_nm),
                        "{axis:?}: torque"
                    );
                }
                assert!(
                    (j_3d / j_alone - 1.0).abs() < 5e-3,
                    "{axis:?}: {j_3d} vs {j_alone}"
                );
                let inertial_vs_3d = worst(run.los_error_rad(axis), &coupled.los_rad);
                assert!(
                    inertial_vs_3d < 2e-3 * scale,
                    "{axis:?}: {inertial_vs_3d} of {scale}"
                );
            }
        }
    }

    /// Pointed 30° down and 45° to the left, a roll rate alone moves both axes: the tilt
    /// bearing is dragged at −ω/√2 (`kinematics` works the case by hand), both joints turn as
    /// the hand-derived kinematics say, and the LOS shows the roll in both image axes, where at
    /// zero angles roll only turns the image about the LOS.
    #[test]
    fn pointed_down_and_aside_roll_moves_both_axes() {
        let n = 10_000 * 6 + 1;
        let roll = sine(n, 0.05, 5.0, 0.0);
        let zero = vec![0.0; n];
        let (p, t) = (pan_loop(true), tilt_loop());
        let run_at = |pointing| {
            simulate_gimbal(
                [&p, &t],
                pointing,
                BaseRates {
                    roll: &roll,
                    pitch: &zero,
                    yaw: &zero,
                },
                &TIMING,
                5,
                [0, 1],
                None,
                None,
            )
            .unwrap()
        };
        let aside = run_at(JointAngles {
            pan_rad: std::f64::consts::FRAC_PI_4,
            tilt_rad: 30f64.to_radians(),
        });
        let ahead = run_at(JointAngles::default());
        let after = 2000; // 2 s settling
        let tail_rms = |x: &[f64]| rms(&x[after..]);
        // The tilt bearing's drag is the projected roll, sample for sample.
        for (k, b) in aside.tilt.base_rate_rad_s.iter().enumerate() {
            let want = -aside.joints[k].pan_rad.sin() * roll[k * 10];
            assert!((b - want).abs() < 1e-15, "period {k}: {b} vs {want}");
        }
        // Slow roll, worked by hand: the loops hold the payload still, so the tilt joint turns
        // against the projected drag (θ' = +ω/√2) and the pan joint turns to take the roll out
        // of the cross-elevation (ψ' = −tan 30° · cos 45° · ω).
        let slow_roll = sine(n, 0.05, 0.5, 0.0);
        let slow = simulate_gimbal(
            [&p, &t],
            JointAngles {
                pan_rad: std::f64::consts::FRAC_PI_4,
                tilt_rad: 30f64.to_radians(),
            },
            BaseRates {
                roll: &slow_roll,
                pitch: &zero,
                yaw: &zero,
            },
            &TIMING,
            5,
            [0, 1],
            None,
            None,
        )
        .unwrap();
        let amplitude = |x: &[f64]| {
            // The 0.5 Hz component over the last 4 s (two whole periods).
            let m = 4000;
            let (mut a, mut b) = (0.0, 0.0);
            for (i, v) in x.iter().enumerate().skip(x.len() - m) {
                let ph = TAU * 0.5 * i as f64 / 1000.0;
                a += v * ph.sin();
                b += v * ph.cos();
            }
            2.0 * a.hypot(b) / m as f64
        };
        // Joint rates (a drift of the joint angle would leak into an angle's projection).
        let rate = |f: fn(&JointAngles) -> f64| -> Vec<f64> {
            slow.joints
                .windows(2)
                .map(|w| (f(&w[1]) - f(&w[0])) * 1000.0)
                .collect()
        };
        let pan_joint = rate(|j| j.pan_rad);
        let tilt_joint = rate(|j| j.tilt_rad);
        // At the joints' mean angles over the window: the tilt joint swings to one side of its
        // start (by ∫ω/√2, 22 mrad at most), which alone makes tan θ 2.6 % larger.
        let window = &slow.joints[slow.joints.len() - 4000..];
        let mean = |f: fn(&JointAngles) -> f64| window.iter().map(f).sum::<f64>() / 4000.0;
        let (pan_mean, tilt_mean) = (mean(|j| j.pan_rad), mean(|j| j.tilt_rad));
        let want_pan = tilt_mean.tan() * pan_mean.cos() * 0.05;
        let want_tilt = pan_mean.sin() * 0.05;
        let (got_pan, got_tilt) = (amplitude(&pan_joint), amplitude(&tilt_joint));
        // Within 2 %: what the loops leave of the rate at 0.5 Hz (the pan gyro still reads 0.9 %
        // of the rate the pan joint takes out).
        assert!(
            (got_pan / want_pan - 1.0).abs() < 0.02,
            "pan joint {got_pan} vs {want_pan}"
        );
        assert!(
            (got_tilt / want_tilt - 1.0).abs() < 0.02,
            "tilt joint {got_tilt} vs {want_tilt}"
        );

        for axis in GimbalAxis::ALL {
            let los_aside = tail_rms(aside.los_error_rad(axis));
            let los_ahead = tail_rms(ahead.los_error_rad(axis));
            println!(
                "{axis:?}: LOS {:.3} µrad aside, {:.3} µrad ahead",
                los_aside * 1e6,
                los_ahead * 1e6
            );
            assert!(
                los_aside > 1e-7,
                "{axis:?}: roll shows in the LOS ({los_aside})"
            );
            assert!(
                los_ahead < 1e-3 * los_aside,
                "{axis:?}: {los_aside} vs {los_ahead}"
            );
        }
    }
}
