//! The pan/tilt rate loops on the payload gyro (paper §2.3): each gyro sample gives one effort
//! command. Every gain and limit is a ROS 2 parameter, checked when set (field ranges of the
//! gimbal config, and the discrete loop must stay stable) with the reason returned to the caller.
//! A stale gyro stream gives zero effort and a warning.
//!
//! A controller that starts or restarts next to a running loop acts only on fresh gyro samples
//! (stamped within `max_gyro_age_s` of the wall clock, or not before the latest `/clock` on sim
//! time), never on history a publisher keeps for late joiners, and ramps its input from zero over
//! `start_ramp_s`: a gimbal that drifted while the loop was open is caught gently, not slewed.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use eots_core::gimbal_config::{GimbalAxis, GimbalConfig};
use eots_core::gimbal_controller::{BaseAttitude, Geometry, GimbalController, PeriodInput};
use eots_core::kinematics::AzEl;
use eots_core::pointing::TrackerFrame;
use eots_msgs::geometry_msgs::Vector3Stamped;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::Float64MultiArray;
use eots_nodes::base_stream::BaseStream;
use eots_nodes::config;
use eots_nodes::contract::axes;
use eots_nodes::contract::reports::{ControllerStats, WallGap};
use eots_nodes::contract::topics;
use eots_nodes::controller_inputs::{AttitudeAt, Needs, PeriodInputs};
use eots_nodes::input_guard::{StampGuard, Verdict};
use eots_nodes::params::{self};
use eots_nodes::runtime::{BackgroundStats, NodeError, RosNode, run_node, write_stats};
use eots_nodes::sim_time::{NodeClock, wall_ns};
use eots_nodes::wait::Waiter;

mod gains;
mod inputs;

use gains::{apply, apply_field, check_stable, specs};
use inputs::{Freshness, GAP_LISTED, PAUSE_LISTED, check_rate_command, start_ramp};

const NAME: &str = "stabilization_controller";

/// Gyro samples at most waiting for their period's other inputs (10 s at 1 kHz).
const MAX_WAITING: usize = 10_000;

/// Logged once, when the first effort command goes out.
const LOOP_CLOSED: &str = "first gyro sample acted on: loop closed";

fn main() {
    run_node(NAME, run)
}

/// The controller of `cfg`: per axis, or in 3-D with the config's `kinematics`.
fn gimbal_controller(cfg: &GimbalConfig) -> GimbalController {
    let loops = GimbalAxis::ALL.map(|a| cfg.axis_loop(a));
    let geometry = match &cfg.kinematics {
        None => Geometry::PerAxis {
            base_axes: [cfg.pan.base_axis, cfg.tilt.base_axis],
        },
        Some(k) => Geometry::ThreeD {
            pointing: k.joints(),
        },
    };
    GimbalController::new(
        [&loops[0], &loops[1]],
        cfg.loop_rate_hz,
        geometry,
        cfg.pointing_loop.as_ref(),
        cfg.simulation.seed,
    )
}

/// The tracker frames of one period as the pointing loop takes them: exposure in control
/// periods since the controller's first (`first_ns`), per axis. A frame exposed before it
/// started is passed with an exposure the loop does not know, and skipped there.
fn tracker_frames(
    frames: &[(i64, [f64; 2])],
    first_ns: i64,
    loop_rate_hz: f64,
) -> [Vec<TrackerFrame>; 2] {
    [0, 1].map(|i| {
        frames
            .iter()
            .map(|&(exposed_ns, angles)| TrackerFrame {
                exposure_k: if exposed_ns < first_ns {
                    u64::MAX
                } else {
                    ((exposed_ns - first_ns) as f64 * loop_rate_hz / 1e9).round() as u64
                },
                measured_rad: angles[i],
            })
            .collect()
    })
}

/// The commanded LOS of a `gimbal/los_command` message: a direction in the world frame.
fn los_of_command(c: &Vector3Stamped) -> Result<AzEl, String> {
    let v = nalgebra::Vector3::new(c.vector.x, c.vector.y, c.vector.z);
    if !v.iter().all(|x| x.is_finite()) || v.norm() < 1e-9 {
        return Err(format!(
            "{:?} is not a direction (finite, not zero)",
            [v.x, v.y, v.z]
        ));
    }
    Ok(AzEl::of(&nalgebra::Unit::new_normalize(v)))
}

fn show_los(los: AzEl) -> String {
    format!(
        "azimuth {:.6} rad, elevation {:.6} rad",
        los.azimuth_rad, los.elevation_rad
    )
}

fn run() -> Result<(), NodeError> {
    let loaded = config::load_from_args(NAME).map_err(NodeError)?;
    // The command line's gains are taken together (a new shape and its gain may only be stable
    // as a pair), then every loop they touched must be stable.
    let mut start = loaded.config.clone();
    let mut touched = Vec::new();
    for (k, v) in &config::args_parameters(NAME) {
        let (cfg, axis) = apply_field(&start, k, v).map_err(NodeError)?;
        start = cfg;
        touched.extend(axis.map(|a| (a, k.clone())));
    }
    for (axis, name) in touched {
        start = check_stable(start, axis, &name).map_err(NodeError)?;
    }
    let shared = Arc::new(Mutex::new(start.clone()));
    let for_validator = Arc::clone(&shared);
    let validator: params::Validator = Arc::new(move |name, value| {
        let cfg = for_validator
            .lock()
            .map_err(|_| "internal lock".to_string())?;
        apply(&cfg, name, value).map(|_| ())
    });
    // Each start-up value, checked again on top of all of them, passes: `start` holds them.
    let mut node = RosNode::start(NAME, &specs(&loaded.config), Arc::clone(&validator))?;
    let cfg0 = shared
        .lock()
        .map_err(|_| NodeError("internal lock".into()))?
        .clone();
    let mut controller = gimbal_controller(&cfg0);
    let three_d = cfg0.kinematics.is_some();
    let remedy_on = |on: fn(&eots_core::remedies::AxisRemedies) -> bool| {
        GimbalAxis::ALL.iter().any(|&a| on(&cfg0.axis(a).remedies))
    };
    let needs = Needs {
        joints: controller.has_pointing_loop() || remedy_on(|r| r.friction_compensation.is_some()),
        attitude: controller.has_pointing_loop()
            || remedy_on(|r| r.base_rate_feedforward.is_some()),
        tracker: cfg0
            .pointing_loop
            .and_then(|p| p.tracker)
            .map(|t| Needs::tracker_schedule(&t, cfg0.loop_rate_hz)),
    };
    let mut inputs = PeriodInputs::new(
        needs,
        cfg0.loop_rate_hz,
        cfg0.plant_rate_hz,
        three_d,
        [cfg0.pan.base_axis, cfg0.tilt.base_axis],
    );
    controller.set_commanded(AzEl {
        azimuth_rad: node.param_f64("los_azimuth_rad"),
        elevation_rad: node.param_f64("los_elevation_rad"),
    });

    let mut gyro = node.subscription::<Imu>(
        topics::GYRO,
        Imu::TYPE_NAME,
        topics::loop_stream_reader(node.use_sim_time()),
    )?;
    let mut rate_cmd = node.subscription::<Float64MultiArray>(
        topics::RATE_COMMAND,
        Float64MultiArray::TYPE_NAME,
        topics::reliable_reader(10),
    )?;
    let effort = node.publisher::<Float64MultiArray>(
        topics::EFFORT,
        topics::offered_qos(topics::EFFORT, node.use_sim_time()),
    )?;
    let stream_reader = topics::loop_stream_reader(node.use_sim_time());
    // The pointing loop's and the feedforward's inputs, read only when the config uses them.
    let mut joint_sub = if needs.joints {
        Some(node.subscription::<JointState>(
            topics::JOINT_STATES,
            JointState::TYPE_NAME,
            stream_reader.clone(),
        )?)
    } else {
        None
    };
    let mut attitude_sub = if needs.attitude {
        Some(BaseStream::subscribe(&mut node, stream_reader.clone())?)
    } else {
        None
    };
    let mut tracker_sub = if needs.tracker.is_some() {
        Some(node.subscription::<Vector3Stamped>(
            topics::TRACKER_ERROR,
            Vector3Stamped::TYPE_NAME,
            stream_reader.clone(),
        )?)
    } else {
        None
    };
    let mut los_command_sub = if controller.has_pointing_loop() {
        Some(node.subscription::<Vector3Stamped>(
            topics::LOS_COMMAND,
            Vector3Stamped::TYPE_NAME,
            topics::reliable_reader(10),
        )?)
    } else {
        None
    };
    let mut waiter = Waiter::new()?;
    let mut clock = NodeClock::new(&mut node, &mut waiter)?;
    waiter.watch(&mut gyro)?;
    waiter.watch(&mut rate_cmd)?;
    for s in joint_sub.iter_mut() {
        waiter.watch(s)?;
    }
    for s in attitude_sub.iter_mut() {
        s.watch(&mut waiter)?;
    }
    for s in tracker_sub.iter_mut() {
        waiter.watch(s)?;
    }
    for s in los_command_sub.iter_mut() {
        waiter.watch(s)?;
    }
    let period_ns = (1e9 / cfg0.loop_rate_hz).round() as i64;
    node.info(&format!(
        "{} at {} Hz on {}: pan {} kp {}, tilt {} kp {}{}{}",
        loaded.name,
        cfg0.loop_rate_hz,
        node.resolve(topics::GYRO),
        cfg0.pan.controller.shape.key(),
        cfg0.pan.controller.kp_nm_s_per_rad,
        cfg0.tilt.controller.shape.key(),
        cfg0.tilt.controller.kp_nm_s_per_rad,
        match &cfg0.pointing_loop {
            Some(p) => format!(
                "; pointing loop {} Hz{}",
                p.bandwidth_hz,
                if p.tracker.is_some() {
                    " with a tracker"
                } else {
                    ""
                }
            ),
            None => String::new(),
        },
        {
            let on = remedy_on(|r| !r.names().is_empty());
            if on { "; feedforward remedies on" } else { "" }
        }
    ));

    let mut target = [0.0f64; 2];
    // Admitted gyro samples waiting for their period's other inputs: (stamp, [pan, tilt],
    // start ramp).
    let mut waiting: VecDeque<(i64, [f64; 2], f64)> = VecDeque::new();
    let mut not_matched = 0u64;
    let mut last_gyro = Instant::now();
    let mut guard = StampGuard::new(node.param_f64("max_stamp_jump_s"));
    let mut stale = false;
    let mut commands_refused = 0u64;
    let mut updates = 0u64;
    let mut freshness = Freshness::default();
    let mut stats = ControllerStats::default();
    let stats_path = node.param_string("stats_path");
    let stats_writer = BackgroundStats::new(node.name())?;
    let stale_timeout =
        |node: &RosNode| Duration::from_secs_f64(node.param_f64("stale_timeout_s").max(1e-3));
    while node.running() {
        let slept_from = Instant::now();
        waiter.wait(Duration::from_millis(5));
        // The wait returns within 5 ms: sleeping longer is this process not running (a host
        // hiccup), told apart from a gyro stream that stalled while we ran.
        let slept = slept_from.elapsed();
        if slept > PAUSE_LISTED {
            stats.pauses.push(WallGap {
                ended_at_unix_s: wall_ns() as f64 * 1e-9,
                length_ms: slept.as_secs_f64() * 1e3,
            });
        }
        // Parameters set at run time: already validated, now applied without resetting state.
        while let Ok((name, value)) = node.parameter_changes.try_recv() {
            let mut cfg = shared
                .lock()
                .map_err(|_| NodeError("internal lock".into()))?;
            match apply(&cfg, &name, &value) {
                // The services also report the start-up values once: nothing to do for those.
                Ok(new) if new != *cfg => {
                    *cfg = new;
                    for a in GimbalAxis::ALL {
                        controller.retune(
                            a,
                            cfg.axis(a).controller,
                            cfg.axis(a).actuator.torque_limit_nm,
                        );
                    }
                    node.info(&format!("{name} set to {}", params::show(&value)));
                }
                Ok(_) if name == "los_azimuth_rad" || name == "los_elevation_rad" => {
                    let los = AzEl {
                        azimuth_rad: node.param_f64("los_azimuth_rad"),
                        elevation_rad: node.param_f64("los_elevation_rad"),
                    };
                    if los != controller.commanded() {
                        controller.set_commanded(los);
                        node.info(&format!("commanded LOS: {}", show_los(los)));
                    }
                }
                Ok(_) => {}
                Err(e) => node.warn(&format!("{name}: {e}")),
            }
        }
        // A far LOS command, or a rate command, slews no faster than this.
        controller.set_max_rate(node.param_f64("max_rate_command_rad_s"));
        if node.param_bool("follow_rate_command") {
            let max_rate = node.param_f64("max_rate_command_rad_s");
            while let Ok(Some((cmd, _))) = rate_cmd.take() {
                match check_rate_command(&cmd.data, max_rate) {
                    Ok(t) => target = t,
                    Err(e) => {
                        commands_refused += 1;
                        if commands_refused.is_power_of_two() {
                            node.warn(&format!(
                                "rate command refused: {e} ({commands_refused} so far)"
                            ));
                        }
                    }
                }
            }
        } else {
            while let Ok(Some(_)) = rate_cmd.take() {}
            target = [0.0; 2];
        }
        // On sim time nothing can be judged fresh before the first /clock: the samples wait in
        // the reader (the plant repeats /clock while it waits for a command).
        let Some(now_ns) = clock.now_ns() else {
            continue;
        };
        let max_age_ns = if clock.is_sim() {
            period_ns / 2
        } else {
            match node.param_f64("max_gyro_age_s") {
                s if s > 0.0 => (s * 1e9) as i64,
                _ => i64::MAX,
            }
        };
        for sub in joint_sub.iter() {
            while let Ok(Some((j, _))) = sub.take() {
                if let Some(angles) = axes::joint_positions(&j)
                    && angles.iter().all(|x| x.is_finite())
                {
                    inputs.joints(j.header.stamp.to_nanos(), angles);
                }
            }
        }
        for sub in attitude_sub.iter() {
            sub.for_each(|imu| {
                if axes::body_rates(&imu).iter().all(|x| x.is_finite()) {
                    inputs.imu(imu);
                }
            });
        }
        for sub in tracker_sub.iter() {
            while let Ok(Some((f, _))) = sub.take() {
                let angles = axes::tracker_angles(&f);
                if angles.iter().all(|x| x.is_finite()) {
                    inputs.frame(f.header.stamp.to_nanos(), angles);
                }
            }
        }
        for sub in los_command_sub.iter() {
            while let Ok(Some((c, _))) = sub.take() {
                match los_of_command(&c) {
                    Ok(los) => {
                        controller.set_commanded(los);
                        node.info(&format!(
                            "commanded LOS from {}: {}",
                            node.resolve(topics::LOS_COMMAND),
                            show_los(los)
                        ));
                    }
                    Err(e) => node.warn(&format!("LOS command refused: {e}")),
                }
            }
        }
        loop {
            let sample = match gyro.take() {
                Ok(Some((imu, _))) => imu,
                Ok(None) => break,
                Err(e) => {
                    node.warn(&format!("gyro: {e:?}"));
                    break;
                }
            };
            let stamp = sample.header.stamp.to_nanos();
            let measured = axes::payload_rates(&sample);
            guard.set_max_jump(node.param_f64("max_stamp_jump_s"));
            guard.set_max_abs(node.param_f64("gyro_range_rad_s"));
            // Judged against now as it was when the wait ended: a sample that arrived since is
            // younger than that, not older.
            if !freshness.admit(stamp, now_ns, max_age_ns) {
                if freshness.stale.is_power_of_two() {
                    node.warn(&format!(
                        "gyro sample {:.1} ms old not acted on (history, or a late sample); {} so far",
                        (now_ns - stamp) as f64 * 1e-6,
                        freshness.stale
                    ));
                }
                continue;
            }
            if let Verdict::Refuse(_) = guard.admit(&node, "gyro sample", stamp, &measured) {
                continue;
            }
            // Real time always joins a running loop; lockstep does when its first fresh sample
            // is not the simulation's first period.
            let joined_running =
                !clock.is_sim() || freshness.first_ns.is_some_and(|t| t > period_ns / 2);
            let ramp = if joined_running {
                start_ramp(
                    stamp,
                    freshness.first_ns.unwrap_or(stamp),
                    node.param_f64("start_ramp_s"),
                )
            } else {
                1.0
            };
            waiting.push_back((stamp, measured, ramp));
            // On sim time a sample waits for its period's other inputs; ones that never come
            // (no plant publishing joint states, say) must not pile up without end.
            if waiting.len() > MAX_WAITING {
                waiting.pop_front();
                not_matched += 1;
                if not_matched.is_power_of_two() {
                    node.warn(&format!(
                        "gyro samples waited for {MAX_WAITING} periods without their encoder reading, attitude or tracker frame: the oldest dropped ({not_matched} so far)"
                    ));
                }
            }
        }
        // Each admitted sample with its period's other inputs: on sim time it waits for them.
        while let Some(&(stamp, measured, ramp)) = waiting.front() {
            let Some(matched) = inputs.take(stamp, clock.is_sim()) else {
                if clock.is_sim() {
                    break;
                }
                // On the wall clock only before the first encoder reading: not acted on.
                waiting.pop_front();
                not_matched += 1;
                if not_matched.is_power_of_two() {
                    node.warn(&format!(
                        "gyro sample not acted on: no encoder reading on {} yet (the {} needs the joint angles); {not_matched} so far",
                        node.resolve(topics::JOINT_STATES),
                        if controller.has_pointing_loop() {
                            "pointing loop"
                        } else {
                            "friction feedforward"
                        }
                    ));
                }
                continue;
            };
            waiting.pop_front();
            let first_ns = freshness.first_ns.unwrap_or(stamp);
            let k = ((stamp - first_ns) as f64 * cfg0.loop_rate_hz / 1e9)
                .round()
                .max(0.0) as u64;
            let frames = tracker_frames(&matched.frames, first_ns, cfg0.loop_rate_hz);
            let now = Instant::now();
            if updates > 0 {
                let gap = now - last_gyro;
                stats.largest_gyro_gap_ms = stats.largest_gyro_gap_ms.max(gap.as_secs_f64() * 1e3);
                if gap > GAP_LISTED {
                    stats.gyro_gaps.push(WallGap {
                        ended_at_unix_s: wall_ns() as f64 * 1e-9,
                        length_ms: gap.as_secs_f64() * 1e3,
                    });
                    if !stats_path.is_empty() {
                        stats_writer.write(&stats_path, &stats);
                    }
                }
            }
            last_gyro = now;
            if stale {
                stale = false;
                node.info("gyro back: loop closed again");
            }
            let torque = controller.command(&PeriodInput {
                k,
                gyro_rad_s: measured,
                joints_rad: matched.joints_rad,
                attitude: match matched.attitude {
                    AttitudeAt::PerAxis(a) => BaseAttitude::PerAxis(a),
                    AttitudeAt::ThreeD(q) => BaseAttitude::ThreeD(q),
                },
                frames: [&frames[0], &frames[1]],
                drone_rate_rad_s: matched.drone_rate_rad_s,
                rate_target_rad_s: target,
                ramp,
            });
            if let Err(e) = effort.publish(Float64MultiArray::from_data(torque.to_vec())) {
                node.warn(&format!("effort publish failed: {e:?}"));
            }
            if updates == 0 {
                // The moment the loop closes, for a person reading the log (and for tests that
                // wait for it rather than for a guessed time).
                node.info(LOOP_CLOSED);
            }
            updates += 1;
        }
        // On sim time the gyro pauses whenever the simulation does: no staleness by the wall clock.
        if !stale
            && updates > 0
            && !node.use_sim_time()
            && last_gyro.elapsed() > stale_timeout(&node)
        {
            stale = true;
            node.warn(&format!(
                "no gyro for {:.0} ms: effort set to zero until it returns",
                last_gyro.elapsed().as_secs_f64() * 1e3
            ));
            let _ = effort.publish(Float64MultiArray::from_data(vec![0.0, 0.0]));
        }
    }
    node.info(&format!(
        "stopped after {updates} updates; refused {} gyro samples, {commands_refused} rate commands; {} stale samples not acted on, {not_matched} before the first encoder reading; {} tracker frames skipped; largest gyro gap {:.1} ms",
        guard.refused(),
        freshness.stale,
        controller.tracker_frames_skipped(),
        stats.largest_gyro_gap_ms
    ));
    // A gap still open at the end is a gap too (a stream that never came back).
    let open_gap = last_gyro.elapsed();
    if updates > 0 && open_gap > GAP_LISTED {
        stats.largest_gyro_gap_ms = stats.largest_gyro_gap_ms.max(open_gap.as_secs_f64() * 1e3);
        stats.gyro_gaps.push(WallGap {
            ended_at_unix_s: wall_ns() as f64 * 1e-9,
            length_ms: open_gap.as_secs_f64() * 1e3,
        });
    }
    if !stats_path.is_empty() {
        stats.updates = updates;
        stats.stale_samples = freshness.stale;
        stats.refused_samples = guard.refused();
        write_stats(&stats_path, &stats)?;
    }
    Ok(())
}
