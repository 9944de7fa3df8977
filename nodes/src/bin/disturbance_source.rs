//! The drone's angular rate as `sensor_msgs/msg/Imu` (frame `base_link`, FLU), from
//! - `synth`: the standardized profile of the gimbal config (paper Eq. 3, seeded), at the plant
//!   rate, the same bits as the in-process simulation;
//! - `replay`: a flight log (MCAP, rosbag2 folder, .db3, EuRoC CSV, PX4 ULog) at its recorded
//!   timing, with a rate factor, start offset and loop;
//! - `relay`: a live topic of the drone stack, any `sensor_msgs/msg/Imu` or PX4's
//!   `px4_msgs/msg/VehicleAngularVelocity` (FRD, turned into FLU) with PX4's best-effort QoS,
//!   and with it PX4's `VehicleAttitude` as the `orientation` (FRD/NED turned into FLU/ENU).
//!
//! `synth` publishes ahead of `/clock` (lockstep) or of the wall clock (real time) by
//! `lookahead_s`, so the plant never waits on it, never runs away from it, and in real time
//! turns its base as the stamped rates say when they say it. A replayed or relayed stream
//! arrives after its stamps: there the real-time plant holds the newest sample.

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use eots_core::gimbal_config::GimbalConfig;
use eots_core::kinematics::AttitudeIntegrator;
use eots_core::series::RateSeries;
use eots_core::synth::{SineStream, SynthMethod, synthesize};
use eots_msgs::px4_msgs::{VehicleAngularVelocity, VehicleAttitude};
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::sensor_msgs::Imu;
use eots_nodes::base_stream::BaseStreamOut;
use eots_nodes::config;
use eots_nodes::contract::{axes, topics};
use eots_nodes::input_guard::{self, StampGuard, Verdict};
use eots_nodes::params::{self, ParamSpec};
use eots_nodes::runtime::{NodeError, RosNode, run_node};
use eots_nodes::sim_time::{NodeClock, header, wall_ns};
use eots_nodes::wait::Waiter;
use ros2_client::{ParameterValue, Publisher};

const NAME: &str = "disturbance_source";

fn specs() -> Vec<ParamSpec> {
    vec![
        params::string("mode", "synth", "synth, replay or relay"),
        params::string(
            "config_file",
            "",
            "synth: gimbal config YAML with the profile (\"\": embedded paper)",
        ),
        params::double(
            "rate_hz",
            0.0,
            "synth: output rate, Hz (0: the config's plant rate)",
        )
        .range(0.0, 1e6),
        params::integer(
            "seed",
            -1,
            "synth: seed (-1: the config's disturbance seed)",
        ),
        params::double(
            "duration_s",
            0.0,
            "stop after this much signal time, s (0: endless)",
        )
        .range(0.0, 1e9),
        params::integer(
            "batch_samples",
            -1,
            "synth: samples per eots_msgs/ImuBatch on disturbance/imu_batch (0: each sample its own sensor_msgs/Imu on disturbance/imu; -1: one control period of the config per batch on sim time, 0 on the wall clock)",
        )
        .int_range(-1, 1_000_000),
        params::double(
            "lookahead_s",
            0.02,
            "synth: publish this far ahead of /clock (sim time) or of the wall clock (real time: a real-time plant then has the drone's rate of its coming period when that period starts), s",
        )
        .range(1e-4, 10.0),
        params::string("bag", "", "replay: flight log path"),
        params::string(
            "bag_topic",
            "",
            "replay: Imu topic in the bag (\"\": the only one)",
        ),
        params::double("rate_factor", 1.0, "replay: playback speed").range(1e-3, 1e3),
        params::double(
            "start_offset_s",
            0.0,
            "replay: skip this much of the log, s",
        )
        .range(0.0, 1e9),
        params::boolean("loop", false, "replay: start over at the end"),
        params::boolean(
            "publish_clock",
            false,
            "replay: publish /clock from the log's time",
        ),
        params::string(
            "stamps",
            "now",
            "replay: now (header stamped when published, frame_id set) or recorded (bag messages exactly as recorded, as ros2 bag play)",
        ),
        params::double(
            "wait_for_reader_s",
            5.0,
            "replay, and synth in real time: wait this long for a matched reader before starting, s",
        )
        .range(0.0, 3600.0),
        params::double(
            "start_delay_s",
            0.5,
            "replay, and synth in real time: then wait this long, so the reader's side of the match completes too and the other readers match, s",
        )
        .range(0.0, 3600.0),
        params::string(
            "input_topic",
            topics::PX4_ANGULAR_VELOCITY,
            "relay: topic to relay",
        ),
        params::string(
            "input_type",
            "px4",
            "relay: px4 (VehicleAngularVelocity) or imu (sensor_msgs/Imu)",
        ),
        params::string(
            "attitude_topic",
            topics::PX4_ATTITUDE,
            "relay px4: PX4's VehicleAttitude, relayed as Imu.orientation in FLU/ENU (\"\": none, orientation unknown)",
        ),
        params::string("frame_id", "base_link", "frame of the published Imu"),
        input_guard::max_jump_param(),
    ]
}

fn validate(name: &str, value: &ParameterValue) -> Result<(), String> {
    match (name, value) {
        ("mode", ParameterValue::String(m))
            if !["synth", "replay", "relay"].contains(&m.as_str()) =>
        {
            Err(format!(
                "parameter 'mode' must be synth, replay or relay, got {m:?}"
            ))
        }
        ("stamps", ParameterValue::String(m)) if !["now", "recorded"].contains(&m.as_str()) => Err(
            format!("parameter 'stamps' must be now or recorded, got {m:?}"),
        ),
        ("input_type", ParameterValue::String(m)) if !["px4", "imu"].contains(&m.as_str()) => Err(
            format!("parameter 'input_type' must be px4 or imu, got {m:?}"),
        ),
        _ => Ok(()),
    }
}

fn main() {
    run_node(NAME, run)
}

fn run() -> Result<(), NodeError> {
    let mut node = RosNode::start(NAME, &specs(), Arc::new(validate))?;
    let mode = node.param_string("mode");
    if mode == "synth" {
        return synth(&mut node);
    }
    let mut out = BaseStreamOut::advertise(&mut node, 0)?;
    match mode.as_str() {
        "replay" => replay(&mut node, &mut out),
        _ => relay(&mut node, &mut out),
    }
}

/// Samples per message `batch_samples` asks for (`-1`: one control period of `cfg` on sim time,
/// one on the wall clock; 0: one, as a `sensor_msgs/Imu`).
fn batch_size(node: &RosNode, cfg: &GimbalConfig) -> usize {
    match node.param_i64("batch_samples") {
        -1 if node.use_sim_time() => {
            (cfg.plant_rate_hz / cfg.loop_rate_hz).round().max(1.0) as usize
        }
        n if n > 0 => n as usize,
        _ => 0,
    }
}

/// A block-wise generator of the three body axes.
enum Generator {
    Sines([SineStream; 3], [Vec<f64>; 3]),
    /// One synthesized period, played in a loop (the random-phase signal is periodic).
    Periodic([Vec<f64>; 3]),
}

impl Generator {
    fn sample(&mut self, n: usize) -> [f64; 3] {
        match self {
            Generator::Sines(streams, buf) => {
                while buf[0].len() <= n {
                    for (s, b) in streams.iter_mut().zip(buf.iter_mut()) {
                        s.append_block(b);
                    }
                }
                [buf[0][n], buf[1][n], buf[2][n]]
            }
            Generator::Periodic(p) => {
                let i = n % p[0].len();
                [p[0][i], p[1][i], p[2][i]]
            }
        }
    }
}

fn synth(node: &mut RosNode) -> Result<(), NodeError> {
    let loaded = config::load(&node.param_string("config_file")).map_err(NodeError)?;
    let cfg = &loaded.config;
    let mut out = BaseStreamOut::advertise(node, batch_size(node, cfg))?;
    let rate_hz = match node.param_f64("rate_hz") {
        r if r > 0.0 => r,
        _ => cfg.plant_rate_hz,
    };
    let seed = match node.param_i64("seed") {
        s if s >= 0 => s as u64,
        _ => cfg.disturbance.seed,
    };
    let axes = &loaded.profile.axes;
    let body = |i: usize| eots_core::series::BodyAxis::ALL[i];
    let bands = |i: usize| &axes.get(body(i)).bands;
    let stream = |i: usize| eots_core::streams::disturbance(body(i));
    let mut generator = match cfg.disturbance.method {
        SynthMethod::Sines => {
            let s = |i: usize| {
                SineStream::new(bands(i), rate_hz, seed, stream(i))
                    .map_err(|e| NodeError(e.to_string()))
            };
            Generator::Sines([s(0)?, s(1)?, s(2)?], Default::default())
        }
        SynthMethod::RandomPhase => {
            let period_s = cfg.simulation.duration_s.max(1.0);
            let s = |i: usize| {
                synthesize(
                    bands(i),
                    period_s,
                    rate_hz,
                    seed,
                    stream(i),
                    SynthMethod::RandomPhase,
                )
                .map(|x| x.samples)
                .map_err(|e| NodeError(e.to_string()))
            };
            Generator::Periodic([s(0)?, s(1)?, s(2)?])
        }
    };
    let duration_s = node.param_f64("duration_s");
    let last = (duration_s > 0.0).then(|| (duration_s * rate_hz).round() as usize);
    let frame = node.param_string("frame_id");
    let mut waiter = Waiter::new()?;
    let mut clock = NodeClock::new(node, &mut waiter)?;
    node.info(&format!(
        "synthesizing {} ({}, seed {seed}) at {rate_hz} Hz on {}{}{}",
        loaded.name,
        cfg.disturbance.method.name(),
        node.resolve(out.topic()),
        match out.samples_per_message() {
            1 => String::new(),
            n => format!(", {n} samples per message"),
        },
        if clock.is_sim() {
            ", ahead of /clock"
        } else {
            ", paced by the wall clock"
        }
    ));
    let stamp = |n: usize| (n as f64 * 1e9 / rate_hz).round() as i64;
    // The drone's attitude, integrated from the synthesized rates: level and facing the world's
    // x at t = 0 (what a pointing loop reads from an INS).
    let mut attitude = AttitudeIntegrator::level(1.0 / rate_hz);
    let lookahead_ns = (node.param_f64("lookahead_s") * 1e9) as i64;
    if !clock.is_sim() {
        // Every reader must take the stream from its first sample: the plant's base and the
        // controller's INS each integrate the drone's angle from there (a volatile stream
        // gives a late reader only what comes after it matched).
        wait_for_readers(node, &out, "synthesizing");
    }
    // In real time each sample is published `lookahead_s` before its stamp, the first too.
    let start_wall = wall_ns() + lookahead_ns;
    let start = Instant::now();
    if !clock.is_sim() {
        // The drone at rest (and level) one sample before it moves: a reader that integrates
        // the stream (the plant's base, the controller's INS) then integrates the same first
        // step, from rest, whatever instant its own grid puts between the two samples.
        let at_rest = header(start_wall - stamp(1), &frame);
        let level = attitude.push_xyzw([0.0; 3]);
        let _ = out.push(Imu::attitude_and_rate(at_rest, level, [0.0; 3]));
    }
    let mut n = 0usize;
    while node.running() && last.is_none_or(|l| n <= l) {
        // Publish everything due: up to /clock plus the lookahead, or the wall time elapsed; a
        // batch whole once its first sample is due.
        let due_ns = if clock.is_sim() {
            clock.now_ns().unwrap_or(0) + lookahead_ns
        } else {
            start.elapsed().as_nanos() as i64
        };
        while (stamp(n) <= due_ns || out.holds_samples())
            && last.is_none_or(|l| n <= l)
            && node.running()
        {
            let t = if clock.is_sim() {
                stamp(n)
            } else {
                start_wall + stamp(n)
            };
            let rate = generator.sample(n);
            let q = attitude.push_xyzw(rate);
            let msg = Imu::attitude_and_rate(header(t, &frame), q, rate);
            if let Err(e) = out.push(msg) {
                node.warn(&format!("publish failed: {e}"));
            }
            n += 1;
        }
        if clock.is_sim() {
            waiter.wait(Duration::from_millis(50));
        } else {
            std::thread::sleep(Duration::from_micros(500));
        }
    }
    if let Err(e) = out.flush() {
        node.warn(&format!("publish failed: {e}"));
    }
    node.info(&format!("published {n} samples"));
    linger(node);
    Ok(())
}

/// Waits for a matched reader (`wait_for_reader_s`), then `start_delay_s`: the writer has matched
/// the reader, the reader may not have matched the writer yet (samples it does not take before
/// this process ends are lost with the writer's history), and the other readers started with it
/// match meanwhile.
fn wait_for_readers(node: &RosNode, out: &BaseStreamOut, doing: &str) {
    let wait = Duration::from_secs_f64(node.param_f64("wait_for_reader_s").max(0.0));
    if !out.wait_for_subscriber(node, wait) && node.running() {
        node.warn(&format!(
            "no reader of {} after {wait:?}: {doing} anyway",
            node.resolve(out.topic())
        ));
    }
    std::thread::sleep(Duration::from_secs_f64(
        node.param_f64("start_delay_s").max(0.0),
    ));
}

/// Give reliable readers time to take the last samples before the writer goes away.
/// After the last sample: stay 2 s (or until stopped), so that readers, reliable or not, get
/// the end of the stream before the writer goes away.
fn linger(node: &RosNode) {
    let until = Instant::now() + Duration::from_millis(2000);
    while node.running() && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn replay(node: &mut RosNode, out: &mut BaseStreamOut) -> Result<(), NodeError> {
    let path = node.param_string("bag");
    if path.is_empty() {
        return Err(NodeError(
            "mode replay needs the parameter bag (a flight log path)".into(),
        ));
    }
    // Bags are paced by their log (receive) times and their messages kept, as ros2 bag play
    // does; other logs have one clock and no messages.
    let opts = eots_io::ReadOptions {
        topic: Some(node.param_string("bag_topic")).filter(|t| !t.is_empty()),
        stamp: eots_io::StampSource::Log,
        keep_messages: true,
        ..Default::default()
    };
    let log = eots_io::read_flight_log(Path::new(&path), &opts, &mut |_, _| {})?;
    let series: &RateSeries = &log.series;
    if series.t_ns.len() < 2 {
        return Err(NodeError(format!(
            "{path}: fewer than two samples to replay"
        )));
    }
    let factor = node.param_f64("rate_factor");
    let t0 = series.t_ns[0] + (node.param_f64("start_offset_s") * 1e9) as i64;
    let first = series.t_ns.partition_point(|&t| t < t0);
    if first >= series.t_ns.len() {
        return Err(NodeError(format!(
            "{path}: start_offset_s is past the end of the log"
        )));
    }
    let frame = node.param_string("frame_id");
    let clock_pub: Option<Publisher<Clock>> = if node.param_bool("publish_clock") {
        Some(node.publisher::<Clock>(topics::CLOCK, topics::offered_qos(topics::CLOCK, true))?)
    } else {
        None
    };
    let looping = node.param_bool("loop");
    let recorded = node.param_string("stamps") == "recorded";
    wait_for_readers(node, out, "replaying");
    node.info(&format!(
        "replaying {} ({}) from {}, {} samples, x{factor}{}",
        path,
        log.source,
        (series.t_ns[first] - series.t_ns[0]) as f64 * 1e-9,
        series.t_ns.len() - first,
        if looping { ", looping" } else { "" }
    ));
    let mut published = 0u64;
    let mut lateness_ns: Vec<i64> = Vec::new();
    // Signal time replayed so far over all passes, and where a limit ends it (`duration_s`).
    let limit_ns = match node.param_f64("duration_s") {
        s if s > 0.0 => Some((s * 1e9).round() as i64),
        _ => None,
    };
    let mut pass_offset_ns = 0i64;
    let last = series.t_ns.len() - 1;
    // A looped pass lasts its span plus one interval, so the next pass does not repeat an instant.
    let pass_ns =
        series.t_ns[last] - series.t_ns[first] + (series.t_ns[last] - series.t_ns[last - 1]).max(1);
    'outer: loop {
        let start = Instant::now();
        let base = series.t_ns[first];
        for i in first..series.t_ns.len() {
            if limit_ns.is_some_and(|limit| pass_offset_ns + series.t_ns[i] - base >= limit) {
                break 'outer;
            }
            let due = Duration::from_nanos(((series.t_ns[i] - base) as f64 / factor) as u64);
            loop {
                if !node.running() {
                    break 'outer;
                }
                let now = start.elapsed();
                if now >= due {
                    lateness_ns.push((now - due).as_nanos() as i64);
                    break;
                }
                let left = due - now;
                if left > Duration::from_micros(300) {
                    std::thread::sleep(left - Duration::from_micros(200));
                } else {
                    std::hint::spin_loop();
                }
            }
            let r = &series.rate_rad_s;
            let stamp = if clock_pub.is_some() || recorded {
                series.t_ns[i]
            } else {
                wall_ns()
            };
            let msg = match log.messages.get(i) {
                Some(raw) => {
                    let mut msg: Imu = eots_msgs::decode_cdr(raw).map_err(|e| {
                        NodeError(format!("{path}: message {i} cannot be decoded: {e}"))
                    })?;
                    if !recorded {
                        msg.header = header(stamp, &frame);
                    }
                    msg
                }
                None => Imu::angular_rate_only(header(stamp, &frame), [r[0][i], r[1][i], r[2][i]]),
            };
            let _ = out.push(msg);
            if let Some(c) = &clock_pub {
                let _ = c.publish(Clock {
                    clock: eots_msgs::builtin_interfaces::Time::from_nanos(series.t_ns[i])
                        .unwrap_or_default(),
                });
            }
            published += 1;
        }
        if !looping {
            break;
        }
        pass_offset_ns += pass_ns;
    }
    lateness_ns.sort_unstable();
    let q = |p: f64| {
        lateness_ns
            .get(((lateness_ns.len() as f64 - 1.0) * p) as usize)
            .copied()
            .unwrap_or(0) as f64
            * 1e-3
    };
    node.info(&format!(
        "replayed {published} samples; timing error p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs",
        q(0.5),
        q(0.99),
        q(1.0)
    ));
    linger(node);
    Ok(())
}

/// A relayed PX4 attitude older than this is not given with the rates (orientation unknown).
const ATTITUDE_STALE: Duration = Duration::from_millis(500);

fn relay(node: &mut RosNode, out: &mut BaseStreamOut) -> Result<(), NodeError> {
    let topic = node.param_string("input_topic");
    let frame = node.param_string("frame_id");
    let px4 = node.param_string("input_type") == "px4";
    let mut waiter = Waiter::new()?;
    node.info(&format!(
        "relaying {} ({}) to {}",
        node.resolve(&topic),
        if px4 {
            "px4_msgs/msg/VehicleAngularVelocity, FRD to FLU"
        } else {
            "sensor_msgs/msg/Imu"
        },
        node.resolve(topics::BASE_IMU)
    ));
    let mut relayed = 0u64;
    let mut guard = StampGuard::new(node.param_f64("max_stamp_jump_s"));
    // `duration_s`: stop once the relayed signal spans this long (stamps from the first).
    let limit_ns = match node.param_f64("duration_s") {
        s if s > 0.0 => Some((s * 1e9).round() as i64),
        _ => None,
    };
    let mut first_stamp: Option<i64> = None;
    let mut done = false;
    // Relays one sample (with the drone's attitude where known); false once `duration_s` of
    // signal has gone out.
    let mut forward = |node: &RosNode,
                       stamp: i64,
                       xyz: [f64; 3],
                       attitude: Option<[f64; 4]>,
                       relayed: &mut u64|
     -> bool {
        if let Verdict::Refuse(_) = guard.admit(node, "input sample", stamp, &xyz) {
            return true;
        }
        let first = *first_stamp.get_or_insert(stamp);
        if limit_ns.is_some_and(|limit| stamp - first >= limit) {
            return false;
        }
        let msg = match attitude {
            Some(q) => Imu::attitude_and_rate(header(stamp, &frame), q, xyz),
            None => Imu::angular_rate_only(header(stamp, &frame), xyz),
        };
        let _ = out.push(msg);
        *relayed += 1;
        true
    };
    if px4 {
        let mut sub = node.subscription::<VehicleAngularVelocity>(
            &topic,
            VehicleAngularVelocity::TYPE_NAME,
            topics::sensor_data(),
        )?;
        waiter.watch(&mut sub)?;
        let attitude_topic = node.param_string("attitude_topic");
        let mut attitude_sub = match attitude_topic.as_str() {
            "" => None,
            t => Some(node.subscription::<VehicleAttitude>(
                t,
                VehicleAttitude::TYPE_NAME,
                topics::sensor_data(),
            )?),
        };
        if let Some(s) = attitude_sub.as_mut() {
            waiter.watch(s)?;
        }
        // The newest attitude and when it came: older than ATTITUDE_STALE, it is not given.
        let mut attitude: Option<([f64; 4], Instant)> = None;
        while node.running() && !done {
            waiter.wait(Duration::from_millis(100));
            if let Some(s) = attitude_sub.as_ref() {
                while let Ok(Some((a, _))) = s.take() {
                    // A unit quaternion (PX4 sends f32: within 1 %), or nothing.
                    let norm2: f64 = a.q.iter().map(|v| f64::from(*v).powi(2)).sum();
                    if (norm2 - 1.0).abs() < 0.01 {
                        attitude = Some((axes::px4_attitude_to_ros(a.q), Instant::now()));
                    }
                }
            }
            while let Ok(Some((m, _))) = sub.take() {
                // PX4 body frame is FRD; ROS base_link is FLU (REP 103): y and z change sign.
                let xyz = [m.xyz[0] as f64, -(m.xyz[1] as f64), -(m.xyz[2] as f64)];
                let q = attitude
                    .filter(|(_, at)| at.elapsed() < ATTITUDE_STALE)
                    .map(|(q, _)| q);
                done |= !forward(node, wall_ns(), xyz, q, &mut relayed);
            }
        }
    } else {
        let mut sub = node.subscription::<Imu>(&topic, Imu::TYPE_NAME, topics::sensor_data())?;
        waiter.watch(&mut sub)?;
        while node.running() && !done {
            waiter.wait(Duration::from_millis(100));
            while let Ok(Some((m, _))) = sub.take() {
                let w = &m.angular_velocity;
                let stamp = match m.header.stamp.to_nanos() {
                    0 => wall_ns(),
                    t => t,
                };
                // The Imu's own attitude, where it has one, goes along.
                let q = (m.orientation_covariance[0] != -1.0).then(|| {
                    let o = &m.orientation;
                    [o.x, o.y, o.z, o.w]
                });
                done |= !forward(node, stamp, [w.x, w.y, w.z], q, &mut relayed);
            }
        }
    }
    node.info(&format!(
        "relayed {relayed} samples, refused {}",
        guard.refused()
    ));
    Ok(())
}
