//! The simulated pan/tilt gimbal (paper §2.4): stick-slip plant per axis dragged by the drone's
//! rate, motor torque from `gimbal/effort_command`, payload gyro out. Being a simulator it also
//! publishes the true LOS error.
//!
//! Two drivers over the same plant (`eots_core::simulate::AxisSim`, and the DDS-free
//! bookkeeping in `eots_nodes::plant`): [`realtime`] paces the loop by the wall clock, as a
//! gimbal on hardware; [`lockstep`] publishes `/clock` and advances one control period only when
//! the controller's command for that period and the disturbance samples it spans have arrived:
//! deterministic, faster than real time, and bit for bit the in-process `eots simulate` of the
//! same config.

mod lockstep;
mod realtime;

use std::sync::Arc;

use eots_core::gimbal_config::{GimbalAxis, GimbalConfig};
use eots_core::simulate::AxisSim;
use eots_core::streams;
use eots_msgs::eots_msgs::LosError;
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::Float64MultiArray;
use eots_nodes::config;
use eots_nodes::contract::axes::{GimbalState, payload_gyro};
use eots_nodes::contract::topics;
use eots_nodes::input_guard;
use eots_nodes::params::{self, ParamSpec};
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
    frame: String,
}

impl Outputs {
    /// The period starting at `t_ns`: the gyro samples, and the axes as they are now.
    fn publish(&self, t_ns: i64, gyro: [f64; 2], sims: &[AxisSim]) {
        let _ = self
            .gyro
            .publish(payload_gyro(header(t_ns, &self.frame), gyro));
        let now = GimbalState::of_sims(sims);
        let _ = self.joints.publish(now.joint_state(header(t_ns, "")));
        let _ = self.los.publish(now.los_error(header(t_ns, &self.frame)));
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
    base_sub: Subscription<Imu>,
    effort_sub: Subscription<Float64MultiArray>,
    waiter: Waiter,
    out: Outputs,
}

/// Both axes at rest on a base turning at `initial_base_rad_s`; `delay_samples` overrides the
/// config's computation delay (real time: the transport is the delay).
fn axes(
    cfg: &GimbalConfig,
    initial_base_rad_s: [f64; 2],
    delay_samples: Option<u32>,
) -> Result<Vec<AxisSim>, NodeError> {
    let mut sims = Vec::new();
    for (i, &axis) in GimbalAxis::ALL.iter().enumerate() {
        let mut l = cfg.axis_loop(axis);
        if let Some(d) = delay_samples {
            l.delay_samples = d;
        }
        sims.push(AxisSim::new(
            &l,
            &cfg.timing(),
            initial_base_rad_s[i],
            cfg.simulation.seed,
            streams::gyro_noise(axis),
        )?);
    }
    Ok(sims)
}

fn main() {
    run_node(NAME, run)
}

fn run() -> Result<(), NodeError> {
    let loaded = config::load_from_args(NAME).map_err(NodeError)?;
    config::per_axis_model(&loaded).map_err(NodeError)?;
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
    let mut base_sub = node.subscription::<Imu>(
        topics::BASE_IMU,
        Imu::TYPE_NAME,
        topics::loop_stream_reader(lockstep),
    )?;
    let qos = |name: &str| topics::offered_qos(name, lockstep);
    let out = Outputs {
        clock: node.publisher::<Clock>(topics::CLOCK, qos(topics::CLOCK))?,
        gyro: node.publisher::<Imu>(topics::GYRO, qos(topics::GYRO))?,
        joints: node.publisher::<JointState>(topics::JOINT_STATES, qos(topics::JOINT_STATES))?,
        los: node.publisher::<LosError>(topics::LOS_ERROR, qos(topics::LOS_ERROR))?,
        frame: node.param_string("payload_frame_id"),
    };
    let mut waiter = Waiter::new()?;
    waiter.watch(&mut effort_sub)?;
    waiter.watch(&mut base_sub)?;
    node.info(&format!(
        "{}: {} mode, loop {} Hz, plant {} Hz, {}",
        loaded.name,
        if lockstep { "lockstep" } else { "real-time" },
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
