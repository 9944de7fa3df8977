//! The gimbal's two axes on the wire. Pan turns about the payload's z axis and tilt about its
//! y axis (REP 103 body frame, x forward), so the payload gyro is a `sensor_msgs/msg/Imu` with
//! `angular_velocity = (0, tilt, pan)`; the base rate driving each axis is the drone's body axis
//! the gimbal config names (pan ← yaw, tilt ← pitch in the paper). Every node and
//! `eots simulate --out` build and read these messages here, so their bags agree.

use eots_core::gimbal_config::GimbalAxis;
use eots_core::gimbal_sim::{GimbalPlant, PlantSample};
use eots_core::series::BodyAxis;
use eots_core::simulate::{AxisSim, AxisTrace};
use eots_msgs::eots_msgs::LosError;
use eots_msgs::geometry_msgs::{Vector3, Vector3Stamped};
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::Header;

/// Joint names of `gimbal/joint_states`, in [pan, tilt] order.
pub const JOINT_NAMES: [&str; 2] = ["pan", "tilt"];

/// The payload gyro message of [pan, tilt] rates, rad/s.
pub fn payload_gyro(header: Header, pan_tilt_rad_s: [f64; 2]) -> Imu {
    Imu::angular_rate_only(header, [0.0, pan_tilt_rad_s[1], pan_tilt_rad_s[0]])
}

/// [pan, tilt] rates of a payload gyro message, rad/s.
pub fn payload_rates(imu: &Imu) -> [f64; 2] {
    let w = &imu.angular_velocity;
    [w.z, w.y]
}

/// The body rate of a drone body-rate message, [roll, pitch, yaw] rad/s.
pub fn body_rates(imu: &Imu) -> [f64; 3] {
    let w = &imu.angular_velocity;
    [w.x, w.y, w.z]
}

/// [pan, tilt] base rates of a drone body-rate message, rad/s: the body axes `drivers` (pan's,
/// tilt's) of `disturbance/imu`.
pub fn base_rates(imu: &Imu, drivers: [BodyAxis; 2]) -> [f64; 2] {
    let w = &imu.angular_velocity;
    let body = [w.x, w.y, w.z];
    drivers.map(|axis| body[axis.index()])
}

/// The gimbal's state at one instant, [pan, tilt] each: what `gimbal/joint_states` and
/// `gimbal/los_error` carry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GimbalState {
    /// The LOS error, rad: per axis the payload's inertial angle; in 3-D the LOS's angle from
    /// where it pointed at t = 0, to the left and down.
    pub los_rad: [f64; 2],
    /// The encoders, rad (per axis: from the pointing at t = 0; in 3-D: absolute).
    pub joint_rad: [f64; 2],
    /// The joint rates, rad/s.
    pub joint_rate_rad_s: [f64; 2],
    /// Motor torque over the period that ended at this instant, N·m.
    pub torque_nm: [f64; 2],
}

impl GimbalState {
    /// The simulated gimbal now, before the coming period is advanced: per axis (`sims`), or
    /// in 3-D (`plant`, its `sample` of the period).
    pub fn of_sims(sims: &[AxisSim; 2]) -> Self {
        let each = |f: &dyn Fn(&AxisSim) -> f64| [f(&sims[0]), f(&sims[1])];
        GimbalState {
            los_rad: each(&|s| s.state().angle_rad),
            joint_rad: each(&|s| s.state().angle_rad - s.base_angle_rad()),
            joint_rate_rad_s: each(&|s| s.state().rate_rad_s - s.base_rate_rad_s()),
            torque_nm: each(&|s| s.last_torque_and_friction_nm().0),
        }
    }

    /// The 3-D gimbal `plant` at the period's start, which `sample` read.
    pub fn of_plant(plant: &GimbalPlant, sample: &PlantSample) -> Self {
        let axes = GimbalAxis::ALL.map(|a| plant.axis(a));
        GimbalState {
            los_rad: sample.los_error_rad,
            joint_rad: [sample.joints.pan_rad, sample.joints.tilt_rad],
            joint_rate_rad_s: sample.joint_rate_rad_s,
            torque_nm: axes.map(|s| s.last_torque_and_friction_nm().0),
        }
    }

    /// Period `k` of a simulated run ([pan, tilt] traces), as the plant node saw it at that
    /// instant: the torque is that of period `k - 1` (0 at the start).
    pub fn of_traces(traces: [&AxisTrace; 2], k: usize) -> Self {
        let each = |f: &dyn Fn(&AxisTrace) -> f64| [f(traces[0]), f(traces[1])];
        GimbalState {
            los_rad: each(&|t| t.los_rad[k]),
            joint_rad: each(&|t| t.joint_rad[k]),
            joint_rate_rad_s: each(&|t| t.rate_rad_s[k] - t.base_rate_rad_s[k]),
            torque_nm: each(&|t| if k == 0 { 0.0 } else { t.torque_nm[k - 1] }),
        }
    }

    /// `gimbal/joint_states`: joint angle and rate, effort applied.
    pub fn joint_state(&self, header: Header) -> JointState {
        JointState {
            header,
            name: JOINT_NAMES.map(String::from).to_vec(),
            position: self.joint_rad.to_vec(),
            velocity: self.joint_rate_rad_s.to_vec(),
            effort: self.torque_nm.to_vec(),
        }
    }

    /// `gimbal/los_error`: the true LOS error, which only a simulator knows.
    pub fn los_error(&self, header: Header) -> LosError {
        LosError {
            header,
            pan_rad: self.los_rad[0],
            tilt_rad: self.los_rad[1],
        }
    }
}

/// [pan, tilt] joint angles of a `gimbal/joint_states` message, rad, if it has both joints (by
/// name, in any order).
pub fn joint_positions(j: &JointState) -> Option<[f64; 2]> {
    let at = |name: &str| {
        j.name
            .iter()
            .position(|n| n == name)
            .and_then(|i| j.position.get(i).copied())
    };
    Some([at(JOINT_NAMES[0])?, at(JOINT_NAMES[1])?])
}

/// A tracker frame on the wire (`tracker/los_error`): the LOS error measured in the image
/// exposed at the header's stamp, rad, about the payload's axes as the gyro (z pan: to the
/// left; y tilt: down).
pub fn tracker_error(header: Header, pan_tilt_rad: [f64; 2]) -> Vector3Stamped {
    Vector3Stamped {
        header,
        vector: Vector3 {
            x: 0.0,
            y: pan_tilt_rad[1],
            z: pan_tilt_rad[0],
        },
    }
}

/// [pan, tilt] of a tracker frame, rad.
pub fn tracker_angles(v: &Vector3Stamped) -> [f64; 2] {
    [v.vector.z, v.vector.y]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pan_is_z_and_tilt_is_y_both_ways() {
        let imu = payload_gyro(Header::default(), [0.25, -0.5]);
        let w = &imu.angular_velocity;
        assert_eq!((w.x, w.y, w.z), (0.0, -0.5, 0.25));
        assert_eq!(payload_rates(&imu), [0.25, -0.5]);
        let body = Imu::angular_rate_only(Header::default(), [1.0, 2.0, 3.0]);
        assert_eq!(
            base_rates(&body, [BodyAxis::Yaw, BodyAxis::Pitch]),
            [3.0, 2.0]
        );
        assert_eq!(
            base_rates(&body, [BodyAxis::Roll, BodyAxis::Yaw]),
            [1.0, 3.0]
        );
    }

    #[test]
    fn joint_states_and_tracker_frames_both_ways() {
        let s = GimbalState {
            los_rad: [1e-6, 2e-6],
            joint_rad: [0.5, -0.5],
            joint_rate_rad_s: [0.1, 0.2],
            torque_nm: [0.01, -0.02],
        };
        let mut j = s.joint_state(Header::default());
        assert_eq!(j.name, ["pan", "tilt"]);
        assert_eq!(j.position, [0.5, -0.5]);
        assert_eq!(j.velocity, [0.1, 0.2]);
        assert_eq!(j.effort, [0.01, -0.02]);
        assert_eq!(joint_positions(&j), Some([0.5, -0.5]));
        j.name.reverse();
        assert_eq!(joint_positions(&j), Some([-0.5, 0.5]), "by name");
        j.name[0] = "roll".into();
        assert_eq!(joint_positions(&j), None);
        let l = s.los_error(Header::default());
        assert_eq!((l.pan_rad, l.tilt_rad), (1e-6, 2e-6));
        let t = tracker_error(Header::default(), [3e-6, -4e-6]);
        assert_eq!((t.vector.z, t.vector.y), (3e-6, -4e-6));
        assert_eq!(tracker_angles(&t), [3e-6, -4e-6]);
    }
}

/// PX4's attitude (`VehicleAttitude.q`, `[w, x, y, z]`, FRD body to NED earth) as ROS's
/// `Imu.orientation` (`[x, y, z, w]`, FLU body to ENU world, REP 103):
/// `q_ENU←FLU = q_ENU←NED ⊗ q_NED←FRD ⊗ q_FRD←FLU`, both fixed turns a half turn (about
/// (x + y)/√2 and about x), as px4_ros_com's frame transforms do; the sign with `w ≥ 0`.
pub fn px4_attitude_to_ros(q_wxyz: [f32; 4]) -> [f64; 4] {
    use nalgebra::{Quaternion, UnitQuaternion};
    let [w, x, y, z] = q_wxyz.map(f64::from);
    let ned_frd = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let enu_ned = UnitQuaternion::new_unchecked(Quaternion::new(0.0, h, h, 0.0));
    let frd_flu = UnitQuaternion::new_unchecked(Quaternion::new(0.0, 1.0, 0.0, 0.0));
    let q = enu_ned * ned_frd * frd_flu;
    // q and −q are the same attitude: the one with w ≥ 0, as an INS driver would give it.
    let s = if q.w < 0.0 { -1.0 } else { 1.0 };
    [s * q.i, s * q.j, s * q.k, s * q.w]
}

#[cfg(test)]
mod px4_tests {
    use super::px4_attitude_to_ros;
    use nalgebra::{Quaternion, UnitQuaternion, Vector3};

    fn ros(q_wxyz: [f32; 4]) -> UnitQuaternion<f64> {
        let [x, y, z, w] = px4_attitude_to_ros(q_wxyz);
        UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z))
    }

    #[test]
    fn a_px4_attitude_becomes_flu_body_in_an_enu_world() {
        let (s, c) = (15f32.to_radians().sin(), 15f32.to_radians().cos());
        // Level, nose 30° east of north (a turn about NED's down): FLU's x points 60° left of
        // east, its z up.
        let q = ros([c, 0.0, 0.0, s]);
        let nose = q * Vector3::x();
        let heading = 60f64.to_radians();
        assert!((nose - Vector3::new(heading.cos(), heading.sin(), 0.0)).norm() < 1e-6);
        assert!((q * Vector3::z() - Vector3::z()).norm() < 1e-6, "level");
        // Nose up 10° (about FRD's right wing): the nose climbs in the ENU world.
        let (s, c) = (5f32.to_radians().sin(), 5f32.to_radians().cos());
        let nose = ros([c, 0.0, s, 0.0]) * Vector3::x();
        assert!((nose.z - 10f64.to_radians().sin()).abs() < 1e-6, "{nose}");
        // Right wing down (roll +10° in FRD): FLU's left wing (y) rises.
        let (s, c) = (5f32.to_radians().sin(), 5f32.to_radians().cos());
        let left = ros([c, s, 0.0, 0.0]) * Vector3::y();
        assert!((left.z - 10f64.to_radians().sin()).abs() < 1e-6, "{left}");
    }
}
