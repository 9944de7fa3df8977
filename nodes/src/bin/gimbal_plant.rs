//! The simulated pan/tilt gimbal (paper §2.4): stick-slip plant per axis dragged by the drone's
//! rate, motor torque from `gimbal/effort_command`, payload gyro out. Being a simulator it also
//! publishes the true LOS error.
//!
//! Real-time mode paces the loop by the wall clock, as a gimbal on hardware. Lockstep mode
//! publishes `/clock` and advances one control period only when the controller's command for
//! that period and the disturbance samples it spans have arrived: deterministic, faster than
//! real time, and bit for bit the in-process `eots simulate` of the same config.

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::{Duration, Instant};

use eots_core::gimbal_config::{GimbalAxis, GimbalConfig};
use eots_core::simulate::AxisSim;
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::eots_msgs::LosError;
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::Float64MultiArray;
use eots_nodes::input_guard::{self, StampGuard, Verdict};
use eots_nodes::params::{self, ParamSpec};
use eots_nodes::runtime::{BackgroundStats, NodeError, RosNode, run_node, write_stats};
use eots_nodes::sim_time::{header, wall_ns};
use eots_nodes::wait::Waiter;
use eots_nodes::{config, topics};
use ros2_client::Publisher;

const NAME: &str = "gimbal_plant";

/// Lockstep: how often `/clock` is repeated while the plant waits for a command.
const CLOCK_REPEAT: Duration = Duration::from_millis(100);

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

/// Disturbance samples at the plant rate, by index, for both gimbal axes.
struct BaseBuffer {
    /// Index of `values.front()`.
    first: u64,
    values: VecDeque<[f64; 2]>,
    rate_hz: f64,
    body_index: [usize; 2],
}

impl BaseBuffer {
    /// The sample index a stamp stands for, if it lies on the plant grid.
    fn index(&self, t_ns: i64) -> Option<u64> {
        let x = t_ns as f64 * 1e-9 * self.rate_hz;
        let n = x.round();
        ((x - n).abs() < 1e-3 && n >= 0.0).then_some(n as u64)
    }

    fn push(&mut self, imu: &Imu) -> Result<(), String> {
        let w = &imu.angular_velocity;
        let body = [w.x, w.y, w.z];
        let v = [body[self.body_index[0]], body[self.body_index[1]]];
        if !v.iter().all(|x| x.is_finite()) {
            return Err("disturbance sample with NaN/Inf refused".into());
        }
        let t = imu.header.stamp.to_nanos();
        let n = self.index(t).ok_or_else(|| {
            format!(
                "disturbance stamp {t} ns is not on the {} Hz plant grid",
                self.rate_hz
            )
        })?;
        let next = self.first + self.values.len() as u64;
        if n != next {
            return Err(format!(
                "disturbance sample {n} arrived, {next} expected (gap or time jump)"
            ));
        }
        self.values.push_back(v);
        Ok(())
    }

    /// Samples `from..=to` of one axis, if all are here.
    fn span(&self, axis: usize, from: u64, to: u64) -> Option<Vec<f64>> {
        if from < self.first || to >= self.first + self.values.len() as u64 {
            return None;
        }
        Some(
            (from..=to)
                .map(|n| self.values[(n - self.first) as usize][axis])
                .collect(),
        )
    }

    fn drop_before(&mut self, n: u64) {
        while self.first < n && !self.values.is_empty() {
            self.values.pop_front();
            self.first += 1;
        }
    }
}

struct Outputs {
    clock: Publisher<Clock>,
    gyro: Publisher<Imu>,
    joints: Publisher<JointState>,
    los: Publisher<LosError>,
    frame: String,
}

impl Outputs {
    fn publish(
        &self,
        t_ns: i64,
        gyro: [f64; 2],
        sims: &[AxisSim],
        base_angle: [f64; 2],
        base_rate: [f64; 2],
    ) {
        let mut imu = Imu::angular_rate_only(header(t_ns, &self.frame), [0.0, gyro[1], gyro[0]]);
        imu.angular_velocity.x = 0.0;
        let _ = self.gyro.publish(imu);
        let s = [sims[0].state(), sims[1].state()];
        let torque = [
            sims[0].last_torque_and_friction_nm().0,
            sims[1].last_torque_and_friction_nm().0,
        ];
        let _ = self.joints.publish(JointState {
            header: header(t_ns, ""),
            name: vec!["pan".into(), "tilt".into()],
            position: vec![
                s[0].angle_rad - base_angle[0],
                s[1].angle_rad - base_angle[1],
            ],
            velocity: vec![
                s[0].rate_rad_s - base_rate[0],
                s[1].rate_rad_s - base_rate[1],
            ],
            effort: torque.to_vec(),
        });
        let _ = self.los.publish(LosError {
            header: header(t_ns, &self.frame),
            pan_rad: s[0].angle_rad,
            tilt_rad: s[1].angle_rad,
        });
    }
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
    let timing = cfg.timing();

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
    let out = Outputs {
        clock: node
            .publisher::<Clock>(topics::CLOCK, topics::offered_qos(topics::CLOCK, lockstep))?,
        gyro: node.publisher::<Imu>(topics::GYRO, topics::offered_qos(topics::GYRO, lockstep))?,
        joints: node.publisher::<JointState>(
            topics::JOINT_STATES,
            topics::offered_qos(topics::JOINT_STATES, lockstep),
        )?,
        los: node.publisher::<LosError>(
            topics::LOS_ERROR,
            topics::offered_qos(topics::LOS_ERROR, lockstep),
        )?,
        frame: node.param_string("payload_frame_id"),
    };
    let mut waiter = Waiter::new()?;
    waiter.watch(&mut effort_sub)?;
    waiter.watch(&mut base_sub)?;

    let limits = [
        cfg.pan.actuator.torque_limit_nm,
        cfg.tilt.actuator.torque_limit_nm,
    ];
    let mut base = BaseBuffer {
        first: 0,
        values: VecDeque::new(),
        rate_hz: cfg.plant_rate_hz,
        body_index: [cfg.pan.base_axis.index(), cfg.tilt.base_axis.index()],
    };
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
    if lockstep {
        run_lockstep(
            &mut node,
            &cfg,
            &timing,
            periods,
            limits,
            &mut base,
            &mut base_sub,
            &mut effort_sub,
            &mut waiter,
            &out,
        )
    } else {
        run_realtime(
            &mut node,
            &cfg,
            &timing,
            periods,
            limits,
            &mut base_sub,
            &mut effort_sub,
            &mut waiter,
            &out,
        )
    }
}

/// A command we accept: [pan, tilt], finite, within the configured torque limits. Anything
/// else is refused so a stray publisher cannot drive the gimbal past its limits.
fn check_command(cmd: &Float64MultiArray, limits: [f64; 2]) -> Result<[f64; 2], String> {
    if cmd.data.len() != 2 {
        return Err(format!(
            "effort command has {} values, [pan, tilt] expected",
            cmd.data.len()
        ));
    }
    let c = [cmd.data[0], cmd.data[1]];
    for i in 0..2 {
        if !c[i].is_finite() || c[i].abs() > limits[i] * (1.0 + 1e-12) {
            return Err(format!(
                "effort {:?} N·m refused: outside ±{:?} N·m or not finite",
                c, limits
            ));
        }
    }
    Ok(c)
}

#[allow(clippy::too_many_arguments)]
fn run_lockstep(
    node: &mut RosNode,
    cfg: &GimbalConfig,
    timing: &eots_core::simulate::SimTiming,
    periods: u64,
    limits: [f64; 2],
    base: &mut BaseBuffer,
    base_sub: &mut ros2_client::Subscription<Imu>,
    effort_sub: &mut ros2_client::Subscription<Float64MultiArray>,
    waiter: &mut Waiter,
    out: &Outputs,
) -> Result<(), NodeError> {
    let timeout = Duration::from_secs_f64(node.param_f64("lockstep_timeout_s"));
    let sub = (cfg.plant_rate_hz / cfg.loop_rate_hz).round() as u64;
    let drain_base = |base: &mut BaseBuffer, node: &RosNode| -> Result<(), NodeError> {
        while let Ok(Some((imu, _))) = base_sub.take() {
            base.push(&imu).map_err(|e| {
                node.error(&e);
                NodeError(e)
            })?;
        }
        Ok(())
    };
    // Wait for the first disturbance sample to build the axes at rest on the moving base.
    let start = Instant::now();
    while base.values.is_empty() {
        if !node.running() {
            return Ok(());
        }
        if start.elapsed() > timeout {
            return Err(NodeError(format!(
                "lockstep: no disturbance on {} within {timeout:?}",
                node.resolve(topics::BASE_IMU)
            )));
        }
        waiter.wait(Duration::from_millis(20));
        drain_base(base, node)?;
    }
    let mut sims = Vec::new();
    for (i, &axis) in GimbalAxis::ALL.iter().enumerate() {
        sims.push(AxisSim::new(
            &cfg.axis_loop(axis),
            timing,
            base.values[0][i],
            cfg.simulation.seed,
            16 + axis as u64,
        )?);
    }
    let mut base_angle = [0.0f64; 2];
    let mut last_command = [0.0f64; 2];
    let mut refused = 0u64;
    let started = Instant::now();
    let mut k = 0u64;
    while periods == 0 || k < periods {
        if !node.running() {
            node.warn(&format!("stopped at step {k} of {periods}"));
            return Ok(());
        }
        let t_ns = (k as f64 * 1e9 / cfg.loop_rate_hz).round() as i64;
        let clock = Clock {
            clock: Time::from_nanos(t_ns).unwrap_or_default(),
        };
        let _ = out.clock.publish(clock);
        let gyro = [sims[0].sample_gyro(), sims[1].sample_gyro()];
        let n0 = k * sub;
        let base_now = [
            base.span(0, n0, n0).map_or(0.0, |v| v[0]),
            base.span(1, n0, n0).map_or(0.0, |v| v[0]),
        ];
        out.publish(t_ns, gyro, &sims, base_angle, base_now);
        // This period's command, then the disturbance over the period.
        let wait_from = Instant::now();
        let mut last_clock = wait_from;
        let command = loop {
            match effort_sub.take() {
                Ok(Some((cmd, _))) => match check_command(&cmd, limits) {
                    Ok(c) => break c,
                    Err(e) => {
                        refused += 1;
                        if refused.is_power_of_two() {
                            node.warn(&format!("{e} ({refused} refused)"));
                        }
                        break last_command;
                    }
                },
                Ok(None) => {}
                Err(e) => node.warn(&format!("effort: {e:?}")),
            }
            if !node.running() {
                return Ok(());
            }
            if wait_from.elapsed() > timeout {
                return Err(NodeError(format!(
                    "lockstep: no effort command for step {k} on {} within {timeout:?}",
                    node.resolve(topics::EFFORT)
                )));
            }
            // Still at this step: a controller that (re)started meanwhile learns the time from
            // /clock, so it answers this period's gyro sample and none of the history before it.
            if last_clock.elapsed() > CLOCK_REPEAT {
                let _ = out.clock.publish(clock);
                last_clock = Instant::now();
            }
            waiter.wait(Duration::from_millis(20));
        };
        last_command = command;
        let spans = loop {
            drain_base(base, node)?;
            if let (Some(a), Some(b)) = (base.span(0, n0, n0 + sub), base.span(1, n0, n0 + sub)) {
                break [a, b];
            }
            if !node.running() {
                return Ok(());
            }
            if wait_from.elapsed() > timeout {
                return Err(NodeError(format!(
                    "lockstep: disturbance samples up to {} missing",
                    n0 + sub
                )));
            }
            waiter.wait(Duration::from_millis(20));
        };
        for i in 0..2 {
            // Trapezoid of the base rate: the joint angle is LOS minus the base's own angle.
            base_angle[i] += spans[i]
                .windows(2)
                .map(|w| 0.5 * (w[0] + w[1]))
                .sum::<f64>()
                / cfg.plant_rate_hz;
            sims[i].advance(command[i], &spans[i]);
        }
        base.drop_before(n0 + sub);
        k += 1;
    }
    let wall = started.elapsed().as_secs_f64();
    node.info(&format!(
        "lockstep done: {k} steps in {wall:.2} s = {:.0} steps/s ({:.1}x real time), {refused} commands refused",
        k as f64 / wall,
        k as f64 / cfg.loop_rate_hz / wall
    ));
    let path = node.param_string("stats_path");
    if !path.is_empty() {
        let stats = serde_json::json!({
            "steps": k, "wall_s": wall, "steps_per_s": k as f64 / wall,
            "realtime_factor": k as f64 / cfg.loop_rate_hz / wall, "commands_refused": refused,
        });
        write_stats(&path, &stats)?;
    }
    // Let reliable readers take the last samples before the writers go away.
    std::thread::sleep(Duration::from_millis(300));
    Ok(())
}

/// Real-time loop figures: how late the controller's answer to each gyro sample arrived.
#[derive(Debug, Default, serde::Serialize)]
struct RealtimeStats {
    periods: u64,
    missed_cycles: u64,
    commands_refused: u64,
    /// Gyro publish → effort command received, µs.
    latency_samples: usize,
    latency_p50_us: f64,
    latency_p99_us: f64,
    latency_max_us: f64,
    /// Periods that started without the answer to the previous gyro sample.
    late_commands: u64,
    /// Every time an input stream fell silent past the watchdog, in order.
    outages: Vec<Outage>,
    /// Every period that started more than 5 ms late: the plant was not running.
    overruns: Vec<Overrun>,
}

/// A period the plant started late by more than this is listed.
const OVERRUN_LISTED: Duration = Duration::from_millis(5);

#[derive(Debug, Clone, serde::Serialize)]
struct Overrun {
    /// When the late period started, s since the Unix epoch.
    at_unix_s: f64,
    late_ms: f64,
}

/// An input stream that fell silent: effort commands (torque then zero) or the disturbance
/// (base rate then zero).
#[derive(Debug, Clone, serde::Serialize)]
struct Outage {
    stream: &'static str,
    /// When the plant acted, s since the Unix epoch (wall clock: comparable across nodes).
    at_unix_s: f64,
    /// How long the stream had been silent then, ms: the watchdog time plus at most a period.
    silent_ms: f64,
    /// How long until the stream came back, s; `None` if it never did.
    lasted_s: Option<f64>,
}

/// Watches one input stream for silence longer than the watchdog.
struct StreamWatch {
    stream: &'static str,
    last_at: Option<Instant>,
    /// Index of the open outage in the stats, while silent.
    open: Option<usize>,
}

impl StreamWatch {
    fn new(stream: &'static str) -> Self {
        StreamWatch {
            stream,
            last_at: None,
            open: None,
        }
    }

    /// Whether the stream is silent now (never heard counts as silent, without an outage).
    fn silent(
        &mut self,
        timeout: Duration,
        outages: &mut Vec<Outage>,
        node: &RosNode,
        consequence: &str,
    ) -> bool {
        let Some(last) = self.last_at else {
            return true;
        };
        let silent_for = last.elapsed();
        let silent = silent_for > timeout;
        match (silent, self.open) {
            (true, None) => {
                self.open = Some(outages.len());
                outages.push(Outage {
                    stream: self.stream,
                    at_unix_s: wall_ns() as f64 * 1e-9,
                    silent_ms: silent_for.as_secs_f64() * 1e3,
                    lasted_s: None,
                });
                node.warn(&format!(
                    "watchdog: no {} for {:.1} ms, {consequence}",
                    self.stream,
                    silent_for.as_secs_f64() * 1e3
                ));
            }
            (false, Some(i)) => {
                self.open = None;
                let lasted = wall_ns() as f64 * 1e-9 - outages[i].at_unix_s;
                outages[i].lasted_s = Some(lasted);
                node.info(&format!("{} back after {lasted:.2} s", self.stream));
            }
            _ => {}
        }
        silent
    }
}

/// Take every effort command that has arrived: the newest valid one becomes the command, and
/// each arrival is matched in order with the gyro sample it answers.
struct EffortInbox {
    command: [f64; 2],
    last_at: Option<Instant>,
    refused: u64,
    sent: VecDeque<Instant>,
    latencies_us: Vec<f64>,
}

impl EffortInbox {
    fn drain(
        &mut self,
        sub: &ros2_client::Subscription<Float64MultiArray>,
        limits: [f64; 2],
        node: &RosNode,
    ) {
        while let Ok(Some((cmd, _))) = sub.take() {
            let now = Instant::now();
            if let Some(sent) = self.sent.pop_front() {
                self.latencies_us.push((now - sent).as_secs_f64() * 1e6);
            }
            match check_command(&cmd, limits) {
                Ok(c) => {
                    self.command = c;
                    self.last_at = Some(now);
                }
                Err(e) => {
                    self.refused += 1;
                    if self.refused.is_power_of_two() {
                        node.warn(&format!("{e} ({} refused)", self.refused));
                    }
                }
            }
        }
    }
}

fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

#[allow(clippy::too_many_arguments)]
fn run_realtime(
    node: &mut RosNode,
    cfg: &GimbalConfig,
    timing: &eots_core::simulate::SimTiming,
    periods: u64,
    limits: [f64; 2],
    base_sub: &mut ros2_client::Subscription<Imu>,
    effort_sub: &mut ros2_client::Subscription<Float64MultiArray>,
    waiter: &mut Waiter,
    out: &Outputs,
) -> Result<(), NodeError> {
    // The transport is the delay on real time: the command read at a period's start was computed
    // from the previous period's gyro.
    let mut sims = Vec::new();
    for &axis in &GimbalAxis::ALL {
        let mut l = cfg.axis_loop(axis);
        l.delay_samples = 0;
        sims.push(AxisSim::new(
            &l,
            timing,
            0.0,
            cfg.simulation.seed,
            16 + axis as u64,
        )?);
    }
    let body = [cfg.pan.base_axis.index(), cfg.tilt.base_axis.index()];
    let sub = sims[0].sub_steps();
    let period = Duration::from_secs_f64(1.0 / cfg.loop_rate_hz);
    let mut base_prev = [0.0f64; 2];
    let mut base_latest = [0.0f64; 2];
    let mut base_angle = [0.0f64; 2];
    let mut inbox = EffortInbox {
        command: [0.0; 2],
        last_at: None,
        refused: 0,
        sent: VecDeque::new(),
        latencies_us: Vec::new(),
    };
    let mut stats = RealtimeStats::default();
    let stats_writer = BackgroundStats::new(node.name())?;
    let mut commands = StreamWatch::new("effort command");
    let mut disturbance = StreamWatch::new("disturbance sample");
    let mut guard = StampGuard::new(node.param_f64("max_stamp_jump_s"));
    let mut next = Instant::now();
    let mut k = 0u64;
    while node.running() && (periods == 0 || k < periods) {
        while let Ok(Some((imu, _))) = base_sub.take() {
            let w = &imu.angular_velocity;
            let b = [w.x, w.y, w.z];
            let v = [b[body[0]], b[body[1]]];
            let stamp = imu.header.stamp.to_nanos();
            if !matches!(
                guard.admit(node, "disturbance sample", stamp, &v),
                Verdict::Refuse(_)
            ) {
                base_latest = v;
                disturbance.last_at = Some(Instant::now());
            }
        }
        inbox.drain(effort_sub, limits, node);
        commands.last_at = inbox.last_at;
        if !inbox.sent.is_empty() && k > 0 {
            stats.late_commands += 1;
        }
        // An answer that never came must not shift the matching of later ones.
        inbox.sent.clear();
        let watchdog = Duration::from_secs_f64(node.param_f64("watchdog_timeout_s"));
        let outages_before = (stats.outages.len(), commands.open, disturbance.open);
        let silent = commands.silent(watchdog, &mut stats.outages, node, "torque set to zero");
        let applied = if silent { [0.0; 2] } else { inbox.command };
        // A dead source must not leave the base turning at its last rate for ever.
        if disturbance.silent(
            watchdog,
            &mut stats.outages,
            node,
            "base rate taken as zero",
        ) {
            base_latest = [0.0; 2];
        }
        // An outage is written down at once, a plant killed later must not take it along, and
        // by another thread: the loop must not wait for the disk.
        if outages_before != (stats.outages.len(), commands.open, disturbance.open) {
            let path = node.param_string("stats_path");
            if !path.is_empty() {
                stats_writer.write(&path, &stats);
            }
        }
        let t_ns = wall_ns();
        let gyro = [sims[0].sample_gyro(), sims[1].sample_gyro()];
        out.publish(t_ns, gyro, &sims, base_angle, base_prev);
        inbox.sent.push_back(Instant::now());
        for i in 0..2 {
            // The base rate ramps from the last period's value to the newest sample.
            let span: Vec<f64> = (0..=sub)
                .map(|j| base_prev[i] + (base_latest[i] - base_prev[i]) * j as f64 / sub as f64)
                .collect();
            base_angle[i] += 0.5 * (base_prev[i] + base_latest[i]) / cfg.loop_rate_hz;
            sims[i].advance(applied[i], &span);
        }
        base_prev = base_latest;
        k += 1;
        next += period;
        let now = Instant::now();
        if now > next + period {
            stats.missed_cycles += 1;
            // The plant itself ran late (not scheduled, a host hiccup): told apart from a
            // stream that stalled while the plant ran.
            let late = now - next;
            if late > OVERRUN_LISTED {
                stats.overruns.push(Overrun {
                    at_unix_s: wall_ns() as f64 * 1e-9,
                    late_ms: late.as_secs_f64() * 1e3,
                });
            }
            next = now;
        }
        // Sleep to the next period, waking for each command to stamp its arrival.
        loop {
            let left = next.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            if left > Duration::from_micros(150) {
                waiter.wait(left - Duration::from_micros(100));
            } else {
                std::hint::spin_loop();
            }
            inbox.drain(effort_sub, limits, node);
        }
    }
    let mut lat = std::mem::take(&mut inbox.latencies_us);
    lat.sort_by(f64::total_cmp);
    stats.periods = k;
    stats.commands_refused = inbox.refused;
    stats.latency_samples = lat.len();
    stats.latency_p50_us = quantile(&lat, 0.5);
    stats.latency_p99_us = quantile(&lat, 0.99);
    stats.latency_max_us = lat.last().copied().unwrap_or(f64::NAN);
    node.info(&format!(
        "real-time run: {k} periods, {} missed, {} late commands; gyro to effort p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs; {} commands refused",
        stats.missed_cycles, stats.late_commands, stats.latency_p50_us, stats.latency_p99_us, stats.latency_max_us, stats.commands_refused
    ));
    let path = node.param_string("stats_path");
    if !path.is_empty() {
        write_stats(&path, &stats)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_outside_the_limits_or_shape_are_refused() {
        let limits = [0.5, 0.5];
        let cmd = |d: Vec<f64>| check_command(&Float64MultiArray::from_data(d), limits);
        assert_eq!(cmd(vec![0.1, -0.5]), Ok([0.1, -0.5]));
        assert!(cmd(vec![0.6, 0.0]).is_err());
        assert!(cmd(vec![f64::NAN, 0.0]).is_err());
        assert!(cmd(vec![0.1]).unwrap_err().contains("[pan, tilt]"));
    }

    #[test]
    fn the_base_buffer_takes_samples_on_the_plant_grid_in_order() {
        let mut b = BaseBuffer {
            first: 0,
            values: VecDeque::new(),
            rate_hz: 10_000.0,
            body_index: [2, 1],
        };
        let imu =
            |n: i64, z: f64| Imu::angular_rate_only(header(n * 100_000, "base_link"), [0.0, -z, z]);
        for n in 0..4 {
            b.push(&imu(n, n as f64)).unwrap();
        }
        assert_eq!(b.span(0, 1, 3), Some(vec![1.0, 2.0, 3.0]));
        assert_eq!(b.span(1, 1, 3), Some(vec![-1.0, -2.0, -3.0]));
        assert_eq!(b.span(0, 2, 4), None);
        assert!(b.push(&imu(5, 0.0)).unwrap_err().contains("gap"));
        let mut off_grid = imu(4, 0.0);
        off_grid.header.stamp = Time::from_nanos(450_000).unwrap();
        assert!(b.push(&off_grid).unwrap_err().contains("grid"));
        assert!(b.push(&imu(4, f64::NAN)).unwrap_err().contains("NaN"));
        b.drop_before(2);
        assert_eq!(b.first, 2);
        assert_eq!(b.span(0, 2, 3), Some(vec![2.0, 3.0]));
    }
}
