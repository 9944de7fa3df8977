//! What the controller reads besides the gyro, matched to the gyro sample of its period: the
//! encoders (`gimbal/joint_states`, for the friction feedforward and the pointing loop), the
//! drone's attitude (`disturbance/imu`, for the pointing loop) and the tracker's frames. DDS
//! delivers each topic in order but the topics in any order among themselves, so:
//! - on sim time (lockstep) a period waits until each input of *its* instant is in: then the
//!   node computes what `eots simulate` computes, bit for bit;
//! - on the wall clock the newest of each is taken, as a loop on hardware does.
//!
//! The attitude: in 3-D the INS's quaternion (`Imu.orientation`), or, where the stream has none
//! (its covariance marked −1, e.g. a replayed flight log without attitude), the rates
//! integrated here the way the disturbance source integrates them. In the per-axis model the
//! base's angle about each axis' base axis, integrated here from the controller's start.

use std::collections::VecDeque;

use eots_core::kinematics::AttitudeIntegrator;
use eots_core::pointing::TrackerModel;
use eots_core::series::BodyAxis;
use eots_core::simulate::trapezoid_step;
use eots_msgs::sensor_msgs::Imu;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::contract::axes;

/// Two stamps closer than this are the same instant (the grids are whole nanoseconds).
const SAME_INSTANT_NS: i64 = 1_000;

/// Two successive disturbance samples further apart than this are not integrated across (a
/// source that restarted, a stream that stalled): the attitude holds over the gap.
const MAX_STEP_NS: i64 = 100_000_000;

/// The time from the sample at `t0_ns` to the one at `t1_ns`, s; 0 across a gap or a jump back.
fn step_s(t0_ns: i64, t1_ns: i64) -> f64 {
    let d = t1_ns - t0_ns;
    if d <= 0 || d > MAX_STEP_NS {
        0.0
    } else {
        d as f64 / 1e9
    }
}

/// The drone's attitude as the controller follows it.
#[derive(Debug, Clone)]
enum Attitude {
    /// The base's angle about each gimbal axis' base axis (`drivers`), since the first sample.
    PerAxis {
        drivers: [BodyAxis; 2],
        last: Option<(i64, [f64; 3])>,
        angle_rad: [f64; 2],
    },
    /// The INS quaternion, or the rates integrated where the stream carries none.
    ThreeD {
        integrator: AttitudeIntegrator,
        last_stamp: Option<i64>,
        attitude: UnitQuaternion<f64>,
        last_rates: [f64; 3],
    },
}

/// The attitude at one instant: the kind the controller's geometry reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AttitudeAt {
    PerAxis([f64; 2]),
    ThreeD(UnitQuaternion<f64>),
}

impl Attitude {
    fn push(&mut self, stamp_ns: i64, imu: &Imu) {
        let rates = axes::body_rates(imu);
        match self {
            Attitude::PerAxis {
                drivers,
                last,
                angle_rad,
            } => {
                if let Some((t0, w0)) = *last {
                    let dt = step_s(t0, stamp_ns);
                    for i in 0..2 {
                        let b = drivers[i].index();
                        angle_rad[i] += trapezoid_step(w0[b], rates[b], dt);
                    }
                }
                *last = Some((stamp_ns, rates));
            }
            Attitude::ThreeD {
                integrator,
                last_stamp,
                attitude,
                last_rates,
            } => {
                let dt = last_stamp.map_or(0.0, |t0| step_s(t0, stamp_ns));
                let integrated = integrator.push_after(Vector3::from(rates), dt);
                *attitude = if imu.orientation_covariance[0] == -1.0 {
                    integrated
                } else {
                    let q = &imu.orientation;
                    UnitQuaternion::new_unchecked(Quaternion::new(q.w, q.x, q.y, q.z))
                };
                *last_stamp = Some(stamp_ns);
                *last_rates = rates;
            }
        }
    }

    /// The drone's body rate at the last sample, [roll, pitch, yaw] rad/s.
    fn rates(&self) -> [f64; 3] {
        match self {
            Attitude::PerAxis { last, .. } => last.map_or([0.0; 3], |l| l.1),
            Attitude::ThreeD { last_rates, .. } => *last_rates,
        }
    }

    fn now(&self) -> AttitudeAt {
        match self {
            Attitude::PerAxis { angle_rad, .. } => AttitudeAt::PerAxis(*angle_rad),
            Attitude::ThreeD { attitude, .. } => AttitudeAt::ThreeD(*attitude),
        }
    }

    fn last_stamp(&self) -> Option<i64> {
        match self {
            Attitude::PerAxis { last, .. } => last.map(|l| l.0),
            Attitude::ThreeD { last_stamp, .. } => *last_stamp,
        }
    }
}

/// What the controller needs, and when a lockstep tracker frame is due.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Needs {
    pub joints: bool,
    /// The drone's attitude and rate (`disturbance/imu`).
    pub attitude: bool,
    /// The tracker's frame period and latency, in control periods.
    pub tracker: Option<(u64, u64)>,
}

impl Needs {
    pub fn tracker_schedule(model: &TrackerModel, loop_rate_hz: f64) -> (u64, u64) {
        (
            (loop_rate_hz / model.rate_hz).round().max(1.0) as u64,
            (model.latency_s * loop_rate_hz).round() as u64,
        )
    }
}

/// One period's inputs, as [`PeriodInputs::take`] hands them over.
#[derive(Debug, Clone, PartialEq)]
pub struct Matched {
    pub joints_rad: [f64; 2],
    pub attitude: AttitudeAt,
    /// The drone's body rate at this instant, [roll, pitch, yaw] rad/s.
    pub drone_rate_rad_s: [f64; 3],
    /// Tracker frames arrived for this period: (exposure stamp, [pan, tilt] rad).
    pub frames: Vec<(i64, [f64; 2])>,
}

/// The inputs waiting to be matched with gyro samples.
#[derive(Debug, Clone)]
pub struct PeriodInputs {
    needs: Needs,
    loop_rate_hz: f64,
    joints: VecDeque<(i64, [f64; 2])>,
    /// Disturbance samples not yet integrated (they may run ahead of the gyro).
    pending_imu: VecDeque<(i64, Imu)>,
    attitude: Attitude,
    frames: VecDeque<(i64, [f64; 2])>,
    latest_frame_ns: Option<i64>,
    latest_joints: Option<[f64; 2]>,
}

impl PeriodInputs {
    /// `three_d`: the 3-D geometry, else the per-axis one with the base axes `drivers`;
    /// `plant_rate_hz` steps the integration of a stream that carries no attitude.
    pub fn new(
        needs: Needs,
        loop_rate_hz: f64,
        plant_rate_hz: f64,
        three_d: bool,
        drivers: [BodyAxis; 2],
    ) -> Self {
        let attitude = if three_d {
            Attitude::ThreeD {
                integrator: AttitudeIntegrator::level(1.0 / plant_rate_hz),
                last_stamp: None,
                attitude: UnitQuaternion::identity(),
                last_rates: [0.0; 3],
            }
        } else {
            Attitude::PerAxis {
                drivers,
                last: None,
                angle_rad: [0.0; 2],
            }
        };
        PeriodInputs {
            needs,
            loop_rate_hz,
            joints: VecDeque::new(),
            pending_imu: VecDeque::new(),
            attitude,
            frames: VecDeque::new(),
            latest_frame_ns: None,
            latest_joints: None,
        }
    }

    pub fn needs(&self) -> Needs {
        self.needs
    }

    /// A joint state arrived: [pan, tilt] encoder angles at `stamp_ns`.
    pub fn joints(&mut self, stamp_ns: i64, joints_rad: [f64; 2]) {
        if self.needs.joints {
            self.joints.push_back((stamp_ns, joints_rad));
            self.latest_joints = Some(joints_rad);
        }
    }

    /// A disturbance sample arrived (in stamp order).
    pub fn imu(&mut self, imu: Imu) {
        if self.needs.attitude {
            self.pending_imu
                .push_back((imu.header.stamp.to_nanos(), imu));
        }
    }

    /// A tracker frame arrived: the LOS error of the image exposed at `exposure_ns`.
    pub fn frame(&mut self, exposure_ns: i64, pan_tilt_rad: [f64; 2]) {
        if self.needs.tracker.is_some() {
            self.frames.push_back((exposure_ns, pan_tilt_rad));
            self.latest_frame_ns = Some(exposure_ns);
        }
    }

    /// Integrates the disturbance samples up to `t_ns`.
    fn integrate_to(&mut self, t_ns: i64) {
        while let Some((stamp, _)) = self.pending_imu.front() {
            if *stamp > t_ns + SAME_INSTANT_NS {
                break;
            }
            if let Some((stamp, imu)) = self.pending_imu.pop_front() {
                self.attitude.push(stamp, &imu);
            }
        }
    }

    /// The inputs of the gyro sample stamped `t_ns`. `exact` (sim time): only when each input
    /// of that instant is in (`None`: wait); else the newest of each (`None` only before the
    /// first joint state, when the joints are needed).
    pub fn take(&mut self, t_ns: i64, exact: bool) -> Option<Matched> {
        let same = |a: i64| (a - t_ns).abs() < SAME_INSTANT_NS;
        // Joint states older than this period are of no more use.
        while self
            .joints
            .front()
            .is_some_and(|(s, _)| *s < t_ns - SAME_INSTANT_NS)
        {
            self.joints.pop_front();
        }
        let joints_rad = if !self.needs.joints {
            [0.0; 2]
        } else if exact {
            match self.joints.front() {
                Some(&(s, j)) if same(s) => j,
                _ => return None,
            }
        } else {
            self.latest_joints?
        };
        if self.needs.attitude {
            self.integrate_to(t_ns);
            if exact && !self.attitude.last_stamp().is_some_and(same) {
                return None;
            }
        }
        if exact && let Some((per_frame, latency)) = self.needs.tracker {
            let k = (t_ns as f64 * self.loop_rate_hz / 1e9).round() as u64;
            // The latest frame delivered by now: exposed at a whole frame, `latency` ago.
            if k >= latency {
                let exposed_k = (k - latency) / per_frame * per_frame;
                let exposed_ns = (exposed_k as f64 * 1e9 / self.loop_rate_hz).round() as i64;
                if self
                    .latest_frame_ns
                    .is_none_or(|f| f < exposed_ns - SAME_INSTANT_NS)
                {
                    return None;
                }
            }
        }
        Some(Matched {
            joints_rad,
            attitude: self.attitude.now(),
            drone_rate_rad_s: self.attitude.rates(),
            frames: self.frames.drain(..).collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim_time::header;

    fn imu(t_ns: i64, rates: [f64; 3]) -> Imu {
        Imu::angular_rate_only(header(t_ns, "base_link"), rates)
    }

    fn per_axis(m: &Matched) -> [f64; 2] {
        match m.attitude {
            AttitudeAt::PerAxis(a) => a,
            AttitudeAt::ThreeD(_) => panic!("per axis expected"),
        }
    }

    const ALL: Needs = Needs {
        joints: true,
        attitude: true,
        tracker: Some((33, 50)),
    };

    #[test]
    fn on_sim_time_a_period_waits_for_each_input_of_its_instant() {
        let mut p = PeriodInputs::new(
            ALL,
            1000.0,
            10_000.0,
            false,
            [BodyAxis::Yaw, BodyAxis::Pitch],
        );
        let t = 60_000_000; // period 60: the frame exposed at period 0 is due (latency 50)
        assert_eq!(p.take(t, true), None);
        p.joints(t - 1_000_000, [9.0, 9.0]);
        p.joints(t, [0.1, 0.2]);
        assert_eq!(p.take(t, true), None, "no attitude yet");
        for n in 0..=600 {
            p.imu(imu(n * 100_000, [0.0, 2.0, 1.0]));
        }
        assert_eq!(p.take(t, true), None, "the frame of period 0 is missing");
        p.frame(0, [1e-6, -1e-6]);
        let m = p.take(t, true).unwrap();
        assert_eq!(m.joints_rad, [0.1, 0.2]);
        assert_eq!(m.frames, [(0, [1e-6, -1e-6])]);
        // 60 ms at 1 rad/s about yaw (pan), 2 rad/s about pitch (tilt): the trapezoid's sum.
        let a = per_axis(&m);
        assert!(
            (a[0] - 0.06).abs() < 1e-12 && (a[1] - 0.12).abs() < 1e-12,
            "{a:?}"
        );
        // The next period waits for its own attitude sample.
        p.joints(t + 1_000_000, [0.3, 0.4]);
        assert_eq!(p.take(t + 1_000_000, true), None);
        for n in 601..=620 {
            p.imu(imu(n * 100_000, [0.0, 2.0, 1.0]));
        }
        let m = p.take(t + 1_000_000, true).unwrap();
        let b = per_axis(&m);
        assert!((b[0] - 0.061).abs() < 1e-12, "{b:?}");
        assert!(m.frames.is_empty());
    }

    #[test]
    fn a_gap_in_the_disturbance_stream_is_not_integrated_across() {
        let needs = Needs {
            tracker: None,
            ..ALL
        };
        let mut p = PeriodInputs::new(
            needs,
            1000.0,
            10_000.0,
            false,
            [BodyAxis::Yaw, BodyAxis::Pitch],
        );
        p.joints(0, [0.0; 2]);
        p.imu(imu(0, [0.0, 0.0, 1.0]));
        p.imu(imu(1_000_000, [0.0, 0.0, 1.0]));
        // The source restarts 10 s later, and another one runs 1 s behind it.
        p.imu(imu(10_001_000_000, [0.0, 0.0, 1.0]));
        p.imu(imu(9_001_000_000, [0.0, 0.0, 1.0]));
        let m = p.take(20_000_000_000, false).unwrap();
        let a = per_axis(&m);
        assert!((a[0] - 0.001).abs() < 1e-12, "{a:?}");
    }

    #[test]
    fn on_the_wall_clock_the_newest_is_taken_and_attitude_read_from_the_ins() {
        let needs = Needs {
            tracker: None,
            ..ALL
        };
        let mut p = PeriodInputs::new(
            needs,
            1000.0,
            10_000.0,
            true,
            [BodyAxis::Yaw, BodyAxis::Pitch],
        );
        assert_eq!(p.take(5, false), None, "no encoder reading yet");
        p.joints(1, [0.5, 0.6]);
        let mut with_attitude = imu(2, [0.0; 3]);
        with_attitude.orientation_covariance = [0.0; 9];
        with_attitude.orientation = eots_msgs::geometry_msgs::Quaternion {
            x: 0.0,
            y: 0.0,
            z: (0.05f64).sin(),
            w: (0.05f64).cos(),
        };
        p.imu(with_attitude);
        let m = p.take(1_000_000, false).unwrap();
        assert_eq!(m.joints_rad, [0.5, 0.6]);
        let AttitudeAt::ThreeD(q) = m.attitude else {
            panic!("3-D")
        };
        assert!((q.angle() - 0.1).abs() < 1e-12);
    }
}
