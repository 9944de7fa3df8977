//! The simulated gimbal's bookkeeping, without DDS: the disturbance samples on the plant grid,
//! the commands it accepts, the watchdog of its input streams and the latency of the answers.
//! `src/bin/gimbal_plant/` drives these from its subscriptions, in lockstep or in real time.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use eots_core::gimbal_config::{GimbalAxis, GimbalConfig};
use eots_core::gimbal_sim::{BaseRates, GimbalPlant, tracker_cameras};
use eots_core::isolator::Isolator;
use eots_core::pointing::TrackerCamera;
use eots_core::series::BodyAxis;
use eots_core::simulate::{AxisSim, SimError};
use eots_core::streams;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Float64MultiArray;
use nalgebra::Vector3;

use crate::contract::axes::{self, GimbalState};
use crate::contract::reports::{Outage, Stream};

/// Disturbance samples at the plant rate, by index: the drone's body rate [roll, pitch, yaw],
/// rad/s.
#[derive(Debug, Clone)]
pub struct BaseBuffer {
    /// Index of `values.front()`.
    first: u64,
    values: VecDeque<[f64; 3]>,
    rate_hz: f64,
}

impl BaseBuffer {
    /// An empty buffer of samples at `rate_hz`.
    pub fn new(rate_hz: f64) -> Self {
        BaseBuffer {
            first: 0,
            values: VecDeque::new(),
            rate_hz,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The first sample held, [roll, pitch, yaw] rad/s.
    pub fn front(&self) -> Option<[f64; 3]> {
        self.values.front().copied()
    }

    /// The sample index a stamp stands for, if it lies on the plant grid.
    fn index(&self, t_ns: i64) -> Option<u64> {
        let x = t_ns as f64 * 1e-9 * self.rate_hz;
        let n = x.round();
        ((x - n).abs() < 1e-3 && n >= 0.0).then_some(n as u64)
    }

    /// Takes the next sample; refuses NaN, a stamp off the grid, and any gap or jump.
    pub fn push(&mut self, imu: &Imu) -> Result<(), String> {
        let v = axes::body_rates(imu);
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

    /// Samples `from..=to`, if all are here.
    pub fn span(&self, from: u64, to: u64) -> Option<Vec<[f64; 3]>> {
        if from < self.first || to >= self.first + self.values.len() as u64 {
            return None;
        }
        Some(
            (from..=to)
                .map(|n| self.values[(n - self.first) as usize])
                .collect(),
        )
    }

    pub fn drop_before(&mut self, n: u64) {
        while self.first < n && !self.values.is_empty() {
            self.values.pop_front();
            self.first += 1;
        }
    }
}

/// The drone's body rate on the wall clock, as the disturbance source stamped it: a real-time
/// plant samples it where its own period falls, a little behind the newest sample, so that the
/// base it simulates turns as the source's drone did and by as much (a plant that took the
/// newest sample each period would turn its base by another angle than the INS integrates:
/// the pointing loop's estimate would then be off by the difference).
#[derive(Debug, Clone, Default)]
pub struct BaseFollower {
    /// (stamp ns, [roll, pitch, yaw] rad/s), in stamp order.
    samples: VecDeque<(i64, [f64; 3])>,
}

impl BaseFollower {
    /// A sample arrived; one not after the newest is ignored (the stamp guard has judged it).
    pub fn push(&mut self, stamp_ns: i64, rates: [f64; 3]) {
        if self.samples.back().is_none_or(|(t, _)| *t < stamp_ns) {
            self.samples.push_back((stamp_ns, rates));
        }
    }

    /// The stream went silent: the base is still from now on, until the next sample.
    pub fn still(&mut self) {
        self.samples.clear();
    }

    pub fn newest_ns(&self) -> Option<i64> {
        self.samples.back().map(|s| s.0)
    }

    /// The rate at `t_ns`: linear between the samples around it, the newest held after them,
    /// zero before the first (the drone at rest before its stream began).
    fn at(&self, t_ns: i64) -> [f64; 3] {
        let i = self.samples.partition_point(|(t, _)| *t <= t_ns);
        match (
            i.checked_sub(1).map(|j| self.samples[j]),
            self.samples.get(i),
        ) {
            (None, _) => [0.0; 3],
            (Some((_, w)), None) => w,
            (Some((t0, w0)), Some(&(t1, w1))) => {
                let f = (t_ns - t0) as f64 / (t1 - t0) as f64;
                [0, 1, 2].map(|j| w0[j] + (w1[j] - w0[j]) * f)
            }
        }
    }

    /// The rate at `from_ns + j * step_ns` for `j` in `0..=steps` (a period's span), and forgets
    /// the samples before `from_ns` but the one it starts from.
    pub fn span(&mut self, from_ns: i64, step_ns: f64, steps: usize) -> Vec<[f64; 3]> {
        let span = (0..=steps)
            .map(|j| self.at(from_ns + (j as f64 * step_ns).round() as i64))
            .collect();
        let end = from_ns + (steps as f64 * step_ns).round() as i64;
        while self.samples.len() > 1 && self.samples[1].0 <= end {
            self.samples.pop_front();
        }
        span
    }
}

/// The simulated gimbal the plant node runs: each axis on its own base axis, or both in 3-D
/// (the config's `kinematics`); with the tracker camera when the pointing loop has one.
#[derive(Debug, Clone)]
pub struct SimulatedGimbal {
    model: Model,
    cameras: Option<[TrackerCamera; 2]>,
    /// The mount between drone and base about each body axis, and the base's rate at the
    /// last sample (the first of the next period's span).
    isolators: Option<([Isolator; 3], [f64; 3])>,
}

#[derive(Debug, Clone)]
enum Model {
    PerAxis {
        axes: Box<[AxisSim; 2]>,
        drivers: [BodyAxis; 2],
    },
    ThreeD(Box<GimbalPlant>),
}

/// What the simulated gimbal gives at a period's start.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodOutputs {
    /// The payload gyro, [pan, tilt] rad/s (3-D: pan is the cross-elevation axis).
    pub gyro_rad_s: [f64; 2],
    pub state: GimbalState,
    /// Tracker frames delivered now: (exposure period, [pan, tilt] measured LOS error, rad).
    pub tracker_frames: Vec<(u64, [f64; 2])>,
}

impl SimulatedGimbal {
    /// The gimbal of `cfg` at rest on a base turning at `first_body_rad_s`; `delay_samples`
    /// overrides the config's computation delay (real time: the transport is the delay).
    pub fn new(
        cfg: &GimbalConfig,
        first_body_rad_s: [f64; 3],
        delay_samples: Option<u32>,
    ) -> Result<Self, SimError> {
        let loops = GimbalAxis::ALL.map(|a| {
            let mut l = cfg.axis_loop(a);
            if let Some(d) = delay_samples {
                l.delay_samples = d;
            }
            l
        });
        let seed = cfg.simulation.seed;
        let streams = GimbalAxis::ALL.map(streams::gyro_noise);
        let model = match &cfg.kinematics {
            None => {
                let drivers = [cfg.pan.base_axis, cfg.tilt.base_axis];
                let [pan, tilt] = [0, 1].map(|i| {
                    AxisSim::new(
                        &loops[i],
                        &cfg.timing(),
                        first_body_rad_s[drivers[i].index()],
                        seed,
                        streams[i],
                    )
                });
                Model::PerAxis {
                    axes: Box::new([pan?, tilt?]),
                    drivers,
                }
            }
            Some(k) => Model::ThreeD(Box::new(GimbalPlant::new(
                [&loops[0], &loops[1]],
                k.joints(),
                &cfg.timing(),
                Vector3::from(first_body_rad_s),
                seed,
                streams,
            )?)),
        };
        Ok(SimulatedGimbal {
            model,
            cameras: tracker_cameras(cfg.pointing_loop.as_ref(), cfg.loop_rate_hz, seed),
            isolators: cfg.isolator.map(|i| {
                (
                    first_body_rad_s.map(|w| Isolator::new(&i, cfg.plant_rate_hz, w)),
                    first_body_rad_s,
                )
            }),
        })
    }

    /// Plant steps per control period.
    pub fn sub_steps(&self) -> usize {
        match &self.model {
            Model::PerAxis { axes, .. } => axes[0].sub_steps(),
            Model::ThreeD(p) => p.sub_steps(),
        }
    }

    /// Period `k`'s start (once per period, in order): samples the gyro, reads the state, and
    /// delivers the tracker frames due.
    pub fn start_period(&mut self, k: u64) -> PeriodOutputs {
        let (gyro_rad_s, state) = match &mut self.model {
            Model::PerAxis { axes, .. } => {
                let gyro = [axes[0].sample_gyro(), axes[1].sample_gyro()];
                (gyro, GimbalState::of_sims(axes))
            }
            Model::ThreeD(p) => {
                let s = p.sample();
                (s.gyro_rad_s, GimbalState::of_plant(p, &s))
            }
        };
        let tracker_frames = match self.cameras.as_mut() {
            None => Vec::new(),
            Some([pan, tilt]) => {
                let p = pan.at(k, state.los_rad[0]);
                let t = tilt.at(k, state.los_rad[1]);
                p.iter()
                    .zip(&t)
                    .map(|(p, t)| (p.exposure_k, [p.measured_rad, t.measured_rad]))
                    .collect()
            }
        };
        PeriodOutputs {
            gyro_rad_s,
            state,
            tracker_frames,
        }
    }

    /// Applies `command_nm` ([pan, tilt]) over the period whose drone body rates are `drone`
    /// (`sub_steps() + 1` samples from its start, [roll, pitch, yaw] rad/s).
    pub fn advance(&mut self, command_nm: [f64; 2], drone: &[[f64; 3]]) {
        // The base's rate through the isolator, sample by sample as `eots simulate` filters
        // the whole series.
        let isolated: Vec<[f64; 3]>;
        let body = match self.isolators.as_mut() {
            None => drone,
            Some((isolators, last)) => {
                isolated = std::iter::once(*last)
                    .chain(
                        drone[1..]
                            .iter()
                            .map(|w| [0, 1, 2].map(|j| isolators[j].step(w[j]))),
                    )
                    .collect();
                *last = isolated[isolated.len() - 1];
                &isolated
            }
        };
        match &mut self.model {
            Model::PerAxis { axes, drivers } => {
                for (i, sim) in axes.iter_mut().enumerate() {
                    let span: Vec<f64> = body.iter().map(|b| b[drivers[i].index()]).collect();
                    sim.advance(command_nm[i], &span);
                }
            }
            Model::ThreeD(p) => {
                let [roll, pitch, yaw] =
                    [0, 1, 2].map(|j| body.iter().map(|b| b[j]).collect::<Vec<_>>());
                p.advance(
                    command_nm,
                    BaseRates {
                        roll: &roll,
                        pitch: &pitch,
                        yaw: &yaw,
                    },
                    None,
                );
            }
        }
    }
}

/// A command we accept: [pan, tilt], finite, within the configured torque limits. Anything
/// else is refused so a stray publisher cannot drive the gimbal past its limits.
pub fn check_command(cmd: &Float64MultiArray, limits: [f64; 2]) -> Result<[f64; 2], String> {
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

/// What a [`StreamWatch`] saw change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WatchChange {
    /// The stream has been silent past the watchdog for `silent_ms`: an outage opens.
    WentSilent { silent_ms: f64 },
    /// The stream came back after `lasted_s`: the outage closes.
    CameBack { lasted_s: f64 },
}

/// Watches one input stream for silence longer than the watchdog, and books its outages.
#[derive(Debug, Clone)]
pub struct StreamWatch {
    stream: Stream,
    last_at: Option<Instant>,
    /// Index of the open outage in the list, while silent.
    open: Option<usize>,
}

impl StreamWatch {
    pub fn new(stream: Stream) -> Self {
        StreamWatch {
            stream,
            last_at: None,
            open: None,
        }
    }

    pub fn stream(&self) -> Stream {
        self.stream
    }

    /// The stream's last sample arrived at `at` (`None`: never).
    pub fn heard(&mut self, at: Option<Instant>) {
        self.last_at = at;
    }

    /// Whether an outage is open.
    pub fn is_open(&self) -> bool {
        self.open.is_some()
    }

    /// Whether the stream is silent at `now` (never heard counts as silent, without an
    /// outage); an outage that opens or closes is booked in `outages`, stamped `now_unix_s`.
    pub fn check(
        &mut self,
        now: Instant,
        now_unix_s: f64,
        timeout: Duration,
        outages: &mut Vec<Outage>,
    ) -> (bool, Option<WatchChange>) {
        let Some(last) = self.last_at else {
            return (true, None);
        };
        let silent_for = now.saturating_duration_since(last);
        let silent = silent_for > timeout;
        let change = match (silent, self.open) {
            (true, None) => {
                self.open = Some(outages.len());
                let silent_ms = silent_for.as_secs_f64() * 1e3;
                outages.push(Outage {
                    stream: self.stream,
                    at_unix_s: now_unix_s,
                    silent_ms,
                    lasted_s: None,
                });
                Some(WatchChange::WentSilent { silent_ms })
            }
            (false, Some(i)) => {
                self.open = None;
                let lasted_s = now_unix_s - outages[i].at_unix_s;
                outages[i].lasted_s = Some(lasted_s);
                Some(WatchChange::CameBack { lasted_s })
            }
            _ => None,
        };
        (silent, change)
    }
}

/// The effort commands that arrived: the newest valid one is the command, and each arrival is
/// matched in order with the gyro sample it answers, for the latency figures.
#[derive(Debug, Clone, Default)]
pub struct CommandInbox {
    pub command: [f64; 2],
    /// When the last valid command arrived.
    pub last_at: Option<Instant>,
    pub refused: u64,
    /// When each gyro sample not yet answered was published.
    pub sent: VecDeque<Instant>,
    pub latencies_us: Vec<f64>,
}

impl CommandInbox {
    /// Command `cmd` arrived at `now`; `Err` with the reason if it was refused.
    pub fn arrived(
        &mut self,
        cmd: &Float64MultiArray,
        now: Instant,
        limits: [f64; 2],
    ) -> Result<(), String> {
        if let Some(sent) = self.sent.pop_front() {
            self.latencies_us.push((now - sent).as_secs_f64() * 1e6);
        }
        match check_command(cmd, limits) {
            Ok(c) => {
                self.command = c;
                self.last_at = Some(now);
                Ok(())
            }
            Err(e) => {
                self.refused += 1;
                Err(e)
            }
        }
    }
}

/// The `p` quantile (0..=1) of `sorted`, nearest rank; NaN when empty.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim_time::header;
    use eots_msgs::builtin_interfaces::Time;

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
        let mut b = BaseBuffer::new(10_000.0);
        let imu =
            |n: i64, z: f64| Imu::angular_rate_only(header(n * 100_000, "base_link"), [0.5, -z, z]);
        for n in 0..4 {
            b.push(&imu(n, n as f64)).unwrap();
        }
        assert_eq!(
            b.span(1, 3),
            Some(vec![[0.5, -1.0, 1.0], [0.5, -2.0, 2.0], [0.5, -3.0, 3.0]])
        );
        assert_eq!(b.span(2, 4), None);
        assert!(b.push(&imu(5, 0.0)).unwrap_err().contains("gap"));
        let mut off_grid = imu(4, 0.0);
        off_grid.header.stamp = Time::from_nanos(450_000).unwrap();
        assert!(b.push(&off_grid).unwrap_err().contains("grid"));
        assert!(b.push(&imu(4, f64::NAN)).unwrap_err().contains("NaN"));
        b.drop_before(2);
        assert_eq!(b.first, 2);
        assert_eq!(b.span(2, 3).map(|v| v.len()), Some(2));
    }

    #[test]
    fn the_base_follower_turns_the_base_as_the_stamps_say_whatever_the_period_grid() {
        // The source's 10 kHz samples of a ramp, and a plant grid 37 µs off theirs.
        let mut f = BaseFollower::default();
        assert_eq!(f.span(0, 100_000.0, 2), vec![[0.0; 3]; 3], "at rest before");
        for n in 0..=30 {
            f.push(n * 100_000, [0.0, 0.0, n as f64]);
        }
        f.push(2_000_000, [9.0; 3]); // already had: ignored
        let span = f.span(1_037_000, 100_000.0, 10);
        for (j, w) in span.iter().enumerate() {
            let expected = 10.37 + j as f64;
            assert!((w[2] - expected).abs() < 1e-12, "{j}: {w:?}");
        }
        // Past the newest sample it is held; after an outage the base is still.
        assert_eq!(f.span(3_500_000, 100_000.0, 1)[1][2], 30.0);
        f.still();
        assert_eq!(f.newest_ns(), None);
        assert_eq!(f.span(4_000_000, 100_000.0, 1), vec![[0.0; 3]; 2]);
    }

    #[test]
    fn an_outage_opens_past_the_watchdog_and_closes_when_the_stream_is_back() {
        let t0 = Instant::now();
        let ms = |n: u64| t0 + Duration::from_millis(n);
        let timeout = Duration::from_millis(50);
        let mut w = StreamWatch::new(Stream::EffortCommand);
        let mut outages = Vec::new();
        // Never heard: silent, but no outage (nothing was lost yet).
        assert_eq!(w.check(ms(0), 100.0, timeout, &mut outages), (true, None));
        w.heard(Some(ms(0)));
        assert_eq!(
            w.check(ms(40), 100.04, timeout, &mut outages),
            (false, None)
        );
        let (silent, change) = w.check(ms(60), 100.06, timeout, &mut outages);
        assert!(
            silent
                && matches!(change, Some(WatchChange::WentSilent { silent_ms }) if (silent_ms - 60.0).abs() < 1e-9)
        );
        assert_eq!(w.check(ms(70), 100.07, timeout, &mut outages).1, None);
        w.heard(Some(ms(1000)));
        let (silent, change) = w.check(ms(1001), 101.06, timeout, &mut outages);
        assert!(
            !silent
                && matches!(change, Some(WatchChange::CameBack { lasted_s }) if (lasted_s - 1.0).abs() < 1e-9)
        );
        assert_eq!(outages.len(), 1);
        assert_eq!(outages[0].stream, Stream::EffortCommand);
        assert!(outages[0].lasted_s.is_some());
    }

    #[test]
    fn answers_are_matched_in_order_and_refusals_counted() {
        let t0 = Instant::now();
        let mut inbox = CommandInbox::default();
        inbox.sent.push_back(t0);
        let ok = Float64MultiArray::from_data(vec![0.1, 0.2]);
        inbox
            .arrived(&ok, t0 + Duration::from_micros(300), [0.5; 2])
            .unwrap();
        assert_eq!(inbox.command, [0.1, 0.2]);
        assert!((inbox.latencies_us[0] - 300.0).abs() < 1e-6);
        let bad = Float64MultiArray::from_data(vec![9.0, 0.0]);
        assert!(inbox.arrived(&bad, t0, [0.5; 2]).is_err());
        assert_eq!((inbox.refused, inbox.command), (1, [0.1, 0.2]));
        assert_eq!(quantile(&[1.0, 2.0, 3.0], 0.5), 2.0);
        assert!(quantile(&[], 0.5).is_nan());
    }
}
