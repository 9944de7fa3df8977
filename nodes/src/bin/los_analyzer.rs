//! Running LOS figures per axis: RMS, peak and mean over a sliding window and a sliding Welch
//! PSD, published at a configurable rate of the data's own time (so a lockstep run publishes
//! the same frames every time), from the simulator's true LOS error or, for a real gimbal, from
//! the payload gyro integrated through a high-pass. At shutdown (or once `duration_s` of data
//! has arrived) it prints the run's LOS summary, computed by the same function as
//! `eots simulate`, and can write it as JSON.

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::{Duration, Instant};

use eots_core::los_statistics::LosStatistics as RunStatistics;
use eots_core::psd::{Detrend, Welch, WelchConfig, Window};
use eots_msgs::eots_msgs::{LosError, LosStatistics, PsdFrame};
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Float64MultiArray;
use eots_nodes::config;
use eots_nodes::contract::axes;
use eots_nodes::contract::reports::{
    AnalyzerSummary, AxisLosSummary, MAX_LISTED_GAPS, Stream, StreamGap,
};
use eots_nodes::contract::topics;
use eots_nodes::input_guard::{self, StampGuard, Verdict};
use eots_nodes::params::{self, ParamSpec};
use eots_nodes::runtime::{NodeError, RosNode, run_node};
use eots_nodes::sim_time::header;
use eots_nodes::wait::Waiter;
use ros2_client::{ParameterValue, Publisher};

const NAME: &str = "los_analyzer";
const AXES: [&str; 2] = ["pan", "tilt"];

fn specs(cfg: &eots_core::gimbal_config::GimbalConfig) -> Vec<ParamSpec> {
    vec![
        params::string(
            "config_file",
            "",
            "gimbal config YAML for the loop rate and the measurement settings",
        ),
        params::string(
            "source",
            "truth",
            "truth (gimbal/los_error) or gyro (integrate gimbal/gyro, high-passed)",
        ),
        params::double(
            "settle_s",
            cfg.simulation.settle_s,
            "left out of the run summary, s",
        )
        .range(0.0, 1e9),
        params::double(
            "jitter_highpass_hz",
            cfg.simulation.jitter_highpass_hz,
            "jitter measured above this, Hz (0: about the mean)",
        )
        .range(0.0, 1e4),
        params::double("window_s", 1.0, "sliding window of the running figures, s")
            .range(0.01, 3600.0)
            .live(),
        params::double(
            "publish_rate_hz",
            2.0,
            "running figures per second of data time",
        )
        .range(0.01, 1000.0)
        .live(),
        params::integer(
            "psd_segment_length",
            512,
            "Welch segment length of the running PSD, samples",
        )
        .int_range(8, 1 << 20)
        .live(),
        params::double(
            "duration_s",
            0.0,
            "stop once this much data time has arrived, s (0: at shutdown)",
        )
        .range(0.0, 1e9),
        params::string("summary_path", "", "write the run summary as JSON here"),
        params::double(
            "gap_periods",
            5.0,
            "a silence longer than this many loop periods is a gap",
        )
        .range(1.01, 1e6)
        .live(),
        input_guard::max_jump_param(),
        params::double(
            "command_gap_s",
            0.05,
            "real time: effort commands further apart than this (by their send times) are a gap, s",
        )
        .range(1e-4, 3600.0)
        .live(),
    ]
}

fn validate(name: &str, value: &ParameterValue) -> Result<(), String> {
    match (name, value) {
        ("source", ParameterValue::String(s)) if s != "truth" && s != "gyro" => Err(format!(
            "parameter 'source' must be truth or gyro, got {s:?}"
        )),
        _ => Ok(()),
    }
}

fn note_gap(list: &mut Vec<StreamGap>, stream: Stream, resumed_ns: i64, length_s: f64) {
    if list.len() < MAX_LISTED_GAPS {
        list.push(StreamGap {
            stream,
            resumed_at_s: resumed_ns as f64 * 1e-9,
            length_ms: length_s * 1e3,
        });
    }
}

/// Gyro rate → LOS angle for a real gimbal: integrate, with a first-order high-pass to keep the
/// gyro bias from drifting it away.
struct GyroIntegrator {
    angle: [f64; 2],
    corner_hz: f64,
}

impl GyroIntegrator {
    fn step(&mut self, rate: [f64; 2], dt: f64) -> [f64; 2] {
        let leak = (-std::f64::consts::TAU * self.corner_hz * dt).exp();
        for (angle, r) in self.angle.iter_mut().zip(rate) {
            *angle = leak * *angle + r * dt;
        }
        self.angle
    }
}

fn main() {
    run_node(NAME, run)
}

fn run() -> Result<(), NodeError> {
    let loaded = config::load_from_args(NAME).map_err(NodeError)?;
    let cfg = &loaded.config;
    let mut node = RosNode::start(NAME, &specs(cfg), Arc::new(validate))?;
    let rate_hz = cfg.loop_rate_hz;
    let from_gyro = node.param_string("source") == "gyro";
    let stats_pub = node.publisher::<LosStatistics>(
        topics::LOS_STATISTICS,
        topics::offered_qos(topics::LOS_STATISTICS, node.use_sim_time()),
    )?;
    let psd_pub = node.publisher::<PsdFrame>(
        topics::LOS_PSD,
        topics::offered_qos(topics::LOS_PSD, node.use_sim_time()),
    )?;
    let mut waiter = Waiter::new()?;
    let mut truth_sub = None;
    let mut gyro_sub = None;
    if from_gyro {
        let mut s = node.subscription::<Imu>(
            topics::GYRO,
            Imu::TYPE_NAME,
            topics::loop_stream_reader(node.use_sim_time()),
        )?;
        waiter.watch(&mut s)?;
        gyro_sub = Some(s);
    } else {
        let mut s = node.subscription::<LosError>(
            topics::LOS_ERROR,
            LosError::TYPE_NAME,
            topics::loop_stream_reader(node.use_sim_time()),
        )?;
        waiter.watch(&mut s)?;
        truth_sub = Some(s);
    }
    // The effort stream shows the loop itself: silent means the controller is gone. On sim
    // time the whole simulation pauses with it, so only real time is watched.
    let effort_sub = if node.use_sim_time() {
        None
    } else {
        // As deep as the writer's history: an analyzer that falls a second behind (a busy host,
        // the loop under SCHED_FIFO beside it) must find every command's send time when it
        // catches up, not a gap its own queue made (1000 deep here read as "the loop was open").
        Some(node.subscription::<Float64MultiArray>(
            topics::EFFORT,
            Float64MultiArray::TYPE_NAME,
            topics::reliable_reader(topics::HISTORY_DEPTH),
        )?)
    };
    let mut last_command_ns: Option<i64> = None;
    let mut command_gaps = 0u64;
    let mut gap_list: Vec<StreamGap> = Vec::new();
    node.info(&format!(
        "analyzing {} at {rate_hz} Hz",
        node.resolve(if from_gyro {
            topics::GYRO
        } else {
            topics::LOS_ERROR
        })
    ));
    let mut series: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let mut window: [VecDeque<f64>; 2] = [VecDeque::new(), VecDeque::new()];
    let mut since_start = [(0u64, 0.0f64, 0.0f64); 2]; // Welford: n, mean, M2
    let mut integrator = GyroIntegrator {
        angle: [0.0; 2],
        // A decade below the jitter corner: it only has to hold the gyro bias, and
        // the jitter measurement's own high-pass then removes the slow rest.
        corner_hz: (0.1 * node.param_f64("jitter_highpass_hz")).max(0.01),
    };
    let mut last_stamp: Option<i64> = None;
    let mut first_stamp: Option<i64> = None;
    let mut gaps = 0u64;
    let mut guard = StampGuard::new(node.param_f64("max_stamp_jump_s"));
    let mut next_publish_ns: Option<i64> = None;
    let duration_s = node.param_f64("duration_s");
    let expected = (duration_s * rate_hz).round() as usize;
    let mut last_data = Instant::now();
    'run: while node.running() {
        waiter.wait(Duration::from_millis(50));
        let mut samples: Vec<(i64, [f64; 2])> = Vec::new();
        if let Some(s) = &truth_sub {
            while let Ok(Some((m, _))) = s.take() {
                samples.push((m.header.stamp.to_nanos(), [m.pan_rad, m.tilt_rad]));
            }
        }
        if let Some(s) = &gyro_sub {
            while let Ok(Some((m, _))) = s.take() {
                samples.push((m.header.stamp.to_nanos(), axes::payload_rates(&m)));
            }
        }
        if !samples.is_empty() {
            last_data = Instant::now();
        }
        if let Some(s) = &effort_sub {
            let limit_s = node.param_f64("command_gap_s");
            while let Ok(Some((_, info))) = s.take() {
                let Some(sent_ns) = info.source_timestamp().map(|t| t.to_nanos()) else {
                    continue;
                };
                if let Some(last) = last_command_ns.filter(|&l| sent_ns > l) {
                    let dt_s = (sent_ns - last) as f64 * 1e-9;
                    if dt_s > limit_s {
                        command_gaps += 1;
                        note_gap(&mut gap_list, Stream::EffortCommand, sent_ns, dt_s);
                        node.warn(&format!(
                            "no effort command for {:.1} ms: the loop was open ({command_gaps} such gaps)",
                            dt_s * 1e3
                        ));
                    }
                }
                last_command_ns = Some(last_command_ns.map_or(sent_ns, |l| l.max(sent_ns)));
            }
        }
        for (t, mut v) in samples {
            match guard.admit(&node, "LOS sample", t, &v) {
                Verdict::Accept => {}
                Verdict::Resynced => last_stamp = None, // no gap across timelines
                Verdict::Refuse(_) => continue,
            }
            if let Some(l) = last_stamp {
                let dt_s = (t - l) as f64 * 1e-9;
                // Real-time stamps jitter by a period or two; a gap is a stream that stopped.
                if dt_s > node.param_f64("gap_periods") / rate_hz {
                    gaps += 1;
                    note_gap(&mut gap_list, Stream::Los, t, dt_s);
                    if gaps.is_power_of_two() {
                        node.warn(&format!(
                            "gap of {:.1} ms in the LOS stream before t = {:.3} s ({gaps} gaps so far)",
                            dt_s * 1e3,
                            t as f64 * 1e-9
                        ));
                    }
                }
                if from_gyro {
                    v = integrator.step(v, dt_s.min(10.0 / rate_hz));
                }
            } else if from_gyro {
                v = [0.0; 2];
            }
            last_stamp = Some(t);
            first_stamp.get_or_insert(t);
            let window_len = (node.param_f64("window_s") * rate_hz).round().max(2.0) as usize;
            for i in 0..2 {
                series[i].push(v[i]);
                window[i].push_back(v[i]);
                while window[i].len() > window_len {
                    window[i].pop_front();
                }
                let (n, mean, m2) = &mut since_start[i];
                *n += 1;
                let d = v[i] - *mean;
                *mean += d / *n as f64;
                *m2 += d * (v[i] - *mean);
            }
            let due = next_publish_ns.get_or_insert(t);
            if t >= *due {
                *due = t + (1e9 / node.param_f64("publish_rate_hz")) as i64;
                publish_running(
                    &node,
                    t,
                    &window,
                    &since_start,
                    gaps,
                    guard.refused(),
                    rate_hz,
                    &stats_pub,
                    &psd_pub,
                );
            }
            if expected > 0 && series[0].len() >= expected {
                break 'run;
            }
        }
        if expected > 0 && !series[0].is_empty() && last_data.elapsed() > Duration::from_secs(30) {
            node.warn("no LOS data for 30 s: stopping before duration_s was reached");
            break;
        }
    }
    let pointing_loop = cfg.pointing_loop.is_some();
    let summary = AnalyzerSummary {
        source: if from_gyro {
            "gyro".into()
        } else {
            "truth".into()
        },
        loop_rate_hz: rate_hz,
        settle_s: node.param_f64("settle_s"),
        jitter_highpass_hz: node.param_f64("jitter_highpass_hz"),
        pointing_loop,
        duration_s: series[0].len() as f64 / rate_hz,
        gaps,
        command_gaps,
        rejected: guard.refused(),
        gap_list,
        axes: AXES
            .iter()
            .zip(&series)
            .filter_map(|(name, s)| {
                let st = RunStatistics::of(
                    s,
                    rate_hz,
                    node.param_f64("settle_s"),
                    node.param_f64("jitter_highpass_hz"),
                )
                .ok()?;
                Some((
                    name.to_string(),
                    AxisLosSummary {
                        samples: s.len(),
                        los_rms_urad: st.reported_rms_rad(pointing_loop) * 1e6,
                        los_jitter_urad: st.rms_rad * 1e6,
                        los_drift_urad: st.drift_rad * 1e6,
                        los_peak_urad: st.peak_rad * 1e6,
                        los_rms_wideband_urad: st.rms_wideband_rad * 1e6,
                        los_mean_urad: st.mean_rad * 1e6,
                    },
                ))
            })
            .collect(),
    };
    print_table(&summary);
    let path = node.param_string("summary_path");
    if !path.is_empty() {
        let text = serde_json::to_string_pretty(&summary).map_err(|e| NodeError(e.to_string()))?;
        let partial = format!("{path}.partial");
        std::fs::write(&partial, text + "\n")
            .and_then(|()| std::fs::rename(&partial, &path))
            .map_err(|e| NodeError(format!("{path}: {e}")))?;
    }
    if summary.axes.is_empty() {
        node.warn("no LOS data long enough for a summary (shorter than settle_s)");
    }
    Ok(())
}

/// The summary table on stdout. Written, not `println!`ed: a launcher that died with our pipe
/// must not make the analyzer panic before its summary file is safe.
fn print_table(s: &AnalyzerSummary) {
    use std::io::Write;
    let mut text = format!(
        "LOS summary ({}, {:.1} s of data, settle {} s, jitter above {} Hz, {} gaps, {} refused)\n",
        s.source, s.duration_s, s.settle_s, s.jitter_highpass_hz, s.gaps, s.rejected
    );
    text += &format!(
        "  {:<5} {:>8} {:>14} {:>14} {:>20} {:>14}\n",
        "axis",
        "samples",
        "los_rms_urad",
        "los_peak_urad",
        "los_rms_wideband_urad",
        "los_mean_urad"
    );
    for (name, a) in &s.axes {
        text += &format!(
            "  {:<5} {:>8} {:>14.3} {:>14.3} {:>20.3} {:>14.3}\n",
            name,
            a.samples,
            a.los_rms_urad,
            a.los_peak_urad,
            a.los_rms_wideband_urad,
            a.los_mean_urad
        );
    }
    let _ = std::io::stdout().write_all(text.as_bytes());
}

#[allow(clippy::too_many_arguments)]
fn publish_running(
    node: &RosNode,
    t_ns: i64,
    window: &[VecDeque<f64>; 2],
    since_start: &[(u64, f64, f64); 2],
    gaps: u64,
    rejected: u64,
    rate_hz: f64,
    stats_pub: &Publisher<LosStatistics>,
    psd_pub: &Publisher<PsdFrame>,
) {
    for (i, axis) in AXES.iter().enumerate() {
        let w: Vec<f64> = window[i].iter().copied().collect();
        let n = w.len().max(1) as f64;
        let mean = w.iter().sum::<f64>() / n;
        let rms = (w.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
        let peak = w.iter().fold(0.0f64, |a, x| a.max((x - mean).abs()));
        let (count, _, m2) = since_start[i];
        let _ = stats_pub.publish(LosStatistics {
            header: header(t_ns, ""),
            axis: axis.to_string(),
            window_s: w.len() as f64 / rate_hz,
            sample_count: w.len() as u64,
            los_rms_rad: rms,
            los_peak_rad: peak,
            los_mean_rad: mean,
            los_rms_since_start_rad: if count > 0 {
                (m2 / count as f64).sqrt()
            } else {
                0.0
            },
            gap_count: gaps,
            rejected_count: rejected,
        });
        let seg = (node.param_i64("psd_segment_length").max(8) as usize).min(w.len());
        if seg < 8 {
            continue;
        }
        let welch = Welch::new(WelchConfig {
            segment_len: seg,
            overlap_len: seg / 2,
            window: Window::Hann,
            detrend: Detrend::Constant,
        });
        if let Ok(psd) = welch.and_then(|wl| wl.psd(&w, rate_hz)) {
            let _ = psd_pub.publish(PsdFrame {
                header: header(t_ns, ""),
                axis: axis.to_string(),
                sample_rate_hz: rate_hz,
                frequency_resolution_hz: psd.df_hz,
                segment_length: seg as u32,
                segments_averaged: psd.segments as u32,
                frequency_hz: psd.frequencies_hz(),
                psd_rad2_per_hz: psd.density,
            });
        }
    }
}
