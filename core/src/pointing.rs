//! The pointing loop: an angle loop around the rate loop that holds the commanded LOS. A rate
//! loop alone holds the integral of the *measured* rate, so the gyro's angle random walk and
//! bias make the LOS wander; a stabilized gimbal closes an outer loop on an angle estimate that
//! the gyro does not enter: the joint encoders on the drone's attitude from its INS (with that
//! INS's noise and drift), optionally corrected by a video tracker's angle error (its rate,
//! latency and noise). The outer loop's output is the rate the rate loop follows.
//!
//! Per control period and axis: the caller forms the INS-based estimate of the LOS error (the
//! per-axis model: the true error plus the INS's error about the axis' base axis; in 3-D: the
//! boresight on the INS attitude); [`AxisPointing`] adds the tracker's correction and returns
//! the rate command `−2π·bandwidth · error`.

use std::collections::VecDeque;

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::simulate::standard_normal;
use crate::synth::unit_interval;

/// The config's `pointing_loop` section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointingLoopConfig {
    /// Bandwidth of the angle loop, Hz: the rate command is `2π · bandwidth_hz` per radian of
    /// error. Well below the rate loop's crossover (tens of Hz), so the two do not interact.
    pub bandwidth_hz: f64,
    pub ins: InsModel,
    /// A video tracker's angle error on the target (absent: the INS and encoders alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracker: Option<TrackerModel>,
}

/// The drone's INS attitude as the pointing loop reads it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InsModel {
    /// Output rate, Hz (the estimate is held between outputs).
    pub rate_hz: f64,
    /// White attitude noise per axis, 1σ per output, rad.
    pub attitude_noise_rad: f64,
    /// Constant drift of the attitude error per axis, rad/s (each axis' sign drawn from the
    /// seed): what an unaided INS's gyro bias does.
    pub drift_rad_s: f64,
}

/// A video tracker measuring the LOS's angle from the target in the image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerModel {
    /// Frame rate of the angle error, Hz (30-60 for video).
    pub rate_hz: f64,
    /// From exposure to the error reaching the loop, s.
    pub latency_s: f64,
    /// White noise of each measurement, 1σ, rad.
    pub noise_rad: f64,
    /// How fast the tracker's error replaces the INS estimate's, Hz: below it the tracker
    /// rules (the INS's drift is taken out), above it the INS and encoders do (the tracker's
    /// noise and latency are kept out).
    pub correction_hz: f64,
}

/// The INS's attitude error about one body axis, per control period: `drift · t` plus white
/// noise drawn at the INS's rate and held.
#[derive(Debug, Clone)]
pub struct InsError {
    rng: ChaCha8Rng,
    drift_rad_s: f64,
    noise_rad: f64,
    periods_per_output: u64,
    held_noise_rad: f64,
    loop_rate_hz: f64,
}

impl InsError {
    pub fn new(model: &InsModel, loop_rate_hz: f64, seed: u64, stream: u64) -> Self {
        let mut rng = crate::streams::rng(seed, stream);
        let sign = if unit_interval(&mut rng) < 0.5 {
            -1.0
        } else {
            1.0
        };
        InsError {
            rng,
            drift_rad_s: sign * model.drift_rad_s,
            noise_rad: model.attitude_noise_rad,
            periods_per_output: (loop_rate_hz / model.rate_hz).round().max(1.0) as u64,
            held_noise_rad: 0.0,
            loop_rate_hz,
        }
    }

    /// The error at control period `k` (call once per period, in order).
    pub fn at(&mut self, k: u64) -> f64 {
        if k.is_multiple_of(self.periods_per_output) && self.noise_rad > 0.0 {
            self.held_noise_rad = self.noise_rad * standard_normal(&mut self.rng);
        }
        self.drift_rad_s * k as f64 / self.loop_rate_hz + self.held_noise_rad
    }
}

/// One tracker frame of one axis: the LOS error it measured (with its noise) in the image
/// exposed at control period `exposure_k`, rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerFrame {
    pub exposure_k: u64,
    pub measured_rad: f64,
}

/// The video tracker of one axis, as a simulator runs it (it needs the true LOS error): a frame
/// every `1 / rate_hz`, measured with white noise, delivered `latency_s` after its exposure.
#[derive(Debug, Clone)]
pub struct TrackerCamera {
    rng: ChaCha8Rng,
    noise_rad: f64,
    periods_per_frame: u64,
    latency_periods: u64,
    /// Frames in flight: (period due, frame).
    in_flight: VecDeque<(u64, TrackerFrame)>,
}

impl TrackerCamera {
    pub fn new(model: &TrackerModel, loop_rate_hz: f64, seed: u64, stream: u64) -> Self {
        TrackerCamera {
            rng: crate::streams::rng(seed, stream),
            noise_rad: model.noise_rad,
            periods_per_frame: periods_per_frame(model, loop_rate_hz),
            latency_periods: (model.latency_s * loop_rate_hz).round() as u64,
            in_flight: VecDeque::new(),
        }
    }

    /// Period `k` (call once per period, in order), whose true LOS error is `true_error_rad`:
    /// exposes a frame when one is due, and returns the frames delivered at `k`.
    pub fn at(&mut self, k: u64, true_error_rad: f64) -> Vec<TrackerFrame> {
        if k.is_multiple_of(self.periods_per_frame) {
            let measured_rad = true_error_rad + self.noise_rad * standard_normal(&mut self.rng);
            let frame = TrackerFrame {
                exposure_k: k,
                measured_rad,
            };
            self.in_flight.push_back((k + self.latency_periods, frame));
        }
        let mut delivered = Vec::new();
        while let Some(&(due, frame)) = self.in_flight.front() {
            if due > k {
                break;
            }
            self.in_flight.pop_front();
            delivered.push(frame);
        }
        delivered
    }
}

fn periods_per_frame(model: &TrackerModel, loop_rate_hz: f64) -> u64 {
    (loop_rate_hz / model.rate_hz).round().max(1.0) as u64
}

/// How many periods of estimates the correction keeps to compare late frames with: frames
/// delivered later than this after their exposure are dropped.
const ESTIMATE_HISTORY_S: f64 = 1.0;

/// The tracker's correction of one axis' estimate: each frame's measured error is compared
/// with the estimate of its exposure period; the difference, low-passed at `correction_hz`
/// (once per frame), is added to the estimate.
#[derive(Debug, Clone)]
struct TrackerCorrection {
    /// The estimates of the last periods: (period, estimate).
    estimates: VecDeque<(u64, f64)>,
    history: usize,
    /// The frame-to-frame low-pass coefficient of the correction.
    alpha: f64,
    correction_rad: f64,
}

impl TrackerCorrection {
    fn new(model: TrackerModel, loop_rate_hz: f64) -> Self {
        let frame_s = 1.0 / model.rate_hz;
        TrackerCorrection {
            estimates: VecDeque::new(),
            history: (ESTIMATE_HISTORY_S * loop_rate_hz).ceil() as usize + 1,
            alpha: 1.0 - (-std::f64::consts::TAU * model.correction_hz * frame_s).exp(),
            correction_rad: 0.0,
        }
    }

    /// The correction at period `k`, whose estimate is `estimate_rad`, after the frames that
    /// arrived for it; frames whose exposure is no longer (or not yet) known are skipped and
    /// counted in the second value.
    fn update(&mut self, k: u64, estimate_rad: f64, frames: &[TrackerFrame]) -> (f64, usize) {
        if self.estimates.len() == self.history {
            self.estimates.pop_front();
        }
        self.estimates.push_back((k, estimate_rad));
        let mut skipped = 0;
        for f in frames {
            let first = self.estimates.front().map_or(0, |e| e.0);
            let Some(&(_, at_exposure)) = f
                .exposure_k
                .checked_sub(first)
                .and_then(|i| self.estimates.get(i as usize))
            else {
                skipped += 1;
                continue;
            };
            self.correction_rad +=
                self.alpha * ((f.measured_rad - at_exposure) - self.correction_rad);
        }
        (self.correction_rad, skipped)
    }
}

/// One axis' pointing loop.
#[derive(Debug, Clone)]
pub struct AxisPointing {
    gain_per_s: f64,
    tracker: Option<TrackerCorrection>,
    /// Tracker frames skipped for an exposure outside the estimates kept.
    pub frames_skipped: u64,
}

impl AxisPointing {
    pub fn new(config: &PointingLoopConfig, loop_rate_hz: f64) -> Self {
        AxisPointing {
            gain_per_s: std::f64::consts::TAU * config.bandwidth_hz,
            tracker: config
                .tracker
                .map(|t| TrackerCorrection::new(t, loop_rate_hz)),
            frames_skipped: 0,
        }
    }

    /// The rate command at period `k` (once per period, in order), rad/s in the axis' LOS
    /// sense, from the INS-based estimate of the LOS error, rad, and the tracker frames
    /// delivered for this period.
    pub fn rate_command(&mut self, k: u64, estimate_rad: f64, frames: &[TrackerFrame]) -> f64 {
        let corrected = match self.tracker.as_mut() {
            Some(t) => {
                let (correction, skipped) = t.update(k, estimate_rad, frames);
                self.frames_skipped += skipped as u64;
                estimate_rad + correction
            }
            None => estimate_rad,
        };
        -self.gain_per_s * corrected
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gimbal_config::GimbalConfig;
    use crate::paper::paper_profile;
    use crate::stabilization::run;

    /// paper.yaml's rate loops alone (the tests set the pointing loop they study).
    fn paper(duration_s: f64) -> GimbalConfig {
        let mut cfg =
            GimbalConfig::from_yaml(include_str!("../../launch_configs/paper.yaml")).unwrap();
        cfg.simulation.duration_s = duration_s;
        cfg.pointing_loop = None;
        cfg
    }

    fn outer(ins: InsModel, tracker: Option<TrackerModel>) -> PointingLoopConfig {
        PointingLoopConfig {
            bandwidth_hz: 5.0,
            ins,
            tracker,
        }
    }

    const IDEAL_INS: InsModel = InsModel {
        rate_hz: 200.0,
        attitude_noise_rad: 0.0,
        drift_rad_s: 0.0,
    };

    /// The paper gimbal's MEMS gyro makes the rate loop's LOS wander (30 s: 186 / 111 µrad
    /// wideband); a 5 Hz angle loop on encoders and a perfect INS takes the wander out, leaving
    /// about the jitter (15.6 / 28.2 µrad, less than the rate loop's 24.4 / 33.3 above 1 Hz: the
    /// angle loop also works on 1-5 Hz), and `los_rms_urad` is then the whole error, jitter and
    /// drift beside it.
    #[test]
    fn the_pointing_loop_takes_out_the_gyro_wander() {
        let rate_only = run(&paper(30.0), &paper_profile()).unwrap();
        let mut cfg = paper(30.0);
        cfg.pointing_loop = Some(outer(IDEAL_INS, None));
        let held = run(&cfg, &paper_profile()).unwrap();
        for (free, held) in rate_only.iter().zip(&held) {
            let (f, h) = (&free.summary, &held.summary);
            println!(
                "{:?}: rate loop only: wideband {:.1} µrad, jitter {:.1}; pointing loop: whole {:.1}, jitter {:.1}, drift {:.1}",
                free.axis,
                f.los_rms_wideband_urad,
                f.los_rms_urad,
                h.los_rms_urad,
                h.los_jitter_urad,
                h.los_drift_urad
            );
            assert!(
                f.los_rms_wideband_urad > 100.0,
                "the wander is there without"
            );
            assert!(h.los_rms_urad < 0.3 * f.los_rms_wideband_urad, "{h:?}");
            assert!(
                h.los_rms_urad < 1.5 * f.los_rms_urad,
                "about the jitter: {h:?}"
            );
            // The whole error splits into jitter and drift (the high-pass splits the power).
            let split = h.los_jitter_urad.hypot(h.los_drift_urad);
            assert!((split / h.los_rms_urad - 1.0).abs() < 0.1, "{h:?}");
            assert!(held.trace.pointing_loop);
        }
    }

    /// In 3-D, pointed 45° aside and 30° down, the loop holds the boresight on the INS attitude
    /// the same way: the wander goes, and an INS drift about the drone's axes drags the LOS.
    #[test]
    fn in_3d_the_loop_holds_the_boresight() {
        let mut cfg =
            GimbalConfig::from_yaml(include_str!("../../launch_configs/paper_pointed.yaml"))
                .unwrap();
        cfg.simulation.duration_s = 30.0;
        let rate_only = run(&cfg, &paper_profile()).unwrap();
        cfg.pointing_loop = Some(outer(IDEAL_INS, None));
        let held = run(&cfg, &paper_profile()).unwrap();
        cfg.pointing_loop = Some(outer(
            InsModel {
                drift_rad_s: 2e-5,
                ..IDEAL_INS
            },
            None,
        ));
        let dragged = run(&cfg, &paper_profile()).unwrap();
        for ((free, held), dragged) in rate_only.iter().zip(&held).zip(&dragged) {
            let (f, h, d) = (&free.summary, &held.summary, &dragged.summary);
            println!(
                "{:?} (3-D): rate loop only wideband {:.1} µrad; pointing loop whole {:.1}, jitter {:.1}; INS drifting 2e-5 rad/s: drift {:.0} µrad",
                free.axis,
                f.los_rms_wideband_urad,
                h.los_rms_urad,
                h.los_jitter_urad,
                d.los_drift_urad
            );
            assert!(h.los_rms_urad < 0.5 * f.los_rms_wideband_urad, "{h:?}");
            assert!(h.los_rms_urad < 1.5 * f.los_rms_urad, "{h:?}");
        }
        // The INS's attitude error (±2e-5 rad/s about each drone axis, signs from the seed)
        // moves the LOS by its part across the LOS: how it splits between the image axes
        // depends on the signs (here most of it lands in cross-elevation), not its presence.
        let drift = |r: &[crate::stabilization::AxisRun]| {
            r[0].summary
                .los_drift_urad
                .hypot(r[1].summary.los_drift_urad)
        };
        assert!(
            drift(&dragged) > 5.0 * drift(&held),
            "{} vs {}",
            drift(&dragged),
            drift(&held)
        );
    }

    /// The loop follows its estimate: an INS whose attitude drifts at d drags the LOS at d (the
    /// encoders add nothing), and a video tracker's correction takes that drift back out.
    #[test]
    fn the_ins_drift_drags_the_los_and_a_tracker_takes_it_out() {
        let drift = 2e-5; // rad/s: an unaided tactical INS
        let ins = InsModel {
            drift_rad_s: drift,
            ..IDEAL_INS
        };
        let mut cfg = paper(30.0);
        cfg.pointing_loop = Some(outer(ins, None));
        let dragged = run(&cfg, &paper_profile()).unwrap();
        let tracker = TrackerModel {
            rate_hz: 30.0,
            latency_s: 0.05,
            noise_rad: 20e-6,
            correction_hz: 0.5,
        };
        cfg.pointing_loop = Some(outer(ins, Some(tracker)));
        let tracked = run(&cfg, &paper_profile()).unwrap();
        for (d, t) in dragged.iter().zip(&tracked) {
            // The LOS slope over the measured window, rad/s, by least squares.
            let los = &d.trace.los_rad[5000..];
            let n = los.len() as f64;
            let (mt, mx) = ((n - 1.0) / 2.0, los.iter().sum::<f64>() / n);
            let (mut sxy, mut sxx) = (0.0, 0.0);
            for (i, x) in los.iter().enumerate() {
                sxy += (i as f64 - mt) * (x - mx);
                sxx += (i as f64 - mt).powi(2);
            }
            let slope = sxy / sxx * 1000.0;
            println!(
                "{:?}: INS drift {drift:e} rad/s → LOS slope {slope:+.3e} rad/s, drift {:.0} µrad; with the tracker drift {:.1} µrad, whole {:.1} µrad",
                d.axis, d.summary.los_drift_urad, t.summary.los_drift_urad, t.summary.los_rms_urad
            );
            assert!(
                (slope.abs() / drift - 1.0).abs() < 0.02,
                "{:?}: slope {slope}",
                d.axis
            );
            assert!(d.summary.los_drift_urad > 200.0, "{:?}", d.summary);
            assert!(
                t.summary.los_drift_urad < 0.1 * d.summary.los_drift_urad,
                "{:?}: the tracker left {:?}",
                t.axis,
                t.summary
            );
        }
    }
}
