//! Lockstep: publish the period's gyro sample, wait for the controller's command for it and the
//! disturbance samples the period spans, advance one period. Deterministic, and bit for bit
//! `eots simulate` of the same config.
//!
//! `/clock` goes out every `clock_period_s` of sim time (10 periods by default), not every
//! period: each `/clock` wakes every node on sim time, and a wake-up per period cost the loop a
//! third of its speed. What a node on sim time sees: its time stands at the last `/clock`, at most
//! `clock_period_s` behind the stamps of the messages it gets (ros2 bag play's `--clock` does
//! the same at 40 Hz); the stamps carry each period's exact time. Whoever needs the time to move
//! gets it: the plant publishes `/clock` of the current period at once when it waits for
//! disturbance samples (the synthesizing source publishes ahead of `/clock`), and repeats it
//! while it waits for a command (a restarted controller learns from it which period to answer).

use std::time::{Duration, Instant};

use eots_msgs::builtin_interfaces::Time;
use eots_msgs::rosgraph_msgs::Clock;
use eots_nodes::contract::reports::{LockstepStats, PlantStats};
use eots_nodes::contract::topics;
use eots_nodes::plant::{BaseBuffer, check_command};
use eots_nodes::runtime::{NodeError, write_stats};

use crate::Plant;

/// How often `/clock` is repeated while the plant waits for a command.
const CLOCK_REPEAT: Duration = Duration::from_millis(100);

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
    let timeout = Duration::from_secs_f64(node.param_f64("lockstep_timeout_s"));
    let clock_every = ((node.param_f64("clock_period_s") * cfg.loop_rate_hz).round() as u64).max(1);
    let sub = (cfg.plant_rate_hz / cfg.loop_rate_hz).round() as u64;
    let mut base = BaseBuffer::new(cfg.plant_rate_hz);
    let drain_base = |base: &mut BaseBuffer, node: &eots_nodes::runtime::RosNode| {
        base_sub.drain(|imu| {
            base.push(&imu).map_err(|e| {
                node.error(&e);
                NodeError(e)
            })
        })
    };
    let at_rest = node.param_bool("base_at_rest");
    // Wait for the first disturbance sample to build the axes at rest on the moving base.
    let start = Instant::now();
    while base.is_empty() && !at_rest {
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
        drain_base(&mut base, node)?;
    }
    let first = base.front().unwrap_or_default();
    let mut gimbal = crate::gimbal(cfg, first, None)?;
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
        // Whether this period's time has gone out on /clock.
        let mut clock_told = k.is_multiple_of(clock_every);
        if clock_told {
            let _ = out.clock.publish(clock);
        }
        out.publish(t_ns, &gimbal.start_period(k));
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
                clock_told = true;
                last_clock = Instant::now();
            }
            waiter.wait(Duration::from_millis(20));
        };
        last_command = command;
        let n0 = k * sub;
        let span = loop {
            if at_rest {
                break vec![[0.0; 3]; sub as usize + 1];
            }
            drain_base(&mut base, node)?;
            if let Some(span) = base.span(n0, n0 + sub) {
                break span;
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
            // The source publishes up to /clock plus its lookahead: it may be waiting for us.
            if !clock_told {
                let _ = out.clock.publish(clock);
                clock_told = true;
            }
            waiter.wait(Duration::from_millis(20));
        };
        gimbal.advance(command, &span);
        base.drop_before(n0 + sub);
        k += 1;
    }
    let wall = started.elapsed().as_secs_f64();
    let stats = LockstepStats {
        steps: k,
        wall_s: wall,
        steps_per_s: k as f64 / wall,
        realtime_factor: k as f64 / cfg.loop_rate_hz / wall,
        commands_refused: refused,
    };
    node.info(&format!(
        "lockstep done: {k} steps in {wall:.2} s = {:.0} steps/s ({:.1}x real time), {refused} commands refused",
        stats.steps_per_s, stats.realtime_factor
    ));
    let path = node.param_string("stats_path");
    if !path.is_empty() {
        write_stats(&path, &PlantStats::Lockstep(stats))?;
    }
    // Let reliable readers take the last samples before the writers go away.
    std::thread::sleep(Duration::from_millis(300));
    Ok(())
}
