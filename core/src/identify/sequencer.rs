//! The identification experiments as a gimbal on a bench runs them, one control period at a
//! time: the sequencer takes the gyro rate and the joint angle of the period and says what
//! torque to command. It knows nothing of DDS; the `identifier` node drives it from the suite's
//! topics, and the tests here drive it from [`crate::simulate::AxisSim`], the very period the
//! `gimbal_plant` node steps.
//!
//! Per axis, in order:
//! 1. **rest**: no torque; the gyro's bias and noise floor.
//! 2. **ramps** (Eq. 5): torque rising slowly from zero, alternating in direction, until the
//!    axis breaks loose; then no torque until it has stopped.
//! 3. **sines** (Eq. 4): a cosine torque at each test frequency, its amplitude from the nominal
//!    plant for a target rate amplitude, then no torque until the axis has stopped.
//! 4. **holds**: the rate held at ± each test rate by a PI loop (gains from the nominal
//!    inertia); at constant rate the torque is the friction, `c·ω + F_c·sgn(ω)`.
//!
//! Safety: every command is clamped to the torque limit, and the experiment aborts, commanding
//! zero torque from then on, when the rate or the joint angle (about where it started) leaves
//! its limit, an input is not finite, or a ramp reaches its largest torque without the axis
//! breaking loose.

use std::f64::consts::{PI, TAU};

use serde::{Deserialize, Serialize};

use crate::gimbal_config::AxisConfig;

/// What the experiment may do to the gimbal. Leaving a limit aborts it with zero torque.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyLimits {
    /// Commands are clamped to ± this, N·m.
    pub max_torque_nm: f64,
    /// |gyro rate − bias| above this aborts, rad/s.
    pub max_rate_rad_s: f64,
    /// |joint angle − its value at the start| above this aborts, rad.
    pub max_angle_rad: f64,
}

/// The experiments of one axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSettings {
    pub loop_rate_hz: f64,
    /// At rest before the first experiment (gyro bias and noise), s.
    pub rest_s: f64,
    /// Breakaway ramps: slope, N·m/s; the torque at which a ramp gives up, N·m; how many
    /// (alternating in direction).
    pub ramp_slope_nm_per_s: f64,
    pub ramp_max_nm: f64,
    pub ramps: usize,
    /// Sine tests: frequencies, Hz, and the torque amplitude at each, N·m.
    pub sine_hz: Vec<f64>,
    pub sine_torque_nm: Vec<f64>,
    /// Periods of each sine: the first two settle, the rest are fitted.
    pub sine_periods: usize,
    /// Constant-rate holds: the rates, rad/s (each held + then −), and how long each, s.
    pub hold_rates_rad_s: Vec<f64>,
    pub hold_s: f64,
    /// The PI that holds the rate: N·m·s/rad and N·m/rad.
    pub hold_kp_nm_s_per_rad: f64,
    pub hold_ki_nm_per_rad: f64,
    pub limits: SafetyLimits,
}

/// Samples at rest the fit needs at least: the gyro noise PSD's segments and band.
pub const MIN_REST_SAMPLES: u64 = 200;
/// Closed-loop bandwidth of the rate holds on the nominal inertia, Hz.
const HOLD_BANDWIDTH_HZ: f64 = 15.0;
/// The axis counts as stopped when the smoothed rate has been under this many noise floors...
const STOPPED_FLOORS: f64 = 3.0;
/// ...for this long, s; a stop that takes longer than `STOP_TIMEOUT_S` is no stop (the axis
/// keeps turning: friction is far off the nominal) and aborts.
const STOPPED_FOR_S: f64 = 0.2;
const STOP_TIMEOUT_S: f64 = 5.0;
/// A ramp has broken the axis loose when the smoothed rate exceeds this many noise floors.
const BREAKAWAY_FLOORS: f64 = 8.0;
/// ...or when the joint has moved this far from where the ramp started, rad (the fit finds the
/// breakaway itself, from the first movement: [`super::BREAKAWAY_ANGLE_RAD`]).
const BREAKAWAY_STOP_ANGLE_RAD: f64 = 1e-4;
/// How long the hold's PI brakes the axis to rest after a hold, s.
const BRAKE_S: f64 = 0.2;
/// Samples of the moving mean that smooths the gyro for the stop and breakaway decisions.
const SMOOTHING: usize = 10;

/// What the user chooses of an axis' experiments; the torques and gains follow from the nominal
/// axis ([`ExperimentSettings::planned`]). A gimbal whose travel is short needs slower or
/// shorter rate holds (each travels `hold_max_rate_rad_s · hold_s` out and back).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchPlan {
    /// At rest first (gyro bias and noise density), s.
    pub rest_s: f64,
    /// Breakaway ramps, alternating in direction.
    pub ramps: usize,
    /// Rate amplitude the sine torques are sized for on the nominal plant, rad/s: large enough
    /// that the inertia term dominates friction.
    pub sine_rate_amplitude_rad_s: f64,
    /// The fastest constant-rate hold, rad/s; the others are 1/2, 1/4 and 1/8 of it.
    pub hold_max_rate_rad_s: f64,
    /// Each hold, in each direction, s.
    pub hold_s: f64,
    /// Abort beyond these; `max_torque_nm` 0 is the nominal axis' torque limit (a smaller one
    /// clamps every command).
    pub max_rate_rad_s: f64,
    pub max_angle_rad: f64,
    pub max_torque_nm: f64,
}

impl BenchPlan {
    /// Ramps to 3× the breakaway torque in 3 s, sines at 2, 4 and 8 Hz for a 0.5 rad/s rate
    /// amplitude, holds at 0.25-2 rad/s for 0.4 s: about 24 s per axis on the paper gimbal.
    pub const DEFAULT: BenchPlan = BenchPlan {
        rest_s: 2.0,
        ramps: 4,
        sine_rate_amplitude_rad_s: 0.5,
        hold_max_rate_rad_s: 2.0,
        hold_s: 0.4,
        max_rate_rad_s: 4.0,
        max_angle_rad: 1.5,
        max_torque_nm: 0.0,
    };
}

impl Default for BenchPlan {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl ExperimentSettings {
    /// Settings for an axis whose nominal values (a datasheet, a CAD model, the config of a
    /// similar gimbal) are `nominal`, with the default [`BenchPlan`].
    pub fn for_nominal(nominal: &AxisConfig, loop_rate_hz: f64) -> Self {
        Self::planned(nominal, loop_rate_hz, &BenchPlan::default())
    }

    /// Settings for the nominal axis `nominal` and the user's `plan`: ramps at the nominal
    /// breakaway torque per second up to 3× it, sines at 2, 4 and 8 Hz sized for the plan's rate
    /// amplitude, hold gains for a 15 Hz rate loop on the nominal inertia.
    pub fn planned(nominal: &AxisConfig, loop_rate_hz: f64, plan: &BenchPlan) -> Self {
        let j = nominal.plant.inertia_kg_m2;
        let f = nominal.plant.friction;
        let sine_hz = vec![2.0, 4.0, 8.0];
        let sine_torque_nm = sine_hz
            .iter()
            .map(|&hz| {
                let w = TAU * hz;
                let reactive = j * w;
                plan.sine_rate_amplitude_rad_s * reactive.hypot(f.viscous_nm_s_per_rad)
                    + 4.0 / PI * f.coulomb_nm
            })
            .collect();
        let wc = TAU * HOLD_BANDWIDTH_HZ;
        let torque_limit = nominal.actuator.torque_limit_nm;
        ExperimentSettings {
            loop_rate_hz,
            rest_s: plan.rest_s,
            ramp_slope_nm_per_s: f.static_nm,
            ramp_max_nm: 3.0 * f.static_nm,
            ramps: plan.ramps,
            sine_hz,
            sine_torque_nm,
            sine_periods: 12,
            hold_rates_rad_s: [8.0, 4.0, 2.0, 1.0]
                .map(|d| plan.hold_max_rate_rad_s / d)
                .to_vec(),
            hold_s: plan.hold_s,
            hold_kp_nm_s_per_rad: j * wc,
            hold_ki_nm_per_rad: j * wc * wc / 5.0,
            limits: SafetyLimits {
                max_torque_nm: if plan.max_torque_nm > 0.0 {
                    plan.max_torque_nm.min(torque_limit)
                } else {
                    torque_limit
                },
                max_rate_rad_s: plan.max_rate_rad_s,
                max_angle_rad: plan.max_angle_rad,
            },
        }
    }

    fn periods(&self, seconds: f64) -> u64 {
        (seconds * self.loop_rate_hz).round().max(1.0) as u64
    }
}

/// Which experiment a period belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "phase", rename_all = "snake_case")]
pub enum Phase {
    Rest,
    /// Breakaway ramp `index` (even: positive torque, odd: negative).
    Ramp {
        index: usize,
    },
    /// Sine test `index`; `settling` during its first two periods.
    Sine {
        index: usize,
        settling: bool,
    },
    /// Rate hold `index` at `target_rad_s`; `settling` during its first half.
    Hold {
        index: usize,
        target_rad_s: f64,
        settling: bool,
    },
    /// The hold's PI bringing the axis to rest after a hold.
    Brake,
    /// No torque, waiting for the axis to stop after a ramp, a sine or a brake.
    Coast,
    Done,
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Phase::Rest => write!(f, "the rest"),
            Phase::Ramp { index } => write!(f, "breakaway ramp {index}"),
            Phase::Sine { index, settling } => {
                write!(
                    f,
                    "sine test {index}{}",
                    if *settling { " (settling)" } else { "" }
                )
            }
            Phase::Hold {
                index,
                target_rad_s,
                ..
            } => write!(f, "rate hold {index} at {target_rad_s} rad/s"),
            Phase::Brake => write!(f, "the brake after a hold"),
            Phase::Coast => write!(f, "a coast at zero torque"),
            Phase::Done => write!(f, "the end"),
        }
    }
}

/// One period as the experiment saw it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub phase: Phase,
    /// Torque commanded this period, N·m.
    pub torque_nm: f64,
    /// The gyro, rad/s, and the joint angle, rad, the command was computed from.
    pub rate_rad_s: f64,
    pub angle_rad: f64,
}

/// Why an experiment stopped early.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, thiserror::Error)]
pub enum Abort {
    #[error("rate {rate_rad_s:.3} rad/s beyond the limit of {limit_rad_s} rad/s during {phase}")]
    Rate {
        rate_rad_s: f64,
        limit_rad_s: f64,
        phase: String,
    },
    #[error(
        "joint angle moved {moved_rad:.3} rad, beyond the limit of {limit_rad} rad, during {phase}"
    )]
    Angle {
        moved_rad: f64,
        limit_rad: f64,
        phase: String,
    },
    #[error("ramp {index} reached {torque_nm} N·m without the axis breaking loose")]
    NoBreakaway { index: usize, torque_nm: f64 },
    #[error("the axis did not stop within {0} s of zero torque after {1}")]
    NoStop(f64, String),
    #[error("a non-finite {0} arrived")]
    NotFinite(&'static str),
    #[error("the experiment settings are unusable: {0}")]
    Settings(String),
}

/// What to command this period.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    Torque(f64),
    /// Finished: command zero torque from now on.
    Done,
    /// Stopped early: command zero torque from now on.
    Aborted(Abort),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    Rest,
    Ramp(usize),
    Sine(usize),
    Hold(usize),
    Done,
}

/// Runs the experiments of one axis, one period per [`Sequencer::step`].
#[derive(Debug, Clone)]
pub struct Sequencer {
    settings: ExperimentSettings,
    stage: Stage,
    /// Periods since the stage (or its coast) began.
    k: u64,
    coasting: bool,
    /// Periods the smoothed rate has been low while coasting.
    still: u64,
    angle0: Option<f64>,
    /// The joint angle when the current stage began.
    stage_angle: f64,
    bias_sum: f64,
    square_sum: f64,
    rest_n: u64,
    bias: f64,
    floor: f64,
    recent: std::collections::VecDeque<f64>,
    integral: f64,
    aborted: Option<Abort>,
    samples: Vec<Sample>,
}

impl Sequencer {
    pub fn new(settings: ExperimentSettings) -> Result<Self, Abort> {
        let s = &settings;
        let positive = [
            s.loop_rate_hz,
            s.ramp_slope_nm_per_s,
            s.ramp_max_nm,
            s.hold_s,
            s.hold_kp_nm_s_per_rad,
            s.limits.max_torque_nm,
            s.limits.max_rate_rad_s,
            s.limits.max_angle_rad,
            s.rest_s,
        ];
        let usable = positive.iter().all(|x| x.is_finite() && *x > 0.0)
            && s.hold_ki_nm_per_rad.is_finite()
            && s.hold_ki_nm_per_rad >= 0.0;
        if !usable {
            return Err(Abort::Settings(
                "rates, slopes, gains, durations and limits must be finite and > 0".into(),
            ));
        }
        if s.sine_hz.len() != s.sine_torque_nm.len() || s.sine_periods < 3 {
            return Err(Abort::Settings(
                "one sine torque per sine frequency, and at least 3 periods".into(),
            ));
        }
        if s.sine_hz
            .iter()
            .chain(&s.sine_torque_nm)
            .chain(&s.hold_rates_rad_s)
            .any(|x| !(x.is_finite() && *x > 0.0))
        {
            return Err(Abort::Settings(
                "sine frequencies, torques and hold rates must be > 0".into(),
            ));
        }
        if s.periods(s.rest_s) < MIN_REST_SAMPLES {
            return Err(Abort::Settings(format!(
                "rest_s {} s is {} samples at {} Hz; the gyro noise PSD needs at least \
                 {MIN_REST_SAMPLES}",
                s.rest_s,
                s.periods(s.rest_s),
                s.loop_rate_hz
            )));
        }
        // Each hold turns the axis out by rate · hold_s and back: refuse a plan that would run
        // into the angle limit instead of aborting half-way through it.
        let fastest = s.hold_rates_rad_s.iter().copied().fold(0.0, f64::max);
        let travel_rad = fastest * s.hold_s;
        if travel_rad >= s.limits.max_angle_rad {
            return Err(Abort::Settings(format!(
                "the rate holds travel {travel_rad:.3} rad ({fastest} rad/s for {} s), beyond \
                 max_angle_rad {}: lower the hold rate or the hold time",
                s.hold_s, s.limits.max_angle_rad
            )));
        }
        Ok(Sequencer {
            settings,
            stage: Stage::Rest,
            k: 0,
            coasting: false,
            still: 0,
            angle0: None,
            stage_angle: 0.0,
            bias_sum: 0.0,
            square_sum: 0.0,
            rest_n: 0,
            bias: 0.0,
            floor: 0.0,
            recent: std::collections::VecDeque::with_capacity(SMOOTHING),
            integral: 0.0,
            aborted: None,
            samples: Vec::new(),
        })
    }

    pub fn settings(&self) -> &ExperimentSettings {
        &self.settings
    }

    /// Every period so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    pub fn into_samples(self) -> Vec<Sample> {
        self.samples
    }

    pub fn abort_reason(&self) -> Option<&Abort> {
        self.aborted.as_ref()
    }

    pub fn is_finished(&self) -> bool {
        self.stage == Stage::Done || self.aborted.is_some()
    }

    /// The gyro's bias and the noise floor of its smoothed rate, from the rest, rad/s.
    pub fn bias_and_floor_rad_s(&self) -> (f64, f64) {
        (self.bias, self.floor)
    }

    /// Periods the whole experiment takes at most (each coast at its longest): for a plant's
    /// duration and a caller's timeout.
    pub fn longest_periods(&self) -> u64 {
        let s = &self.settings;
        let coast = s.periods(STOP_TIMEOUT_S + 0.5);
        let ramp = s.periods(s.ramp_max_nm / s.ramp_slope_nm_per_s) + coast;
        let sines: u64 = s
            .sine_hz
            .iter()
            .map(|f| s.periods(s.sine_periods as f64 / f) + coast)
            .sum();
        let holds = s.hold_rates_rad_s.len() as u64
            * (2 * s.periods(s.hold_s) + s.periods(BRAKE_S) + coast);
        s.periods(s.rest_s) + s.ramps as u64 * ramp + sines + holds + 1
    }

    /// One period: the gyro rate and joint angle sampled at its start. Returns the torque to
    /// command over it.
    pub fn step(&mut self, rate_rad_s: f64, angle_rad: f64) -> Command {
        if let Some(a) = &self.aborted {
            return Command::Aborted(a.clone());
        }
        if self.stage == Stage::Done {
            return Command::Done;
        }
        let phase = self.phase();
        let torque = match self.torque(rate_rad_s, angle_rad) {
            Ok(t) => t.clamp(
                -self.settings.limits.max_torque_nm,
                self.settings.limits.max_torque_nm,
            ),
            Err(abort) => {
                self.samples.push(Sample {
                    phase,
                    torque_nm: 0.0,
                    rate_rad_s,
                    angle_rad,
                });
                self.aborted = Some(abort.clone());
                return Command::Aborted(abort);
            }
        };
        self.samples.push(Sample {
            phase,
            torque_nm: torque,
            rate_rad_s,
            angle_rad,
        });
        self.k = self.k.wrapping_add(1);
        if self.stage == Stage::Done {
            Command::Done
        } else {
            Command::Torque(torque)
        }
    }

    /// The phase the next period belongs to.
    fn phase(&self) -> Phase {
        if self.coasting {
            return Phase::Coast;
        }
        let s = &self.settings;
        match self.stage {
            Stage::Rest => Phase::Rest,
            Stage::Ramp(index) => Phase::Ramp { index },
            Stage::Sine(index) => {
                let periods = self.k as f64 * s.sine_hz[index] / s.loop_rate_hz;
                if periods >= s.sine_periods as f64 {
                    Phase::Coast
                } else {
                    Phase::Sine {
                        index,
                        settling: periods < 2.0,
                    }
                }
            }
            Stage::Hold(index) => {
                let half = s.periods(s.hold_s);
                let rate = s.hold_rates_rad_s[index];
                match self.k / half {
                    0 | 1 => Phase::Hold {
                        index,
                        target_rad_s: if self.k < half { rate } else { -rate },
                        settling: self.k % half < half / 2,
                    },
                    _ if self.k < 2 * half + s.periods(BRAKE_S) => Phase::Brake,
                    _ => Phase::Coast,
                }
            }
            Stage::Done => Phase::Done,
        }
    }

    fn torque(&mut self, rate: f64, angle: f64) -> Result<f64, Abort> {
        if !rate.is_finite() {
            return Err(Abort::NotFinite("gyro rate"));
        }
        if !angle.is_finite() {
            return Err(Abort::NotFinite("joint angle"));
        }
        let angle0 = *self.angle0.get_or_insert(angle);
        let phase_name = || self.phase().to_string();
        let limits = self.settings.limits;
        if (angle - angle0).abs() > limits.max_angle_rad {
            return Err(Abort::Angle {
                moved_rad: angle - angle0,
                limit_rad: limits.max_angle_rad,
                phase: phase_name(),
            });
        }
        let moving = rate - self.bias;
        if moving.abs() > limits.max_rate_rad_s {
            return Err(Abort::Rate {
                rate_rad_s: moving,
                limit_rad_s: limits.max_rate_rad_s,
                phase: phase_name(),
            });
        }
        if self.recent.len() == SMOOTHING {
            self.recent.pop_front();
        }
        self.recent.push_back(moving);
        let smoothed = self.recent.iter().sum::<f64>() / self.recent.len() as f64;
        if self.coasting {
            return self.coast(smoothed);
        }
        if self.k == 0 {
            self.stage_angle = angle;
        }
        let s = self.settings.clone();
        let dt = 1.0 / s.loop_rate_hz;
        let t = self.k as f64 * dt;
        match self.stage {
            Stage::Rest => {
                self.bias_sum += rate;
                self.square_sum += rate * rate;
                self.rest_n += 1;
                if self.k + 1 >= s.periods(s.rest_s) {
                    let n = self.rest_n as f64;
                    self.bias = self.bias_sum / n;
                    let var = (self.square_sum / n - self.bias * self.bias).max(0.0);
                    // The floor of the smoothed rate: the noise averaged over SMOOTHING samples
                    // (white noise; 1e-6 rad/s keeps an ideal gyro's floor above zero).
                    self.floor = (var / SMOOTHING as f64).sqrt().max(1e-6);
                    self.recent.clear();
                    self.next_stage();
                }
                Ok(0.0)
            }
            Stage::Ramp(index) => {
                let gyro_moved = self.recent.len() == SMOOTHING
                    && smoothed.abs() > BREAKAWAY_FLOORS * self.floor;
                if gyro_moved || (angle - self.stage_angle).abs() > BREAKAWAY_STOP_ANGLE_RAD {
                    self.start_coast();
                    return Ok(0.0);
                }
                let torque = s.ramp_slope_nm_per_s * t;
                if torque > s.ramp_max_nm {
                    return Err(Abort::NoBreakaway {
                        index,
                        torque_nm: s.ramp_max_nm,
                    });
                }
                Ok(if index % 2 == 0 { torque } else { -torque })
            }
            Stage::Sine(index) => {
                let f = s.sine_hz[index];
                if t >= s.sine_periods as f64 / f {
                    self.start_coast();
                    return Ok(0.0);
                }
                Ok(s.sine_torque_nm[index] * (TAU * f * t).cos())
            }
            Stage::Hold(index) => {
                let half = s.periods(s.hold_s);
                if self.k >= 2 * half + s.periods(BRAKE_S) {
                    self.integral = 0.0;
                    self.start_coast();
                    return Ok(0.0);
                }
                let target = if self.k < half {
                    s.hold_rates_rad_s[index]
                } else if self.k < 2 * half {
                    -s.hold_rates_rad_s[index]
                } else {
                    0.0
                };
                let error = target - moving;
                self.integral += error * dt;
                Ok(s.hold_kp_nm_s_per_rad * error + s.hold_ki_nm_per_rad * self.integral)
            }
            Stage::Done => Ok(0.0),
        }
    }

    fn coast(&mut self, smoothed: f64) -> Result<f64, Abort> {
        let s = &self.settings;
        if smoothed.abs() < STOPPED_FLOORS * self.floor {
            self.still += 1;
        } else {
            self.still = 0;
        }
        if self.still >= s.periods(STOPPED_FOR_S) {
            self.coasting = false;
            self.next_stage();
        } else if self.k >= s.periods(STOP_TIMEOUT_S) {
            return Err(Abort::NoStop(STOP_TIMEOUT_S, self.stage_name()));
        }
        Ok(0.0)
    }

    fn stage_name(&self) -> String {
        match self.stage {
            Stage::Rest => "the rest".into(),
            Stage::Ramp(i) => format!("breakaway ramp {i}"),
            Stage::Sine(i) => format!("sine test {i}"),
            Stage::Hold(i) => format!("rate hold {i}"),
            Stage::Done => "the end".into(),
        }
    }

    fn start_coast(&mut self) {
        self.coasting = true;
        self.still = 0;
        // `step` counts this period once the torque is known: the coast starts at k = 0.
        self.k = u64::MAX;
    }

    fn next_stage(&mut self) {
        let s = &self.settings;
        let holds = if s.hold_rates_rad_s.is_empty() {
            Stage::Done
        } else {
            Stage::Hold(0)
        };
        let sines = if s.sine_hz.is_empty() {
            holds
        } else {
            Stage::Sine(0)
        };
        let ramps = if s.ramps == 0 { sines } else { Stage::Ramp(0) };
        self.stage = match self.stage {
            Stage::Rest => ramps,
            Stage::Ramp(i) if i + 1 < s.ramps => Stage::Ramp(i + 1),
            Stage::Ramp(_) => sines,
            Stage::Sine(i) if i + 1 < s.sine_hz.len() => Stage::Sine(i + 1),
            Stage::Sine(_) => holds,
            Stage::Hold(i) if i + 1 < s.hold_rates_rad_s.len() => Stage::Hold(i + 1),
            Stage::Hold(_) | Stage::Done => Stage::Done,
        };
        // `step` adds one after this period: the new stage starts at k = 0.
        self.k = u64::MAX;
    }
}
