//! Bench identification through the suite's topics (paper §2.4, Eqs. 4-5): on whatever plant
//! answers on `gimbal/effort_command` → `gimbal/gyro` + `gimbal/joint_states` (our
//! `gimbal_plant` with `base_at_rest`, or a real gimbal's driver), each axis in turn runs the
//! experiments of `eots_core::identify::sequencer` — rest, breakaway ramps, sines, rate holds —
//! one command per gyro sample, sized from the nominal gimbal config (`config_file`) and kept
//! within the torque, rate and joint-angle limits. Every period goes out on
//! `identification/samples` (a bag of it is an experiment `eots identify` fits offline); the
//! fit of each axis is written to `result_path`.
//!
//! An abort (a limit crossed, no breakaway, an axis that does not stop) commands zero torque,
//! says why, writes what was finished and exits non-zero. A plant that sends no gyro sample, or
//! no joint state for one, within `answer_timeout_s` is an error, not a hang.

use std::sync::Arc;
use std::time::{Duration, Instant};

use eots_core::gimbal_config::GimbalAxis;
use eots_core::identify::fit_bench_experiment;
use eots_core::identify::sequencer::{BenchPlan, Command, ExperimentSettings, Sequencer};
use eots_msgs::eots_msgs::IdentificationSample;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::Float64MultiArray;
use eots_nodes::config;
use eots_nodes::contract::axes::{self, JOINT_NAMES};
use eots_nodes::contract::identification::{AbortRecord, IdentificationReport, to_message};
use eots_nodes::contract::topics;
use eots_nodes::params::{self, ParamSpec};
use eots_nodes::runtime::{NodeError, RosNode, run_node, write_stats};
use eots_nodes::wait::Waiter;
use ros2_client::{Publisher, Subscription};

const NAME: &str = "identifier";

/// The parameters' defaults: the core's default plan.
const PLAN: BenchPlan = BenchPlan::DEFAULT;

/// How long the last commands and samples get to reach reliable readers (the plant, a
/// recorder) before the writers go away with the process.
const LINGER: Duration = Duration::from_millis(300);

fn specs() -> Vec<ParamSpec> {
    vec![
        params::string(
            "config_file",
            "",
            "nominal gimbal config the experiments are sized from (\"\": the embedded paper config)",
        ),
        params::string("axes", "both", "axes to identify, in turn: pan, tilt or both"),
        params::double("rest_s", PLAN.rest_s, "at rest first (gyro bias and noise density), s")
            .range(0.2, 60.0),
        params::integer("ramps", PLAN.ramps as i64, "breakaway ramps, alternating in direction")
            .int_range(1, 20),
        params::double(
            "sine_rate_amplitude_rad_s",
            PLAN.sine_rate_amplitude_rad_s,
            "rate amplitude the 2/4/8 Hz sine torques are sized for on the nominal plant, rad/s",
        )
        .range(0.01, 10.0),
        params::double(
            "hold_max_rate_rad_s",
            PLAN.hold_max_rate_rad_s,
            "fastest constant-rate hold, rad/s (the others 1/2, 1/4, 1/8 of it)",
        )
        .range(0.01, 50.0),
        params::double(
            "hold_s",
            PLAN.hold_s,
            "each rate hold, each way, s (it travels hold_max_rate_rad_s * hold_s out and back)",
        )
        .range(0.05, 10.0),
        params::double(
            "max_rate_rad_s",
            PLAN.max_rate_rad_s,
            "abort when |gyro rate - bias| exceeds this, rad/s",
        )
        .range(0.01, 100.0),
        params::double(
            "max_angle_rad",
            PLAN.max_angle_rad,
            "abort when a joint moves further than this from where it started, rad",
        )
        .range(1e-4, 100.0),
        params::double(
            "max_torque_nm",
            PLAN.max_torque_nm,
            "clamp every command to this, N·m (0: the config's torque limit)",
        )
        .range(0.0, 1e3),
        params::double(
            "answer_timeout_s",
            5.0,
            "error when the plant sends no gyro sample (or no joint state for one) for this long, s",
        )
        .range(0.01, 3600.0),
        params::string(
            "result_path",
            "",
            "write the identified values and the fit's details as JSON here",
        ),
    ]
}

fn main() {
    run_node(NAME, run)
}

/// The topics the identifier works through.
struct Io {
    gyro: Subscription<Imu>,
    joints: Subscription<JointState>,
    effort: Publisher<Float64MultiArray>,
    samples: Publisher<IdentificationSample>,
    waiter: Waiter,
    /// The newest joint state: its stamp, ns, and [pan, tilt] positions, rad.
    joint: Option<(i64, [f64; 2])>,
    timeout: Duration,
}

impl Io {
    /// The next gyro sample: its header and [pan, tilt] payload rates.
    fn next_gyro(&mut self, node: &RosNode) -> Result<Option<Imu>, NodeError> {
        let since = Instant::now();
        loop {
            match self.gyro.take() {
                Ok(Some((imu, _))) => return Ok(Some(imu)),
                Ok(None) => {}
                Err(e) => node.warn(&format!("gyro: {e:?}")),
            }
            if !node.running() {
                return Ok(None);
            }
            if since.elapsed() > self.timeout {
                return Err(NodeError(format!(
                    "no gyro sample on {} for {:?}: is the plant running?",
                    node.resolve(topics::GYRO),
                    self.timeout
                )));
            }
            self.waiter.wait(Duration::from_millis(5));
        }
    }

    /// The joint positions sampled with the gyro sample stamped `stamp_ns` (or later).
    fn joints_at(&mut self, node: &RosNode, stamp_ns: i64) -> Result<Option<[f64; 2]>, NodeError> {
        let since = Instant::now();
        loop {
            while let Ok(Some((js, _))) = self.joints.take() {
                let mut pos = [f64::NAN; 2];
                for (slot, name) in pos.iter_mut().zip(JOINT_NAMES) {
                    if let Some(i) = js.name.iter().position(|n| n == name) {
                        *slot = js.position.get(i).copied().unwrap_or(f64::NAN);
                    }
                }
                self.joint = Some((js.header.stamp.to_nanos(), pos));
            }
            if let Some((t, pos)) = self.joint
                && t >= stamp_ns
            {
                return Ok(Some(pos));
            }
            if !node.running() {
                return Ok(None);
            }
            if since.elapsed() > self.timeout {
                return Err(NodeError(format!(
                    "no joint state on {} for the gyro sample at {stamp_ns} ns within {:?}",
                    node.resolve(topics::JOINT_STATES),
                    self.timeout
                )));
            }
            self.waiter.wait(Duration::from_millis(2));
        }
    }

    fn command(&self, node: &RosNode, torque: [f64; 2]) {
        if let Err(e) = self
            .effort
            .publish(Float64MultiArray::from_data(torque.to_vec()))
        {
            node.warn(&format!("effort publish failed: {e:?}"));
        }
    }
}

fn run() -> Result<(), NodeError> {
    let loaded = config::load_from_args(NAME).map_err(NodeError)?;
    let cfg = loaded.config.clone();
    let mut node = RosNode::start(NAME, &specs(), Arc::new(|_, _| Ok(())))?;
    let which: Vec<GimbalAxis> = match node.param_string("axes").as_str() {
        "both" => GimbalAxis::ALL.to_vec(),
        "pan" => vec![GimbalAxis::Pan],
        "tilt" => vec![GimbalAxis::Tilt],
        other => {
            return Err(NodeError(format!(
                "axes {other:?}: must be pan, tilt or both"
            )));
        }
    };
    let sim = node.use_sim_time();
    let mut io = Io {
        gyro: node.subscription::<Imu>(
            topics::GYRO,
            Imu::TYPE_NAME,
            topics::loop_stream_reader(sim),
        )?,
        joints: node.subscription::<JointState>(
            topics::JOINT_STATES,
            JointState::TYPE_NAME,
            topics::reader_of(&topics::state_stream(sim), 100_000),
        )?,
        effort: node.publisher::<Float64MultiArray>(
            topics::EFFORT,
            topics::offered_qos(topics::EFFORT, sim),
        )?,
        samples: node.publisher::<IdentificationSample>(
            topics::IDENTIFICATION_SAMPLES,
            topics::offered_qos(topics::IDENTIFICATION_SAMPLES, sim),
        )?,
        waiter: Waiter::new()?,
        joint: None,
        timeout: Duration::from_secs_f64(node.param_f64("answer_timeout_s")),
    };
    io.waiter.watch(&mut io.gyro)?;
    io.waiter.watch(&mut io.joints)?;
    let mut report = IdentificationReport {
        nominal_config: loaded.name.clone(),
        loop_rate_hz: cfg.loop_rate_hz,
        ..Default::default()
    };
    let result_path = node.param_string("result_path");
    let finish = |report: &IdentificationReport| -> Result<(), NodeError> {
        if !result_path.is_empty() {
            write_stats(&result_path, report)?;
        }
        Ok(())
    };
    let plan = BenchPlan {
        rest_s: node.param_f64("rest_s"),
        ramps: node.param_i64("ramps") as usize,
        sine_rate_amplitude_rad_s: node.param_f64("sine_rate_amplitude_rad_s"),
        hold_max_rate_rad_s: node.param_f64("hold_max_rate_rad_s"),
        hold_s: node.param_f64("hold_s"),
        max_rate_rad_s: node.param_f64("max_rate_rad_s"),
        max_angle_rad: node.param_f64("max_angle_rad"),
        max_torque_nm: node.param_f64("max_torque_nm"),
    };
    for axis in which {
        let settings = ExperimentSettings::planned(cfg.axis(axis), cfg.loop_rate_hz, &plan);
        let mut seq = Sequencer::new(settings).map_err(|e| NodeError(e.to_string()))?;
        node.info(&format!(
            "identifying {}, experiments sized from {}, at most {:.0} s",
            axis.name(),
            loaded.name,
            seq.longest_periods() as f64 / cfg.loop_rate_hz
        ));
        let i = axis as usize;
        // Stopped by SIGINT/SIGTERM (a Ctrl-C, `eots identify --live` gone): zero torque, and
        // a result that says the experiment is unfinished, so nobody takes it for a fit.
        let stopped = |io: &Io, report: &mut IdentificationReport, seq: &Sequencer| {
            io.command(&node, [0.0; 2]);
            let during = seq
                .samples()
                .last()
                .map_or("its start".to_string(), |s| s.phase.to_string());
            let reason = format!("stopped by a signal during {during}");
            node.warn(&format!("{}: {reason}, zero torque commanded", axis.name()));
            report.aborted = Some(AbortRecord {
                axis: axis.name().to_string(),
                reason,
            });
            let written = finish(report);
            std::thread::sleep(LINGER);
            written
        };
        loop {
            let Some(imu) = io.next_gyro(&node)? else {
                return stopped(&io, &mut report, &seq);
            };
            let stamp = imu.header.stamp.to_nanos();
            let Some(joints) = io.joints_at(&node, stamp)? else {
                return stopped(&io, &mut report, &seq);
            };
            let rates = axes::payload_rates(&imu);
            let command = seq.step(rates[i], joints[i]);
            let mut torque = [0.0; 2];
            if let Command::Torque(t) = command {
                torque[i] = t;
            }
            io.command(&node, torque);
            if let Some(s) = seq.samples().last() {
                let _ = io.samples.publish(to_message(imu.header.clone(), axis, s));
            }
            match command {
                Command::Torque(_) => {}
                Command::Done => break,
                Command::Aborted(why) => {
                    node.error(&format!(
                        "{} aborted, zero torque commanded: {why}",
                        axis.name()
                    ));
                    report.aborted = Some(AbortRecord {
                        axis: axis.name().to_string(),
                        reason: why.to_string(),
                    });
                    finish(&report)?;
                    // The zero torque and the abort's sample must reach the plant and the bag.
                    std::thread::sleep(LINGER);
                    return Err(NodeError(format!("{} aborted: {why}", axis.name())));
                }
            }
        }
        let fit = fit_bench_experiment(seq.samples(), cfg.loop_rate_hz)
            .map_err(|e| NodeError(format!("{}: {e}", axis.name())))?;
        node.info(&format!(
            "{}: inertia {:.6} kg·m², breakaway {:.6} N·m, Coulomb {:.6} N·m, viscous {:.6} N·m·s/rad ({:.1} s)",
            axis.name(),
            fit.inertia_kg_m2,
            fit.static_nm,
            fit.coulomb_nm,
            fit.viscous_nm_s_per_rad,
            fit.fit.durations_s.total_s
        ));
        report.axes.insert(axis.name().to_string(), fit);
    }
    io.command(&node, [0.0; 2]);
    finish(&report)?;
    node.info("identification done, zero torque commanded");
    std::thread::sleep(LINGER);
    Ok(())
}
