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
use crate::kinematics::{
    AzEl, JointAngles, LosError, base_coupling, integrate_body_rate, line_of_sight,
    payload_attitude, secant_pan_rate,
};
use crate::pointing::{AxisPointing, InsError, PointingLoopConfig};
use crate::rate_loop::DiscreteRateController;
use crate::remedies::FrictionCompensator;
use crate::series::BodyAxis;
use crate::simulate::{AxisLoop, AxisSim, AxisTrace, SimError, SimTiming, with_feedforward};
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

/// Simulate both axes (`loops`: pan, tilt) pointed at `pointing` on a base turning at `base`.
/// The gyro noise of each axis uses `seed` with `gyro_streams[axis]`.
pub fn simulate_gimbal(
    loops: [&AxisLoop; 2],
    pointing: JointAngles,
    base: BaseRates<'_>,
    timing: &SimTiming,
    seed: u64,
    gyro_streams: [u64; 2],
    pointing_loop: Option<&PointingLoopConfig>,
) -> Result<GimbalTrace, SimError> {
    let n = base.len();
    if n == 0 {
        return Err(SimError::TooShort(0));
    }
    let w0 = base.at(0);
    let c0 = base_coupling(&w0, pointing.pan_rad);
    let mut pan = AxisSim::new(loops[0], timing, c0.pan_axis_rad_s, seed, gyro_streams[0])?;
    let mut tilt = AxisSim::new(loops[1], timing, c0.tilt_axis_rad_s, seed, gyro_streams[1])?;
    let sub = pan.sub_steps();
    if n < sub + 1 {
        return Err(SimError::TooShort(n));
    }
    let periods = (n - 1) / sub;
    let mut controllers = loops
        .map(|l| DiscreteRateController::new(l.controller, timing.loop_rate_hz, l.torque_limit_nm));
    let mut trace = GimbalTrace {
        pan: AxisTrace::with_capacity(timing.loop_rate_hz, periods),
        tilt: AxisTrace::with_capacity(timing.loop_rate_hz, periods),
        los_cross_elevation_rad: Vec::with_capacity(periods),
        los_depression_rad: Vec::with_capacity(periods),
        joints: Vec::with_capacity(periods),
    };
    let commanded = AzEl::of(&line_of_sight(&payload_attitude(
        &UnitQuaternion::identity(),
        pointing,
    )));
    // The pointing loop: the INS's attitude error about each body axis, each gimbal axis' loop.
    let mut outer = pointing_loop.map(|p| {
        (
            BodyAxis::ALL
                .map(|b| InsError::new(&p.ins, timing.loop_rate_hz, seed, streams::ins_error(b))),
            GimbalAxis::ALL.map(|a| {
                AxisPointing::new(p, timing.loop_rate_hz, seed, streams::tracker_noise(a))
            }),
        )
    });
    let mut friction_ff = loops.map(|l| {
        l.remedies
            .friction_compensation
            .map(|m| FrictionCompensator::new(m, timing.loop_rate_hz))
    });
    trace.pan.pointing_loop = outer.is_some();
    trace.tilt.pointing_loop = outer.is_some();
    let mut attitude = UnitQuaternion::identity();
    let mut tilt_base = vec![0.0; sub + 1];
    let dt_plant = 1.0 / timing.plant_rate_hz;
    for k in 0..periods {
        let i0 = k * sub;
        let joints = JointAngles {
            pan_rad: pointing.pan_rad + pan.state().angle_rad - pan.base_angle_rad(),
            tilt_rad: pointing.tilt_rad + tilt.state().angle_rad - tilt.base_angle_rad(),
        };
        let coupling = base_coupling(&base.at(i0), joints.pan_rad);
        let (sin_t, cos_t) = joints.tilt_rad.sin_cos();
        // The payload gyro: cross-elevation over cos θ for pan, elevation for tilt.
        let cross_elevation_rad_s =
            sin_t * coupling.pan_frame_x_rad_s + cos_t * pan.state().rate_rad_s;
        let measured = [
            secant_pan_rate(
                pan.sample_gyro_sensing(cross_elevation_rad_s),
                joints.tilt_rad,
            ),
            tilt.sample_gyro(),
        ];
        let error = LosError::of(
            &line_of_sight(&payload_attitude(&attitude, joints)),
            commanded,
        );
        trace
            .los_cross_elevation_rad
            .push(error.cross_elevation_rad);
        trace.los_depression_rad.push(-error.elevation_rad);
        trace.joints.push(joints);
        // The rate each loop follows: zero, or the pointing loop's command from the boresight
        // on the INS attitude (cross-elevation over cos θ, in the pan loop's secant units).
        let setpoints = match outer.as_mut() {
            None => [0.0; 2],
            Some((ins, axes)) => {
                let k = k as u64;
                let ins_error = Vector3::new(ins[0].at(k), ins[1].at(k), ins[2].at(k));
                let on_ins = attitude * UnitQuaternion::from_scaled_axis(ins_error);
                let estimate = LosError::of(
                    &line_of_sight(&payload_attitude(&on_ins, joints)),
                    commanded,
                );
                let cross_elevation = axes[0].rate_command(
                    k,
                    estimate.cross_elevation_rad,
                    error.cross_elevation_rad,
                );
                let depression =
                    axes[1].rate_command(k, -estimate.elevation_rad, -error.elevation_rad);
                [
                    secant_pan_rate(cross_elevation, joints.tilt_rad),
                    depression,
                ]
            }
        };

        let (sin_p, cos_p) = joints.pan_rad.sin_cos();
        for (j, b) in tilt_base.iter_mut().enumerate() {
            *b = -sin_p * base.roll[i0 + j] + cos_p * base.pitch[i0 + j];
        }
        let axis_bases: [&[f64]; 2] = [&base.yaw[i0..=i0 + sub], &tilt_base];
        let sims = [&mut pan, &mut tilt];
        let traces = [&mut trace.pan, &mut trace.tilt];
        for (i, (sim, t)) in sims.into_iter().zip(traces).enumerate() {
            let (b, m) = (axis_bases[i], measured[i]);
            let joint = [joints.pan_rad, joints.tilt_rad][i];
            let command = with_feedforward(
                controllers[i].update(setpoints[i] - m),
                friction_ff[i].as_mut(),
                joint,
                loops[i].torque_limit_nm,
            );
            t.advance(sim, m, command, b);
        }
        // The base's attitude over the period: its mean body rate (the trapezoid of the plant
        // samples, as the axes integrate their base angles), one rotation per period.
        let mut mean = Vector3::zeros();
        for j in 0..sub {
            mean += 0.5 * (base.at(i0 + j) + base.at(i0 + j + 1));
        }
        attitude = integrate_body_rate(&attitude, &(mean / sub as f64), sub as f64 * dt_plant);
        attitude.renormalize_fast();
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
