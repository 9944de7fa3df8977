//! The gimbal's two axes on the wire. Pan turns about the payload's z axis and tilt about its
//! y axis (REP 103 body frame, x forward), so the payload gyro is a `sensor_msgs/msg/Imu` with
//! `angular_velocity = (0, tilt, pan)`; the base rate driving each axis is the drone's body axis
//! the gimbal config names (pan ← yaw, tilt ← pitch in the paper). Every node and
//! `eots simulate --out` build and read these messages here, so their bags agree.

use eots_core::series::BodyAxis;
use eots_core::simulate::{AxisSim, AxisTrace};
use eots_msgs::eots_msgs::LosError;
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
    /// Inertial angle of the payload (the LOS error), rad.
    pub los_rad: [f64; 2],
    /// Inertial rate of the payload, rad/s.
    pub rate_rad_s: [f64; 2],
    /// The base's own angle since t = 0 and its rate, rad and rad/s.
    pub base_angle_rad: [f64; 2],
    pub base_rate_rad_s: [f64; 2],
    /// Motor torque over the period that ended at this instant, N·m.
    pub torque_nm: [f64; 2],
}

impl GimbalState {
    /// The simulated axes now, before the coming period is advanced.
    pub fn of_sims(sims: &[AxisSim]) -> Self {
        let each = |f: &dyn Fn(&AxisSim) -> f64| [f(&sims[0]), f(&sims[1])];
        GimbalState {
            los_rad: each(&|s| s.state().angle_rad),
            rate_rad_s: each(&|s| s.state().rate_rad_s),
            base_angle_rad: each(&|s| s.base_angle_rad()),
            base_rate_rad_s: each(&|s| s.base_rate_rad_s()),
            torque_nm: each(&|s| s.last_torque_and_friction_nm().0),
        }
    }

    /// Period `k` of a simulated run ([pan, tilt] traces), as [`of_sims`](Self::of_sims) saw it
    /// at that instant: the torque is that of period `k - 1` (0 at the start).
    pub fn of_traces(traces: [&AxisTrace; 2], k: usize) -> Self {
        let each = |f: &dyn Fn(&AxisTrace) -> f64| [f(traces[0]), f(traces[1])];
        GimbalState {
            los_rad: each(&|t| t.los_rad[k]),
            rate_rad_s: each(&|t| t.rate_rad_s[k]),
            base_angle_rad: each(&|t| t.base_angle_rad[k]),
            base_rate_rad_s: each(&|t| t.base_rate_rad_s[k]),
            torque_nm: each(&|t| if k == 0 { 0.0 } else { t.torque_nm[k - 1] }),
        }
    }

    /// `gimbal/joint_states`: joint angle and rate relative to the base, effort applied.
    pub fn joint_state(&self, header: Header) -> JointState {
        JointState {
            header,
            name: JOINT_NAMES.map(String::from).to_vec(),
            position: (0..2)
                .map(|i| self.los_rad[i] - self.base_angle_rad[i])
                .collect(),
            velocity: (0..2)
                .map(|i| self.rate_rad_s[i] - self.base_rate_rad_s[i])
                .collect(),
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
    fn joints_are_relative_to_the_base() {
        let s = GimbalState {
            los_rad: [1e-6, 2e-6],
            rate_rad_s: [0.1, 0.2],
            base_angle_rad: [0.5, -0.5],
            base_rate_rad_s: [0.3, -0.1],
            torque_nm: [0.01, -0.02],
        };
        let j = s.joint_state(Header::default());
        assert_eq!(j.name, ["pan", "tilt"]);
        assert_eq!(j.position, [1e-6 - 0.5, 2e-6 + 0.5]);
        assert_eq!(j.velocity, [0.1 - 0.3, 0.2 + 0.1]);
        assert_eq!(j.effort, [0.01, -0.02]);
        let l = s.los_error(Header::default());
        assert_eq!((l.pan_rad, l.tilt_rad), (1e-6, 2e-6));
    }
}
