//! Real time: one period per wall-clock period at the loop rate, as a gimbal on hardware. The
//! newest command is applied; silence past the watchdog zeroes the torque (no command) or the
//! base rate (no disturbance), and every such outage is written down as it happens.
//!
//! Period `k` stands for the instant `t0 + k / loop_rate` on the wall clock (its outputs are
//! stamped so), and the base turns over it at the rates `disturbance/imu` stamped for it
//! ([`BaseFollower`]): the drone's motion the plant simulates is the one the source published,
//! so the controller's INS (the same stream, integrated to the gyro's stamp) agrees with the
//! base's true angle. A period that starts late is still simulated, the ones after it back to
//! back until the plant is on time again: a late period must not drop the base motion it spans.

use std::time::{Duration, Instant};

use eots_msgs::std_msgs::Float64MultiArray;
use eots_nodes::contract::axes;
use eots_nodes::contract::reports::{Overrun, PlantStats, RealtimeStats, Stream};
use eots_nodes::input_guard::{StampGuard, Verdict};
use eots_nodes::plant::{BaseFollower, CommandInbox, StreamWatch, WatchChange, quantile};
use eots_nodes::runtime::{BackgroundStats, NodeError, RosNode, write_stats};
use eots_nodes::sim_time::wall_ns;
use ros2_client::Subscription;

use crate::Plant;

/// A period the plant started late by more than this is listed.
const OVERRUN_LISTED: Duration = Duration::from_millis(5);

/// Later than this, the plant no longer catches up period by period: it resumes at the wall
/// clock and the time in between is lost (listed as an overrun).
const MAX_CATCH_UP: Duration = Duration::from_millis(100);

fn now_unix_s() -> f64 {
    wall_ns() as f64 * 1e-9
}

/// Takes every command that has arrived into `inbox`, warning of refusals (sparsely).
fn drain_commands(
    inbox: &mut CommandInbox,
    sub: &Subscription<Float64MultiArray>,
    limits: [f64; 2],
    node: &RosNode,
) {
    while let Ok(Some((cmd, _))) = sub.take() {
        if let Err(e) = inbox.arrived(&cmd, Instant::now(), limits)
            && inbox.refused.is_power_of_two()
        {
            node.warn(&format!("{e} ({} refused)", inbox.refused));
        }
    }
}

/// Checks `watch` now; logs an outage opening or closing. Returns whether the stream is silent.
fn watch(
    watch: &mut StreamWatch,
    timeout: Duration,
    stats: &mut RealtimeStats,
    node: &RosNode,
    consequence: &str,
) -> bool {
    let (silent, change) = watch.check(Instant::now(), now_unix_s(), timeout, &mut stats.outages);
    let what = watch.stream().describe();
    match change {
        Some(WatchChange::WentSilent { silent_ms }) => {
            node.warn(&format!(
                "watchdog: no {what} for {silent_ms:.1} ms, {consequence}"
            ));
        }
        Some(WatchChange::CameBack { lasted_s }) => {
            node.info(&format!("{what} back after {lasted_s:.2} s"));
        }
        None => {}
    }
    silent
}

pub(crate) fn run(p: &mut Plant) -> Result<(), NodeError> {
    let Plant {
        node,
        cfg,
        periods,
        limits,
        base_sub,
        effort_sub,
        waiter,
        out,
    } = p;
    let (periods, limits) = (*periods, *limits);
    // The transport is the delay on real time: the command read at a period's start was computed
    // from the previous period's gyro.
    let mut gimbal = crate::gimbal(cfg, [0.0; 3], Some(0))?;
    let sub = gimbal.sub_steps();
    let period = Duration::from_secs_f64(1.0 / cfg.loop_rate_hz);
    let period_ns = 1e9 / cfg.loop_rate_hz;
    let mut base = BaseFollower::default();
    let mut inbox = CommandInbox::default();
    let mut stats = RealtimeStats::default();
    let stats_writer = BackgroundStats::new(node.name())?;
    let mut commands = StreamWatch::new(Stream::EffortCommand);
    let mut disturbance = StreamWatch::new(Stream::Disturbance);
    let mut disturbance_at = None;
    let mut guard = StampGuard::new(node.param_f64("max_stamp_jump_s"));
    let mut next = Instant::now();
    // Period k's instant is t0_ns + k periods (+ the time lost to overruns past MAX_CATCH_UP).
    let mut t0_ns = wall_ns();
    out.origin_ns = t0_ns;
    let mut k = 0u64;
    // Running periods back to back after a late one, until on time again.
    let mut catching_up = false;
    let at_rest = node.param_bool("base_at_rest");
    while node.running() && (periods == 0 || k < periods) {
        base_sub.for_each(|imu| {
            if at_rest {
                return;
            }
            let v = axes::body_rates(&imu);
            let stamp = imu.header.stamp.to_nanos();
            if !matches!(
                guard.admit(node, Stream::Disturbance.describe(), stamp, &v),
                Verdict::Refuse(_)
            ) {
                base.push(stamp, v);
                disturbance_at = Some(Instant::now());
            }
        });
        drain_commands(&mut inbox, effort_sub, limits, node);
        commands.heard(inbox.last_at);
        disturbance.heard(disturbance_at);
        if !inbox.sent.is_empty() && k > 0 {
            stats.late_commands += 1;
        }
        // An answer that never came must not shift the matching of later ones.
        inbox.sent.clear();
        let watchdog = Duration::from_secs_f64(node.param_f64("watchdog_timeout_s"));
        let outages_before = (
            stats.outages.len(),
            commands.is_open(),
            disturbance.is_open(),
        );
        let silent = watch(
            &mut commands,
            watchdog,
            &mut stats,
            node,
            "torque set to zero",
        );
        let applied = if silent { [0.0; 2] } else { inbox.command };
        // A dead source must not leave the base turning at its last rate for ever (on a bench
        // there is no source to watch).
        if !at_rest
            && watch(
                &mut disturbance,
                watchdog,
                &mut stats,
                node,
                "base rate taken as zero",
            )
        {
            base.still();
        }
        // An outage is written down at once, a plant killed later must not take it along, and
        // by another thread: the loop must not wait for the disk.
        if outages_before
            != (
                stats.outages.len(),
                commands.is_open(),
                disturbance.is_open(),
            )
        {
            let path = node.param_string("stats_path");
            if !path.is_empty() {
                stats_writer.write(&path, &PlantStats::Realtime(stats.clone()));
            }
        }
        let t_ns = t0_ns + (k as f64 * period_ns).round() as i64;
        out.publish(t_ns, &gimbal.start_period(k));
        inbox.sent.push_back(Instant::now());
        let span = base.span(t_ns, period_ns / sub as f64, sub);
        gimbal.advance(applied, &span);
        k += 1;
        next += period;
        let now = Instant::now();
        if now > next + period {
            let late = now - next;
            // The plant itself ran late (not scheduled, a host hiccup): told apart from a
            // stream that stalled while the plant ran. Counted and listed once per hiccup, not
            // again for each period it catches up.
            if !catching_up {
                stats.missed_cycles += 1;
                if late > OVERRUN_LISTED {
                    stats.overruns.push(Overrun {
                        at_unix_s: now_unix_s(),
                        late_ms: late.as_secs_f64() * 1e3,
                    });
                }
                catching_up = true;
            }
            if late > MAX_CATCH_UP {
                node.warn(&format!(
                    "{:.0} ms late: resuming at the wall clock, the base motion in between is lost",
                    late.as_secs_f64() * 1e3
                ));
                t0_ns += late.as_nanos() as i64;
                out.origin_ns = t0_ns;
                next = now;
                catching_up = false;
            }
        } else {
            catching_up = false;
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
            drain_commands(&mut inbox, effort_sub, limits, node);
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
        write_stats(&path, &PlantStats::Realtime(stats))?;
    }
    Ok(())
}
