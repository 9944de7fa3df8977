//! Two-axis gimbal kinematics: the drone's attitude and body rate, the pan axis along the base's
//! z, the tilt axis along the pan frame's y; what each gimbal axis feels of the base motion, what
//! a payload gyro measures, and the line of sight (LOS) as a unit vector with its error as
//! angles.
//!
//! Frames follow REP-103 (x forward, y left, z up). The base `B` is the drone body; the pan
//! frame `P` is `B` turned by the pan joint angle ψ about `z_B`; the payload (elevation) frame
//! `E` is `P` turned by the tilt joint angle θ about `y_P`, so θ > 0 turns the boresight `x_E`
//! down, as a positive pitch turns the nose down. The LOS is `x_E`. Attitudes are the rotation
//! from a frame to the world (`v_world = q · v_frame`), body rates are in the frame's own axes.

use nalgebra::{Unit, UnitQuaternion, Vector3};

/// The gimbal's joint angles (encoders), rad.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointAngles {
    pub pan_rad: f64,
    pub tilt_rad: f64,
}

/// Rotation `P ← E` of the tilt joint, `B ← P` of the pan joint.
fn pan_rotation(pan_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), pan_rad)
}

fn tilt_rotation(tilt_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::y_axis(), tilt_rad)
}

/// The payload's attitude (world ← `E`) on a base of attitude `base` (world ← `B`).
pub fn payload_attitude(base: &UnitQuaternion<f64>, joints: JointAngles) -> UnitQuaternion<f64> {
    base * pan_rotation(joints.pan_rad) * tilt_rotation(joints.tilt_rad)
}

/// The LOS of a payload of attitude `payload`: its boresight `x_E` in the world.
pub fn line_of_sight(payload: &UnitQuaternion<f64>) -> Unit<Vector3<f64>> {
    Unit::new_unchecked(payload * Vector3::x())
}

/// The payload's inertial rate in its own axes `E`, rad/s: `x` about the LOS (image roll), `y`
/// about the tilt axis (the LOS's elevation rate, with the tilt sign), `z` about the payload's
/// up axis (the LOS's cross-elevation rate). What a gyro on the payload measures.
pub fn payload_rate(
    base_rate_body: &Vector3<f64>,
    joints: JointAngles,
    joint_rates: JointAngles,
) -> Vector3<f64> {
    let in_pan = pan_rotation(joints.pan_rad).inverse() * base_rate_body
        + Vector3::z() * joint_rates.pan_rad;
    tilt_rotation(joints.tilt_rad).inverse() * in_pan + Vector3::y() * joint_rates.tilt_rad
}

/// The base's body rate as the gimbal's bearings and loops feel it, rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseCoupling {
    /// About the pan axis `z_B` (= `z_P`): what drags the pan bearing.
    pub pan_axis_rad_s: f64,
    /// About the tilt axis `y_P`: what drags the tilt bearing.
    pub tilt_axis_rad_s: f64,
    /// About `x_P`, the pan frame's forward axis, which no motor turns: it swings the LOS
    /// sideways by `sin θ` of it, and a pan loop on the secant-corrected cross-elevation gyro
    /// sees `tan θ` of it ([`secant_pan_rate`]).
    pub pan_frame_x_rad_s: f64,
}

/// The base rate `base_rate_body` (in `B`) seen from a pan frame at `pan_rad`.
pub fn base_coupling(base_rate_body: &Vector3<f64>, pan_rad: f64) -> BaseCoupling {
    let in_pan = pan_rotation(pan_rad).inverse() * base_rate_body;
    BaseCoupling {
        pan_axis_rad_s: in_pan.z,
        tilt_axis_rad_s: in_pan.y,
        pan_frame_x_rad_s: in_pan.x,
    }
}

/// The base's rate about the tilt bearing (the pan frame's y) at a pan angle of sine `sin_p`
/// and cosine `cos_p`, rad/s: [`base_coupling`]'s `tilt_axis_rad_s` written out, for the loops
/// that take it at every plant step (the plant, the base-rate feedforward) with one `sin_cos`.
pub fn tilt_bearing_rate(sin_p: f64, cos_p: f64, roll_rad_s: f64, pitch_rad_s: f64) -> f64 {
    -sin_p * roll_rad_s + cos_p * pitch_rad_s
}

/// What the pan loop measures: the cross-elevation gyro (`payload_rate().z`) over `cos θ`, the
/// usual secant correction that makes the loop gain independent of the tilt angle. Equals the
/// inertial rate about the pan axis plus `tan θ` times the pan frame's x rate.
pub fn secant_pan_rate(cross_elevation_rad_s: f64, tilt_rad: f64) -> f64 {
    cross_elevation_rad_s / tilt_rad.cos()
}

/// A direction as azimuth (from `x` toward `y`, about the world's `z`) and elevation (above the
/// `xy` plane), rad.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AzEl {
    pub azimuth_rad: f64,
    pub elevation_rad: f64,
}

impl AzEl {
    pub fn of(direction: &Unit<Vector3<f64>>) -> Self {
        AzEl {
            azimuth_rad: direction.y.atan2(direction.x),
            elevation_rad: direction.z.clamp(-1.0, 1.0).asin(),
        }
    }

    pub fn direction(&self) -> Unit<Vector3<f64>> {
        let (se, ce) = self.elevation_rad.sin_cos();
        let (sa, ca) = self.azimuth_rad.sin_cos();
        Unit::new_normalize(Vector3::new(ce * ca, ce * sa, se))
    }

    /// The frame whose `x` is this direction, `y` horizontal (to the left of it) and `z` up
    /// out of the vertical plane through it.
    fn frame(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.azimuth_rad)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -self.elevation_rad)
    }
}

/// Where the LOS of a gimbal at `joints` on a level base facing the world's x points: the
/// direction a run starts from (and the pointing loop's default command).
pub fn level_los(joints: JointAngles) -> AzEl {
    AzEl::of(&line_of_sight(&payload_attitude(
        &UnitQuaternion::identity(),
        joints,
    )))
}

/// How far the LOS is from where it should point, rad, as seen in the image: `cross_elevation`
/// to the left of the commanded LOS (the pan sense), `elevation` above it; and the difference in
/// world azimuth, which grows as `1 / cos(elevation)` toward the zenith.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LosError {
    pub cross_elevation_rad: f64,
    pub elevation_rad: f64,
    pub azimuth_rad: f64,
}

impl LosError {
    /// The error of `los` against the commanded direction `commanded`.
    pub fn of(los: &Unit<Vector3<f64>>, commanded: AzEl) -> Self {
        let e = commanded.frame().inverse() * los.into_inner();
        let got = AzEl::of(los);
        let mut d_az = got.azimuth_rad - commanded.azimuth_rad;
        // Wrapped into (-π, π]: a LOS a hair across ±180° is a hair off, not a turn off.
        d_az -=
            std::f64::consts::TAU * ((d_az + std::f64::consts::PI) / std::f64::consts::TAU).floor();
        LosError {
            cross_elevation_rad: e.y.atan2(e.x),
            elevation_rad: e.z.clamp(-1.0, 1.0).asin(),
            azimuth_rad: d_az,
        }
    }

    /// The whole angle between the LOS and the commanded direction, rad (small errors).
    pub fn magnitude_rad(&self) -> f64 {
        self.cross_elevation_rad.hypot(self.elevation_rad)
    }
}

/// The attitude after turning at the body rate `rate_body` for `dt_s`: exact for a rate that is
/// constant over the step (give the step's mean rate for second order in a varying one).
pub fn integrate_body_rate(
    attitude: &UnitQuaternion<f64>,
    rate_body: &Vector3<f64>,
    dt_s: f64,
) -> UnitQuaternion<f64> {
    attitude * UnitQuaternion::from_scaled_axis(rate_body * dt_s)
}

/// The attitude of a body from its body rate sampled at a fixed step: it starts at `initial`,
/// and each new sample turns it by the trapezoid of the last two rates (second order).
#[derive(Debug, Clone)]
pub struct AttitudeIntegrator {
    attitude: UnitQuaternion<f64>,
    last_rate: Option<Vector3<f64>>,
    dt_s: f64,
}

impl AttitudeIntegrator {
    /// From a level attitude facing the world's x.
    pub fn level(dt_s: f64) -> Self {
        Self::new(UnitQuaternion::identity(), dt_s)
    }

    pub fn new(initial: UnitQuaternion<f64>, dt_s: f64) -> Self {
        AttitudeIntegrator {
            attitude: initial,
            last_rate: None,
            dt_s,
        }
    }

    /// The attitude at the sample whose body rate is `rate_body` (the first sample: `initial`).
    pub fn push(&mut self, rate_body: Vector3<f64>) -> UnitQuaternion<f64> {
        self.push_after(rate_body, self.dt_s)
    }

    /// [`push`](Self::push) of a sample `dt_s` after the last (a stream on its own clock).
    pub fn push_after(&mut self, rate_body: Vector3<f64>, dt_s: f64) -> UnitQuaternion<f64> {
        if let Some(last) = self.last_rate {
            self.attitude = integrate_body_rate(&self.attitude, &(0.5 * (last + rate_body)), dt_s);
            self.attitude.renormalize_fast();
        }
        self.last_rate = Some(rate_body);
        self.attitude
    }

    /// [`push`](Self::push) in the arrays of a ROS message: the rate as `[x, y, z]`, the
    /// attitude as `[x, y, z, w]` (`geometry_msgs/Quaternion`'s order).
    pub fn push_xyzw(&mut self, rate_body: [f64; 3]) -> [f64; 4] {
        let q = self.push(Vector3::from(rate_body));
        [q.i, q.j, q.k, q.w]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_4;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn at_zero_joint_angles_pan_feels_yaw_and_tilt_feels_pitch() {
        let w = Vector3::new(0.3, -0.2, 0.1); // roll, pitch, yaw rates
        let c = base_coupling(&w, 0.0);
        assert_eq!(
            (c.pan_axis_rad_s, c.tilt_axis_rad_s, c.pan_frame_x_rad_s),
            (0.1, -0.2, 0.3)
        );
        let p = payload_rate(&w, JointAngles::default(), JointAngles::default());
        assert_eq!((p.x, p.y, p.z), (0.3, -0.2, 0.1));
        // The LOS looks forward; a positive tilt turns it down.
        let los = line_of_sight(&payload_attitude(
            &UnitQuaternion::identity(),
            JointAngles {
                pan_rad: 0.0,
                tilt_rad: 0.1,
            },
        ));
        assert!(close(AzEl::of(&los).elevation_rad, -0.1, 1e-15));
    }

    /// Pointed 30° down and 45° to the left, a pure roll rate ω of the drone, worked by hand:
    /// the pan frame's rates are `R_z(45°)ᵀ (ω, 0, 0) = (ω/√2, −ω/√2, 0)`, so the tilt bearing
    /// is dragged at −ω/√2 and the payload's rates are `R_y(30°)ᵀ` of that: elevation (y) −ω/√2,
    /// cross-elevation (z) `sin 30° · ω/√2 = ω/(2√2)`. Roll shows in both axes; the pan loop's
    /// secant-corrected gyro reads `tan 30° · ω/√2`.
    #[test]
    fn roll_shows_in_both_axes_when_the_gimbal_points_down_and_aside() {
        let omega = 0.2;
        let joints = JointAngles {
            pan_rad: FRAC_PI_4,
            tilt_rad: 30f64.to_radians(),
        };
        let w = Vector3::new(omega, 0.0, 0.0);
        let c = base_coupling(&w, joints.pan_rad);
        let r2 = std::f64::consts::SQRT_2;
        assert!(close(c.pan_axis_rad_s, 0.0, 1e-16));
        assert!(close(c.tilt_axis_rad_s, -omega / r2, 1e-15));
        assert!(close(c.pan_frame_x_rad_s, omega / r2, 1e-15));
        let p = payload_rate(&w, joints, JointAngles::default());
        assert!(close(p.y, -omega / r2, 1e-15), "elevation {}", p.y);
        assert!(
            close(p.z, omega / (2.0 * r2), 1e-15),
            "cross-elevation {}",
            p.z
        );
        assert!(close(p.x, 30f64.to_radians().cos() * omega / r2, 1e-15));
        let pan_loop = secant_pan_rate(p.z, joints.tilt_rad);
        assert!(close(
            pan_loop,
            30f64.to_radians().tan() * omega / r2,
            1e-15
        ));

        // The same from the attitudes: a small roll step dφ moves the LOS by the payload rate
        // times dt, as the image sees it (cross-elevation = z rate, elevation = −y rate).
        let dt = 1e-5;
        let start = payload_attitude(&UnitQuaternion::identity(), joints);
        let commanded = AzEl::of(&line_of_sight(&start));
        assert!(close(commanded.azimuth_rad, FRAC_PI_4, 1e-15));
        assert!(close(commanded.elevation_rad, -30f64.to_radians(), 1e-15));
        let base = integrate_body_rate(&UnitQuaternion::identity(), &w, dt);
        let moved = LosError::of(&line_of_sight(&payload_attitude(&base, joints)), commanded);
        // (to first order in ω·dt = 2e-6: the second-order part is below 1e-5 of the step)
        assert!(
            close(moved.cross_elevation_rad, p.z * dt, 1e-5 * p.z.abs() * dt),
            "{moved:?}"
        );
        assert!(
            close(moved.elevation_rad, -p.y * dt, 1e-5 * p.y.abs() * dt),
            "{moved:?}"
        );
    }

    #[test]
    fn the_los_error_is_zero_on_target_and_wraps_azimuth() {
        let commanded = AzEl {
            azimuth_rad: 3.1,
            elevation_rad: 0.4,
        };
        let e = LosError::of(&commanded.direction(), commanded);
        assert!(
            e.magnitude_rad() < 1e-15 && e.azimuth_rad.abs() < 1e-15,
            "{e:?}"
        );
        let across = AzEl {
            azimuth_rad: 3.1 + 0.1,
            elevation_rad: 0.4,
        };
        let e = LosError::of(&across.direction(), commanded);
        assert!(close(e.azimuth_rad, 0.1, 1e-12), "{e:?}");
        // By hand: in the commanded frame the LOS is (ce² cΔ + se², ce sΔ, ce se (1 − cΔ)).
        let (se, ce) = 0.4f64.sin_cos();
        let (sd, cd) = 0.1f64.sin_cos();
        let want = (ce * sd).atan2(ce * ce * cd + se * se);
        assert!(close(e.cross_elevation_rad, want, 1e-12), "{e:?} vs {want}");
        assert!(
            close(e.elevation_rad, (ce * se * (1.0 - cd)).asin(), 1e-12),
            "{e:?}"
        );
    }

    /// Coning (a tilt φ whose axis turns about z at ω: `R_z(ωt) · R_x(φ) · R_z(−ωt)`), the
    /// classic test of an attitude integrator: its exact body rates, sampled at 1 kHz and
    /// integrated, give the exact attitude back to within 1e-5 rad over 2 s (four turns).
    #[test]
    fn the_attitude_integrator_follows_a_known_motion() {
        let (w, phi, dt) = (TAU_TEST * 2.0, 0.05, 1e-3);
        let exact = |t: f64| {
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), w * t)
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), phi)
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -w * t)
        };
        // Body rate from the exact attitude: q⁻¹ q' (central difference, far finer than dt).
        let rate = |t: f64| {
            let h = 1e-6;
            let d = exact(t).inverse() * exact(t + h);
            d.scaled_axis() / h
        };
        let mut integ = AttitudeIntegrator::new(exact(0.0), dt);
        let mut worst: f64 = 0.0;
        for k in 0..2000 {
            let t = k as f64 * dt;
            let q = integ.push(rate(t + 0.5e-6));
            worst = worst.max(q.angle_to(&exact(t)));
        }
        println!("coning: worst attitude error {worst:.2e} rad");
        assert!(
            worst < 1e-5,
            "attitude off by {worst} rad over 2 s of coning"
        );
    }

    const TAU_TEST: f64 = std::f64::consts::TAU;

    #[test]
    fn a_constant_body_rate_integrates_exactly() {
        let w = Vector3::new(0.0, 0.0, 0.5);
        let mut q = UnitQuaternion::identity();
        for _ in 0..1000 {
            q = integrate_body_rate(&q, &w, 1e-3);
        }
        assert!(close(q.angle(), 0.5, 1e-12));
    }
}
