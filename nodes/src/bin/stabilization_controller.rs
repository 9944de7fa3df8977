//! The pan/tilt rate loops on the payload gyro (paper §2.3): each gyro sample gives one effort
//! command. Every gain and limit is a ROS 2 parameter, checked when set (field ranges of the
//! gimbal config, and the discrete loop must stay stable) with the reason returned to the caller.
//! A stale gyro stream gives zero effort and a warning.
//!
//! A controller that starts or restarts next to a running loop acts only on fresh gyro samples
//! (stamped within `max_gyro_age_s` of the wall clock, or not before the latest `/clock` on sim
//! time), never on history a publisher keeps for late joiners, and ramps its input from zero over
//! `start_ramp_s`: a gimbal that drifted while the loop was open is caught gently, not slewed.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use eots_core::gimbal_config::{AxisConfig, ConfigError, GimbalAxis, GimbalConfig, shape_from_key};
use eots_core::rate_loop::DiscreteRateController;
use eots_core::simulate::loop_is_stable;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Float64MultiArray;
use eots_nodes::input_guard::{self, StampGuard, Verdict};
use eots_nodes::params::{self, ParamSpec};
use eots_nodes::runtime::{BackgroundStats, NodeError, RosNode, run_node, write_stats};
use eots_nodes::sim_time::{NodeClock, wall_ns};
use eots_nodes::wait::Waiter;
use eots_nodes::{config, topics};
use ros2_client::ParameterValue;

const NAME: &str = "stabilization_controller";

/// The numeric parameters of each axis, `<axis>.<field>`: one list for declaring them and for
/// setting them, so the two cannot drift apart. (`<axis>.shape` is the one string.)
type Get = fn(&AxisConfig) -> f64;
type Set = fn(&mut AxisConfig, f64);
/// Where each lives in the gimbal config (`<axis>.<section>.<field>`), so a config check's
/// refusal can name the parameter.
#[derive(Clone, Copy, PartialEq)]
enum Section {
    Controller,
    Actuator,
}
/// Frequencies: `[0, Nyquist]`, and > 0 where the shape uses them.
const HZ: bool = true;
const NUMERIC_GAINS: [(&str, &str, bool, Section, Get, Set); 6] = [
    (
        "kp_nm_s_per_rad",
        "proportional gain, N·m·s/rad",
        false,
        Section::Controller,
        |a| a.controller.kp_nm_s_per_rad,
        |a, x| a.controller.kp_nm_s_per_rad = x,
    ),
    (
        "integrator_hz",
        "PI corner, Hz",
        HZ,
        Section::Controller,
        |a| a.controller.integrator_hz,
        |a, x| a.controller.integrator_hz = x,
    ),
    (
        "boost_hz",
        "low-frequency boost (LPF) corner, Hz",
        HZ,
        Section::Controller,
        |a| a.controller.boost_hz,
        |a, x| a.controller.boost_hz = x,
    ),
    (
        "lead_zero_hz",
        "lead zero, Hz",
        HZ,
        Section::Controller,
        |a| a.controller.lead_zero_hz,
        |a, x| a.controller.lead_zero_hz = x,
    ),
    (
        "lead_pole_hz",
        "lead pole, Hz",
        HZ,
        Section::Controller,
        |a| a.controller.lead_pole_hz,
        |a, x| a.controller.lead_pole_hz = x,
    ),
    (
        "torque_limit_nm",
        "output saturation, N·m",
        false,
        Section::Actuator,
        |a| a.actuator.torque_limit_nm,
        |a, x| a.actuator.torque_limit_nm = x,
    ),
];

fn specs(cfg: &GimbalConfig) -> Vec<ParamSpec> {
    let mut v = vec![
        params::string(
            "config_file",
            "",
            "gimbal config YAML (\"\": the embedded paper config)",
        ),
        params::double(
            "stale_timeout_s",
            0.05,
            "gyro silence after which effort is zeroed, s",
        )
        .range(1e-3, 10.0)
        .live(),
        params::boolean(
            "follow_rate_command",
            false,
            "track gimbal/rate_command instead of zero rate",
        )
        .live(),
        params::double(
            "max_rate_command_rad_s",
            1.0,
            "refuse rate commands beyond this, rad/s (a stray publisher cannot slew the gimbal faster)",
        )
        .range(1e-3, 1e3)
        .live(),
        params::double(
            "gyro_range_rad_s",
            34.9,
            "refuse gyro samples beyond this, rad/s (the gyro's full scale: 2000 deg/s)",
        )
        .range(1e-3, 1e3)
        .live(),
        params::double(
            "max_gyro_age_s",
            0.003,
            "real time: act only on gyro samples stamped at most this long ago, s (0: any age; the gyro's clock must be this machine's)",
        )
        .range(0.0, 10.0)
        .live(),
        params::double(
            "start_ramp_s",
            0.1,
            "joining a running loop: ramp the rate error from zero over this long, s",
        )
        .range(0.0, 10.0)
        .live(),
        params::string(
            "stats_path",
            "",
            "JSON file of what the controller saw of its gyro: updates, stale and refused samples, gaps (written when one ends, and at exit)",
        ),
        // Read for every sample: a change applies at once.
        input_guard::max_jump_param().live(),
    ];
    for axis in GimbalAxis::ALL {
        let a = cfg.axis(axis);
        let p = |field: &str| format!("{}.{field}", axis.name());
        v.push(
            params::string(
                p("shape"),
                a.controller.shape.key(),
                "controller shape: p, pi, pi_lpf, pi_lead or pi_lpf_lead",
            )
            .constraints("the loop must stay stable")
            .live(),
        );
        let nyquist_hz = cfg.loop_rate_hz / 2.0;
        for (field, doc, hz, _, get, _) in NUMERIC_GAINS {
            let spec = params::double(p(field), get(a), doc).live();
            v.push(if hz {
                spec.range(0.0, nyquist_hz).constraints(
                    "> 0 where the shape uses it; lead_zero_hz < lead_pole_hz; the loop must stay stable",
                )
            } else {
                spec.constraints("> 0; the loop must stay stable")
            });
        }
    }
    v
}

/// `config` with parameter `name` set to `value`, checked as a config is, plus stability of the
/// discrete loop with delay.
fn apply(
    config: &GimbalConfig,
    name: &str,
    value: &ParameterValue,
) -> Result<GimbalConfig, String> {
    let (cfg, axis) = apply_field(config, name, value)?;
    match axis {
        Some(axis) => check_stable(cfg, axis, name),
        None => Ok(cfg),
    }
}

/// The loop of `axis` in `cfg` must be stable; `name` is the parameter that got it there.
fn check_stable(cfg: GimbalConfig, axis: GimbalAxis, name: &str) -> Result<GimbalConfig, String> {
    if !loop_is_stable(&cfg.axis_loop(axis), &cfg.timing()) {
        return Err(format!(
            "parameter '{name}': the {} loop would be unstable (its impulse response does not die out)",
            axis.name()
        ));
    }
    Ok(cfg)
}

/// `config` with one parameter set and the config's field checks passed; the axis it changed.
fn apply_field(
    config: &GimbalConfig,
    name: &str,
    value: &ParameterValue,
) -> Result<(GimbalConfig, Option<GimbalAxis>), String> {
    let mut cfg = config.clone();
    // The scalar limits are checked by their declared ranges; only the gains need the config.
    let Some((axis_name, field)) = name.split_once('.') else {
        return Ok((cfg, None));
    };
    let axis = match axis_name {
        "pan" => GimbalAxis::Pan,
        "tilt" => GimbalAxis::Tilt,
        _ => return Err(format!("unknown parameter '{name}'")),
    };
    let a = cfg.axis_mut(axis);
    if field == "shape" {
        let ParameterValue::String(key) = value else {
            return Err(format!("parameter '{name}' must be a string"));
        };
        a.controller.shape = shape_from_key(key).ok_or_else(|| {
            format!(
                "parameter '{name}': unknown shape {key:?} (p, pi, pi_lpf, pi_lead, pi_lpf_lead)"
            )
        })?;
    } else {
        let (.., set) = NUMERIC_GAINS
            .iter()
            .find(|(f, ..)| *f == field)
            .ok_or_else(|| format!("unknown parameter '{name}'"))?;
        let x = match value {
            ParameterValue::Double(x) => *x,
            // `-p pan.kp_nm_s_per_rad:=2` on the command line
            ParameterValue::Integer(i) => *i as f64,
            _ => return Err(format!("parameter '{name}' must be a double")),
        };
        set(a, x);
    }
    cfg.validate().map_err(config_error_as_parameter)?;
    Ok((cfg, Some(axis)))
}

/// A gimbal config refusal (`pan.controller.lead_pole_hz: must be ...`) in the words of the
/// parameter it concerns (`parameter 'pan.lead_pole_hz' must be ...`).
fn config_error_as_parameter(e: ConfigError) -> String {
    let ConfigError::Invalid { field, reason } = &e else {
        return e.to_string();
    };
    let parameter = field.split_once('.').and_then(|(axis, rest)| {
        NUMERIC_GAINS.iter().find_map(|(name, _, _, section, ..)| {
            let path = match section {
                Section::Controller => format!("controller.{name}"),
                Section::Actuator => format!("actuator.{name}"),
            };
            (path == rest).then(|| format!("{axis}.{name}"))
        })
    });
    match parameter {
        Some(p) => format!("parameter '{p}' {reason}"),
        None => e.to_string(),
    }
}

fn main() {
    run_node(NAME, run)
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
    let mut loops: Vec<DiscreteRateController> = GimbalAxis::ALL
        .iter()
        .map(|&a| {
            DiscreteRateController::new(
                cfg0.axis(a).controller,
                cfg0.loop_rate_hz,
                cfg0.axis(a).actuator.torque_limit_nm,
            )
        })
        .collect();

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
    let mut waiter = Waiter::new()?;
    let mut clock = NodeClock::new(&mut node, &mut waiter)?;
    waiter.watch(&mut gyro)?;
    waiter.watch(&mut rate_cmd)?;
    let period_ns = (1e9 / cfg0.loop_rate_hz).round() as i64;
    node.info(&format!(
        "{} at {} Hz on {}: pan {} kp {}, tilt {} kp {}",
        loaded.name,
        cfg0.loop_rate_hz,
        node.resolve(topics::GYRO),
        cfg0.pan.controller.shape.key(),
        cfg0.pan.controller.kp_nm_s_per_rad,
        cfg0.tilt.controller.shape.key(),
        cfg0.tilt.controller.kp_nm_s_per_rad
    ));

    let mut target = [0.0f64; 2];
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
            stats.pauses.push(GyroGap {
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
                    for (i, &a) in GimbalAxis::ALL.iter().enumerate() {
                        loops[i]
                            .retune(cfg.axis(a).controller, cfg.axis(a).actuator.torque_limit_nm);
                    }
                    node.info(&format!("{name} set to {}", params::show(&value)));
                }
                Ok(_) => {}
                Err(e) => node.warn(&format!("{name}: {e}")),
            }
        }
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
            let w = &sample.angular_velocity;
            let measured = [w.z, w.y]; // pan about z, tilt about y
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
            let now = Instant::now();
            if updates > 0 {
                let gap = now - last_gyro;
                stats.largest_gyro_gap_ms = stats.largest_gyro_gap_ms.max(gap.as_secs_f64() * 1e3);
                if gap > GAP_LISTED {
                    stats.gyro_gaps.push(GyroGap {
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
            let torque: Vec<f64> = (0..2)
                .map(|i| loops[i].update(ramp * (target[i] - measured[i])))
                .collect();
            if let Err(e) = effort.publish(Float64MultiArray::from_data(torque)) {
                node.warn(&format!("effort publish failed: {e:?}"));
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
        "stopped after {updates} updates; refused {} gyro samples, {commands_refused} rate commands; {} stale samples not acted on; largest gyro gap {:.1} ms",
        guard.refused(),
        freshness.stale,
        stats.largest_gyro_gap_ms
    ));
    // A gap still open at the end is a gap too (a stream that never came back).
    let open_gap = last_gyro.elapsed();
    if updates > 0 && open_gap > GAP_LISTED {
        stats.largest_gyro_gap_ms = stats.largest_gyro_gap_ms.max(open_gap.as_secs_f64() * 1e3);
        stats.gyro_gaps.push(GyroGap {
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

/// Gaps between acted-on gyro samples longer than this (5 periods at 1 kHz) are listed in the
/// stats.
const GAP_LISTED: Duration = Duration::from_millis(5);

/// What the controller saw of its input: the gyro stream as the loop got it.
#[derive(Debug, Default, serde::Serialize)]
struct ControllerStats {
    updates: u64,
    /// Not acted on for their age (history, or late).
    stale_samples: u64,
    /// Refused by the input guard (NaN, out of range, stamps).
    refused_samples: u64,
    /// Longest wall time between two acted-on samples, ms.
    largest_gyro_gap_ms: f64,
    /// Every gap longer than 5 ms, in order; the last one may still have been open at exit.
    gyro_gaps: Vec<GyroGap>,
    /// Every time the controller itself did not run for more than 10 ms.
    pauses: Vec<GyroGap>,
}

/// A pause of the controller's own loop longer than this is listed (its wait is 5 ms).
const PAUSE_LISTED: Duration = Duration::from_millis(10);

#[derive(Debug, Clone, serde::Serialize)]
struct GyroGap {
    /// When the next sample came, s since the Unix epoch.
    ended_at_unix_s: f64,
    length_ms: f64,
}

/// Which gyro samples are fresh enough to act on.
#[derive(Debug, Default)]
struct Freshness {
    /// Stamp of the first fresh sample: where the start ramp begins.
    first_ns: Option<i64>,
    /// Samples not acted on for their age.
    stale: u64,
}

impl Freshness {
    /// Whether a sample stamped `stamp_ns` may be acted on at `now_ns`: at most `max_age_ns`
    /// old. Samples stamped after now (another clock a little ahead) are taken.
    fn admit(&mut self, stamp_ns: i64, now_ns: i64, max_age_ns: i64) -> bool {
        if now_ns.saturating_sub(stamp_ns) > max_age_ns {
            self.stale += 1;
            return false;
        }
        self.first_ns.get_or_insert(stamp_ns);
        true
    }
}

/// The factor on the rate error `ramp_s` after joining a loop at `first_ns`: 0 → 1, linear.
fn start_ramp(stamp_ns: i64, first_ns: i64, ramp_s: f64) -> f64 {
    if ramp_s <= 0.0 {
        return 1.0;
    }
    ((stamp_ns - first_ns) as f64 * 1e-9 / ramp_s).clamp(0.0, 1.0)
}

/// A rate command `[pan, tilt]` rad/s, finite and within `max_rad_s` on each axis.
fn check_rate_command(data: &[f64], max_rad_s: f64) -> Result<[f64; 2], String> {
    let [pan, tilt] = data else {
        return Err(format!(
            "it must be [pan, tilt] rad/s, got {} values",
            data.len()
        ));
    };
    for v in [pan, tilt] {
        if !v.is_finite() || v.abs() > max_rad_s {
            return Err(format!(
                "{v} rad/s is not finite or beyond max_rate_command_rad_s = {max_rad_s}"
            ));
        }
    }
    Ok([*pan, *tilt])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_commands_beyond_the_limit_or_shape_are_refused() {
        assert_eq!(check_rate_command(&[0.5, -1.0], 1.0), Ok([0.5, -1.0]));
        assert!(
            check_rate_command(&[1.01, 0.0], 1.0)
                .unwrap_err()
                .contains("beyond")
        );
        assert!(check_rate_command(&[0.0, f64::NAN], 1.0).is_err());
        assert!(check_rate_command(&[0.0, -f64::INFINITY], 1e3).is_err());
        assert!(
            check_rate_command(&[0.1], 1.0)
                .unwrap_err()
                .contains("[pan, tilt]")
        );
        assert!(check_rate_command(&[0.1, 0.1, 0.1], 1.0).is_err());
    }

    #[test]
    fn only_fresh_samples_are_acted_on_and_the_ramp_starts_at_the_first() {
        let mut f = Freshness::default();
        let now = 10_000_000_000;
        // Seconds of history a transient-local publisher kept: none of it.
        for k in 0..1997 {
            assert!(!f.admit(now - 2_000_000_000 + k * 1_000_000, now, 3_000_000));
        }
        assert_eq!(f.stale, 1997);
        assert_eq!(f.first_ns, None);
        assert!(f.admit(now - 2_999_999, now, 3_000_000));
        assert!(
            f.admit(now + 500_000, now, 3_000_000),
            "a clock slightly ahead"
        );
        assert_eq!(f.first_ns, Some(now - 2_999_999));
        assert!(!f.admit(now - 1, now, 0), "sim time: older than /clock");
        assert_eq!(start_ramp(0, 0, 0.1), 0.0);
        assert!((start_ramp(50_000_000, 0, 0.1) - 0.5).abs() < 1e-12);
        assert_eq!(start_ramp(500_000_000, 0, 0.1), 1.0);
        assert_eq!(start_ramp(0, 0, 0.0), 1.0);
    }

    fn paper() -> GimbalConfig {
        config::load("").unwrap().config
    }

    #[test]
    fn gains_are_checked_like_the_config_and_for_stability() {
        let cfg = paper();
        let ok = apply(&cfg, "pan.kp_nm_s_per_rad", &ParameterValue::Double(0.2)).unwrap();
        assert_eq!(ok.pan.controller.kp_nm_s_per_rad, 0.2);
        assert_eq!(ok.tilt, cfg.tilt);
        let refused = |name: &str, v: ParameterValue, needle: &str| {
            let e = apply(&cfg, name, &v).unwrap_err();
            assert!(e.contains(needle), "{name}: {e}");
        };
        refused(
            "pan.kp_nm_s_per_rad",
            ParameterValue::Double(-1.0),
            "kp_nm_s_per_rad",
        );
        refused(
            "pan.kp_nm_s_per_rad",
            ParameterValue::Double(1000.0),
            "unstable",
        );
        refused(
            "tilt.shape",
            ParameterValue::String("bogus".into()),
            "unknown shape",
        );
        refused(
            "tilt.lead_pole_hz",
            ParameterValue::Double(5.0),
            "lead_pole_hz",
        );
        refused(
            "pan.kp_nm_s_per_rad",
            ParameterValue::Double(f64::NAN),
            "kp_nm_s_per_rad",
        );
        refused(
            "roll.kp_nm_s_per_rad",
            ParameterValue::Double(0.1),
            "unknown parameter",
        );
        // Refusals name the ROS parameter, not the config path.
        refused(
            "pan.kp_nm_s_per_rad",
            ParameterValue::Double(-1.0),
            "parameter 'pan.kp_nm_s_per_rad' must be a finite number > 0",
        );
        refused(
            "tilt.lead_pole_hz",
            ParameterValue::Double(5.0),
            "parameter 'tilt.lead_pole_hz' must be above",
        );
        // The scalar limits are refused by their declared range (the parameter store checks it).
        let stale = specs(&cfg)
            .into_iter()
            .find(|s| s.name == "stale_timeout_s")
            .unwrap();
        assert!(stale.live);
        assert!(
            stale
                .descriptor()
                .check_range(&ParameterValue::Double(0.0))
                .is_err()
        );
    }
}
