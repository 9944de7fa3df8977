//! The simulated pan/tilt gimbal (paper §2.4): stick-slip plant per axis dragged by the drone's
//! rate (each axis on its base axis, or both in 3-D with the config's `kinematics`), motor
//! torque from `gimbal/effort_command`, payload gyro and encoders out. Being a simulator it
//! also publishes the true LOS error, and a video tracker's frames when the config's pointing
//! loop has a tracker.
//!
//! Two drivers over the same plant (`eots_nodes::plant::SimulatedGimbal` over the simulation's
//! own axes, and the DDS-free bookkeeping in `eots_nodes::plant`): [`realtime`] paces the loop by the wall clock, as a
//! gimbal on hardware; [`lockstep`] publishes `/clock` and advances one control period only when
//! the controller's command for that period and the disturbance samples it spans have arrived:
//! deterministic, faster than real time, and bit for bit the in-process `eots simulate` of the
//! same config.

mod lockstep;
mod realtime;

use std::sync::Arc;

use eots_core::gimbal_config::GimbalConfig;
use eots_msgs::eots_msgs::LosError;
use eots_msgs::geometry_msgs::Vector3Stamped;
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::Float64MultiArray;
use eots_nodes::base_stream::BaseStream;
use eots_nodes::config;
use eots_nodes::contract::axes::{payload_gyro, tracker_error};
use eots_nodes::contract::topics;
use eots_nodes::input_guard;
use eots_nodes::params::{self, ParamSpec};
use eots_nodes::plant::{PeriodOutputs, SimulatedGimbal};
use eots_nodes::runtime::{NodeError, RosNode, run_node};
use eots_nodes::sim_time::header;
use eots_nodes::wait::Waiter;
use ros2_client::{Publisher, Subscription};

const NAME: &str = "gimbal_plant";

fn specs() -> Vec<ParamSpec> {
    vec![
        params::string(
            "config_file",
            "",
            "gimbal config YAML (\"\": the embedded paper config)",
        ),
        params::boolean(
            "lockstep",
            false,
            "advance only when the period's command has arrived; publish /clock",
        ),
        params::double(
            "duration_s",
            0.0,
            "stop after this simulated time, s (0: run until stopped)",
        )
        .range(0.0, 1e7),
        params::boolean(
            "base_at_rest",
            false,
            "a gimbal on a bench: the base does not move, disturbance/imu is not read",
        ),
        params::double(
            "watchdog_timeout_s",
            0.05,
            "no command for this long: zero torque, s",
        )
        .range(1e-3, 60.0)
        .live(),
        params::double(
            "clock_period_s",
            0.01,
            "lockstep: publish /clock every this much sim time (rounded to whole periods; 0: every period), and at once whenever the plant waits for disturbance samples, s",
        )
        .range(0.0, 10.0),
        params::double(
            "lockstep_timeout_s",
            10.0,
            "lockstep: give up when a command or disturbance sample is this late, s",
        )
        .range(0.1, 3600.0),
        params::string(
            "payload_frame_id",
            "gimbal_payload",
            "frame of the payload gyro",
        ),
        params::string(
            "stats_path",
            "",
            "write the loop timing figures as JSON here (real time: latency, missed cycles; lockstep: steps/s)",
        ),
        input_guard::max_jump_param(),
    ]
}

/// What the plant publishes each period.
struct Outputs {
    clock: Publisher<Clock>,
    gyro: Publisher<Imu>,
    joints: Publisher<JointState>,
    los: Publisher<LosError>,
    tracker: Publisher<Vector3Stamped>,
    frame: String,
    loop_rate_hz: f64,
    /// The instant of period 0, ns (0 on sim time): tracker exposures are stamped from it.
    origin_ns: i64,
}

impl Outputs {
    /// The period starting at `t_ns`: the tracker frames delivered now, then the encoders
    /// and the LOS, then the gyro sample the controller answers (in lockstep it waits for the
    /// others of its period, whatever order they arrive in).
    fn publish(&self, t_ns: i64, period: &PeriodOutputs) {
        for (exposure_k, angles) in &period.tracker_frames {
            let exposed_ns =
                self.origin_ns + (*exposure_k as f64 * 1e9 / self.loop_rate_hz).round() as i64;
            let _ = self
                .tracker
                .publish(tracker_error(header(exposed_ns, &self.frame), *angles));
        }
        let _ = self
            .joints
            .publish(period.state.joint_state(header(t_ns, "")));
        let _ = self
            .los
            .publish(period.state.los_error(header(t_ns, &self.frame)));
        let _ = self
            .gyro
            .publish(payload_gyro(header(t_ns, &self.frame), period.gyro_rad_s));
    }
}

/// What either driver runs on.
struct Plant {
    node: RosNode,
    cfg: GimbalConfig,
    /// Periods to run (0: until stopped).
    periods: u64,
    /// Torque limits, [pan, tilt] N·m.
    limits: [f64; 2],
    base_sub: BaseStream,
    effort_sub: Subscription<Float64MultiArray>,
    waiter: Waiter,
    out: Outputs,
}

/// The simulated gimbal at rest on a base turning at `initial_body_rad_s`; `delay_samples`
/// overrides the config's computation delay (real time: the transport is the delay).
fn gimbal(
    cfg: &GimbalConfig,
    initial_body_rad_s: [f64; 3],
    delay_samples: Option<u32>,
) -> Result<SimulatedGimbal, NodeError> {
    Ok(SimulatedGimbal::new(
        cfg,
        initial_body_rad_s,
        delay_samples,
    )?)
}

fn main() {
    run_node(NAME, run)
}

fn run() -> Result<(), NodeError> {
    let loaded = config::load_from_args(NAME).map_err(NodeError)?;
    let cfg: GimbalConfig = loaded.config.clone();
    let mut node = RosNode::start(NAME, &specs(), Arc::new(|_, _| Ok(())))?;
    let lockstep = node.param_bool("lockstep");
    let duration_s = node.param_f64("duration_s");
    let periods = (duration_s * cfg.loop_rate_hz).round() as u64;

    let mut effort_sub = node.subscription::<Float64MultiArray>(
        topics::EFFORT,
        Float64MultiArray::TYPE_NAME,
        topics::loop_stream_reader(lockstep),
    )?;
    let mut base_sub = BaseStream::subscribe(&mut node, topics::loop_stream_reader(lockstep))?;
    let qos = |name: &str| topics::offered_qos(name, lockstep);
    let out = Outputs {
        clock: node.publisher::<Clock>(topics::CLOCK, qos(topics::CLOCK))?,
        gyro: node.publisher::<Imu>(topics::GYRO, qos(topics::GYRO))?,
        joints: node.publisher::<JointState>(topics::JOINT_STATES, qos(topics::JOINT_STATES))?,
        los: node.publisher::<LosError>(topics::LOS_ERROR, qos(topics::LOS_ERROR))?,
        tracker: node
            .publisher::<Vector3Stamped>(topics::TRACKER_ERROR, qos(topics::TRACKER_ERROR))?,
        frame: node.param_string("payload_frame_id"),
        loop_rate_hz: cfg.loop_rate_hz,
        origin_ns: 0,
    };
    let mut waiter = Waiter::new()?;
    waiter.watch(&mut effort_sub)?;
    // Lockstep waits for the disturbance samples of a period; real time reads the newest at each
    // period's start and must not wake for each of them: at the plant rate (10 kHz) those
    // wake-ups, under SCHED_FIFO, took most of a core from the nodes beside the loop (the
    // recorder and the analyzer fell behind and lost samples).
    if lockstep {
        base_sub.watch(&mut waiter)?;
    }
    node.info(&format!(
        "{}: {} mode, {}, loop {} Hz, plant {} Hz, {}",
        loaded.name,
        if lockstep { "lockstep" } else { "real-time" },
        match &cfg.kinematics {
            None => "each axis on its base axis".to_string(),
            Some(k) => format!(
                "3-D, pointed pan {} rad, tilt {} rad",
                k.pan_rad, k.tilt_rad
            ),
        },
        cfg.loop_rate_hz,
        cfg.plant_rate_hz,
        if periods > 0 {
            format!("{duration_s} s")
        } else {
            "until stopped".into()
        }
    ));
    let limits = [
        cfg.pan.actuator.torque_limit_nm,
        cfg.tilt.actuator.torque_limit_nm,
    ];
    let mut plant = Plant {
        node,
        cfg,
        periods,
        limits,
        base_sub,
        effort_sub,
        waiter,
        out,
    };
    if lockstep {
        lockstep::run(&mut plant)
    } else {
        realtime::run(&mut plant)
    }
}
