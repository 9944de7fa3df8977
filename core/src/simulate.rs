//! Time-domain simulation of one stabilized axis (paper §2.4): the stick-slip plant integrated
//! at a fine fixed step, the discrete controller at its loop rate, the payload gyro between them,
//! and the drone's rate dragging the gimbal through the bearing.
//!
//! Per control period: the gyro is sampled (first-order bandwidth, bias, white noise), the
//! controller computes a torque, and after `delay_samples` periods that torque is held (ZOH)
//! over the plant steps of one period. Everything random comes from the seed: the same seed
//! gives the same bits.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::controller::RateController;
use crate::gimbal_controller::{AxisController, per_axis_estimate};
use crate::isolator::{Isolator, IsolatorConfig};
use crate::los_statistics::{LosStatistics, SettleTooLong};
use crate::plant::{AxisPlant, AxisState, FixedStep};
use crate::pointing::{AxisPointing, InsError, PointingLoopConfig, TrackerCamera};
use crate::remedies::AxisRemedies;
use crate::stats::{peak_abs, rms};
use crate::synth::unit_interval;

/// The payload gyro that closes the rate loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct GyroModel {
    /// White rate-noise density, one-sided, rad/s/√Hz.
    pub noise_density_rad_s_sqrt_hz: f64,
    /// Constant bias, rad/s.
    pub bias_rad_s: f64,
    /// First-order bandwidth, Hz (`None`: ideal).
    pub bandwidth_hz: Option<f64>,
}

/// One axis' loop: plant, controller, actuator limit, gyro, delay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisLoop {
    pub plant: AxisPlant,
    pub controller: RateController,
    pub torque_limit_nm: f64,
    pub gyro: GyroModel,
    /// Control periods between a gyro sample and the torque it causes (1: one-sample delay).
    pub delay_samples: u32,
    /// Disturbance rejection beyond the loop's gain ([`crate::remedies`]).
    pub remedies: AxisRemedies,
}

/// Rates and duration of a simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimTiming {
    pub loop_rate_hz: f64,
    /// Plant integration rate; an integer multiple of the loop rate.
    pub plant_rate_hz: f64,
    /// Initial part left out of the statistics, s.
    pub settle_s: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error(
        "simulation: plant_rate_hz ({plant}) must be a whole multiple of loop_rate_hz ({control})"
    )]
    RateRatio { plant: f64, control: f64 },
    #[error(
        "simulation: the base-rate signal has {0} samples; at least one control period plus one sample is needed"
    )]
    TooShort(usize),
    #[error(transparent)]
    SettleTooLong(#[from] SettleTooLong),
}

/// The recorded run, one entry per control period.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AxisTrace {
    pub loop_rate_hz: f64,
    /// Inertial angle of the gimbal: the LOS error, rad.
    pub los_rad: Vec<f64>,
    /// Inertial rate of the gimbal, rad/s.
    pub rate_rad_s: Vec<f64>,
    /// What the gyro reported, rad/s.
    pub gyro_rad_s: Vec<f64>,
    /// Motor torque applied over the period, N·m.
    pub torque_nm: Vec<f64>,
    /// The controller's command computed from this period's gyro sample, N·m: what it
    /// publishes on `gimbal/effort_command`, applied `delay_samples` periods later.
    pub command_nm: Vec<f64>,
    /// Bearing friction on the gimbal at the end of the period (the disturbance torque), N·m.
    pub friction_nm: Vec<f64>,
    /// Base (drone) rate at the sample, rad/s.
    pub base_rate_rad_s: Vec<f64>,
    /// Base (drone) angle at the sample, from 0 at t = 0, rad ([`AxisSim::base_angle_rad`]):
    /// the angle the base dragged the axis' bearing through.
    pub base_angle_rad: Vec<f64>,
    /// What the axis' encoder read at the sample, rad: `los_rad − base_angle_rad` in the
    /// per-axis model (from the pointing at t = 0), the absolute joint angle in 3-D.
    pub joint_rad: Vec<f64>,
    /// Whether the bearing was stuck at the end of the period.
    pub stuck: Vec<bool>,
    /// Whether a pointing loop held the LOS at zero ([`crate::pointing`]): then the summary's
    /// `los_rms_urad` is the whole error.
    pub pointing_loop: bool,
}

/// Statistics after the settling time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisSummary {
    /// RMS of the LOS jitter over the measured window, µrad: about the mean, and above the
    /// jitter high-pass corner when one is set (see [`AxisTrace::summary`]). A rate loop has no
    /// angle reference: it holds the integral of the *measured* rate, so whatever the gimbal
    /// turned before the loop took hold (and any gyro bias) stays as a constant pointing
    /// offset, reported apart as `los_mean_urad`. With a pointing loop (which holds the LOS at
    /// its command, zero) it is instead the whole pointing error: RMS about zero, no high-pass.
    pub los_rms_urad: f64,
    /// The jitter: RMS about the mean above the high-pass corner, µrad (`los_rms_urad` without
    /// a pointing loop).
    pub los_jitter_urad: f64,
    /// What the jitter leaves out, RMS about zero, µrad: the drift below the corner and the
    /// offset.
    pub los_drift_urad: f64,
    /// Largest |jitter|, µrad.
    pub los_peak_urad: f64,
    /// RMS of the LOS angle about its mean, all frequencies, µrad.
    pub los_rms_wideband_urad: f64,
    /// Mean LOS angle over the measured window, µrad.
    pub los_mean_urad: f64,
    pub torque_rms_nm: f64,
    pub torque_peak_nm: f64,
    pub disturbance_rms_rad_s: f64,
    /// Share of the time the bearing stuck.
    pub stuck_fraction: f64,
}

pub(crate) fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller with the portable libm, so the noise is the same on every machine; 1 - u keeps
    // the logarithm's argument in (0, 1]. Not rand_distr's `StandardNormal`: its ziggurat takes
    // the platform's `exp`/`ln` in the tails, so a seed's gyro noise (and every LOS figure the
    // README quotes) could differ between machines; and these bits are what recorded seeds mean.
    let u1 = 1.0 - unit_interval(rng);
    let u2 = unit_interval(rng);
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(std::f64::consts::TAU * u2)
}

/// One axis of the simulated gimbal, advanced one control period at a time: the gyro, the
/// computation delay and the plant, without the controller. [`simulate_axis`] closes the loop
/// in-process; the `gimbal_plant` node closes it over DDS with the same calls, so both give the
/// same bits.
#[derive(Debug, Clone)]
pub struct AxisSim {
    plant: FixedStep,
    sub_steps: usize,
    gyro: GyroModel,
    noise_sigma: f64,
    gyro_pole: Option<f64>,
    rng: ChaCha8Rng,
    state: AxisState,
    gyro_filtered: f64,
    /// Commands computed but not yet applied (the computation delay).
    pending: std::collections::VecDeque<f64>,
    last_torque_nm: f64,
    last_friction_nm: f64,
    plant_rate_hz: f64,
    /// The base's rate at the last plant step, rad/s, and its angle since t = 0, rad.
    base_rate_rad_s: f64,
    base_angle_rad: f64,
}

impl AxisSim {
    /// The gimbal at rest on the bearing, turning with the base at `initial_base_rad_s`. The gyro
    /// noise uses `seed` with stream `stream` (one per axis).
    pub fn new(
        axis: &AxisLoop,
        timing: &SimTiming,
        initial_base_rad_s: f64,
        seed: u64,
        stream: u64,
    ) -> Result<Self, SimError> {
        let ratio = timing.plant_rate_hz / timing.loop_rate_hz;
        if !(ratio >= 1.0 && (ratio - ratio.round()).abs() < 1e-9) {
            return Err(SimError::RateRatio {
                plant: timing.plant_rate_hz,
                control: timing.loop_rate_hz,
            });
        }
        let dt_loop = 1.0 / timing.loop_rate_hz;
        let rng = crate::streams::rng(seed, stream);
        Ok(Self {
            plant: FixedStep::new(axis.plant, 1.0 / timing.plant_rate_hz),
            sub_steps: ratio.round() as usize,
            gyro: axis.gyro,
            noise_sigma: axis.gyro.noise_density_rad_s_sqrt_hz * (timing.loop_rate_hz / 2.0).sqrt(),
            gyro_pole: axis
                .gyro
                .bandwidth_hz
                .map(|bw| (-std::f64::consts::TAU * bw * dt_loop).exp()),
            rng,
            state: AxisState {
                angle_rad: 0.0,
                rate_rad_s: initial_base_rad_s,
                stuck: true,
            },
            gyro_filtered: initial_base_rad_s,
            pending: std::collections::VecDeque::from(vec![0.0; axis.delay_samples as usize]),
            last_torque_nm: 0.0,
            last_friction_nm: 0.0,
            plant_rate_hz: timing.plant_rate_hz,
            base_rate_rad_s: initial_base_rad_s,
            base_angle_rad: 0.0,
        })
    }

    /// Plant steps per control period.
    pub fn sub_steps(&self) -> usize {
        self.sub_steps
    }

    /// The axis now: LOS angle, inertial rate, stick state.
    pub fn state(&self) -> AxisState {
        self.state
    }

    /// The base (drone) rate now, rad/s: the last plant-rate sample [`advance`](Self::advance)
    /// was given, or the initial rate.
    pub fn base_rate_rad_s(&self) -> f64 {
        self.base_rate_rad_s
    }

    /// The base's angle since t = 0, rad: the trapezoid of the base rate at the plant rate. The
    /// one integration of it, for every joint angle published or written (`joint = LOS − base`).
    pub fn base_angle_rad(&self) -> f64 {
        self.base_angle_rad
    }

    /// Torque applied over the last period and the friction at its end, N·m.
    pub fn last_torque_and_friction_nm(&self) -> (f64, f64) {
        (self.last_torque_nm, self.last_friction_nm)
    }

    /// Sample the gyro at the start of a period (bandwidth, bias, noise), rad/s. Call once per
    /// period, before [`advance`](Self::advance).
    pub fn sample_gyro(&mut self) -> f64 {
        self.sample_gyro_sensing(self.state.rate_rad_s)
    }

    /// [`sample_gyro`](Self::sample_gyro) of a gyro that senses `sensed_rad_s` rather than the
    /// axis' own inertial rate: a payload gyro on a gimbal pointed off its axes also feels the
    /// base motion the kinematics project onto it ([`crate::gimbal_sim`]).
    pub fn sample_gyro_sensing(&mut self, sensed_rad_s: f64) -> f64 {
        self.gyro_filtered = match self.gyro_pole {
            Some(q) => q * self.gyro_filtered + (1.0 - q) * sensed_rad_s,
            None => sensed_rad_s,
        };
        let noise = if self.noise_sigma > 0.0 {
            self.noise_sigma * standard_normal(&mut self.rng)
        } else {
            0.0
        };
        self.gyro_filtered + self.gyro.bias_rad_s + noise
    }

    /// Queue this period's motor command, apply the one due after the delay over the period,
    /// with the base rate sampled at the plant steps (`sub_steps() + 1` samples, both ends
    /// included). Returns the torque applied, N·m.
    pub fn advance(&mut self, command_nm: f64, base_rad_s: &[f64]) -> f64 {
        debug_assert_eq!(base_rad_s.len(), self.sub_steps + 1);
        self.pending.push_back(command_nm);
        let torque = self.pending.pop_front().unwrap_or(0.0);
        let mut friction = 0.0;
        for pair in base_rad_s.windows(2) {
            friction = self
                .plant
                .step(&mut self.state, torque, pair[0], pair[1])
                .friction_nm;
        }
        self.last_torque_nm = torque;
        self.last_friction_nm = friction;
        let dt = 1.0 / self.plant_rate_hz;
        for w in base_rad_s.windows(2) {
            self.base_angle_rad += trapezoid_step(w[0], w[1], dt);
        }
        if let Some(&last) = base_rad_s.last() {
            self.base_rate_rad_s = last;
        }
        torque
    }
}

/// The angle turned between two rate samples `dt_s` apart, rad: the one trapezoid step of every
/// base angle (the plant's, and a controller node's INS integration of the same samples, which
/// must give the same bits).
pub fn trapezoid_step(rate0_rad_s: f64, rate1_rad_s: f64, dt_s: f64) -> f64 {
    0.5 * (rate0_rad_s + rate1_rad_s) * dt_s
}

/// Simulate one axis driven by `base_rate_rad_s`, sampled at the plant rate from t = 0. The
/// gyro noise uses `seed` with stream `stream` (one per axis).
pub fn simulate_axis(
    axis: &AxisLoop,
    base_rate_rad_s: &[f64],
    timing: &SimTiming,
    seed: u64,
    stream: u64,
) -> Result<AxisTrace, SimError> {
    simulate_axis_pointed(axis, base_rate_rad_s, timing, seed, stream, None, None)
}

/// The pointing loop of a per-axis run: its config, and the random streams of the INS error
/// about the axis' base axis and of the tracker noise.
#[derive(Debug, Clone, Copy)]
pub struct AxisPointingSetup<'a> {
    pub config: &'a PointingLoopConfig,
    pub ins_stream: u64,
    pub tracker_stream: u64,
}

/// [`simulate_axis`] of a drone turning at `drone_rate_rad_s`, with a pointing loop around the
/// rate loop when `pointing` is given (the LOS estimate is the encoder's joint angle on the
/// drone's angle from its INS, with the INS's error about the base axis) and the gimbal's base
/// on `isolator` when one is given (else the base is the drone).
pub fn simulate_axis_pointed(
    axis: &AxisLoop,
    drone_rate_rad_s: &[f64],
    timing: &SimTiming,
    seed: u64,
    stream: u64,
    pointing: Option<AxisPointingSetup<'_>>,
    isolator: Option<&IsolatorConfig>,
) -> Result<AxisTrace, SimError> {
    let isolated;
    let base_rate_rad_s = match isolator {
        Some(i) => {
            isolated = Isolator::filter(i, timing.plant_rate_hz, drone_rate_rad_s);
            &isolated[..]
        }
        None => drone_rate_rad_s,
    };
    let first_base = base_rate_rad_s.first().copied().unwrap_or(0.0);
    let mut sim = AxisSim::new(axis, timing, first_base, seed, stream)?;
    let sub = sim.sub_steps();
    if base_rate_rad_s.len() < sub + 1 {
        return Err(SimError::TooShort(base_rate_rad_s.len()));
    }
    let periods = (base_rate_rad_s.len() - 1) / sub;
    let mut controller = AxisController::new(axis, timing.loop_rate_hz);
    let mut outer = pointing.map(|p| {
        (
            InsError::new(&p.config.ins, timing.loop_rate_hz, seed, p.ins_stream),
            AxisPointing::new(p.config, timing.loop_rate_hz),
            p.config
                .tracker
                .map(|t| TrackerCamera::new(&t, timing.loop_rate_hz, seed, p.tracker_stream)),
        )
    });
    let mut trace = AxisTrace::with_capacity(timing.loop_rate_hz, periods);
    trace.pointing_loop = outer.is_some();
    // The drone's angle, integrated as the base's is (and as the controller node integrates
    // the drone's rate it reads): what the INS reports.
    let mut drone_angle_rad = 0.0;
    let dt_plant = 1.0 / timing.plant_rate_hz;
    for k in 0..periods {
        let measured = sim.sample_gyro();
        let state = sim.state();
        // What the encoder reads (the one subtraction the plant node publishes).
        let joint_rad = state.angle_rad - sim.base_angle_rad();
        let setpoint = match outer.as_mut() {
            Some((ins, loop_, camera)) => {
                let k = k as u64;
                let frames = camera
                    .as_mut()
                    .map(|c| c.at(k, state.angle_rad))
                    .unwrap_or_default();
                let estimate = per_axis_estimate(joint_rad, drone_angle_rad, ins.at(k), 0.0);
                loop_.rate_command(k, estimate, &frames)
            }
            None => 0.0,
        };
        if outer.is_some() {
            for w in drone_rate_rad_s[k * sub..=(k + 1) * sub].windows(2) {
                drone_angle_rad += trapezoid_step(w[0], w[1], dt_plant);
            }
        }
        let command = controller.command(
            setpoint - measured,
            measured,
            joint_rad,
            measured - drone_rate_rad_s[k * sub],
        );
        trace.advance(
            &mut sim,
            measured,
            command,
            &base_rate_rad_s[k * sub..=(k + 1) * sub],
        );
    }
    Ok(trace)
}

impl AxisTrace {
    /// Records one control period of `sim`, whose gyro read `measured` and whose controller
    /// commanded `command_nm`: the state at its start, then the period advanced on the base
    /// rate `base_rad_s` (`sub_steps() + 1` plant samples) and what it applied.
    pub(crate) fn advance(
        &mut self,
        sim: &mut AxisSim,
        measured: f64,
        command_nm: f64,
        base_rad_s: &[f64],
    ) {
        let state = sim.state();
        self.los_rad.push(state.angle_rad);
        self.rate_rad_s.push(state.rate_rad_s);
        self.gyro_rad_s.push(measured);
        self.base_rate_rad_s.push(base_rad_s[0]);
        self.base_angle_rad.push(sim.base_angle_rad());
        self.joint_rad.push(state.angle_rad - sim.base_angle_rad());
        self.command_nm.push(command_nm);
        let torque = sim.advance(command_nm, base_rad_s);
        self.torque_nm.push(torque);
        self.friction_nm.push(sim.last_torque_and_friction_nm().1);
        self.stuck.push(sim.state().stuck);
    }

    pub(crate) fn with_capacity(loop_rate_hz: f64, periods: usize) -> Self {
        let series = || Vec::with_capacity(periods);
        Self {
            loop_rate_hz,
            los_rad: series(),
            rate_rad_s: series(),
            gyro_rad_s: series(),
            torque_nm: series(),
            command_nm: series(),
            friction_nm: series(),
            base_rate_rad_s: series(),
            base_angle_rad: series(),
            joint_rad: series(),
            stuck: Vec::with_capacity(periods),
            pointing_loop: false,
        }
    }

    pub fn duration_s(&self) -> f64 {
        self.los_rad.len() as f64 / self.loop_rate_hz
    }

    /// Statistics over the part after `settle_s`; the LOS figures are [`LosStatistics::of`].
    pub fn summary(&self, settle_s: f64, jitter_highpass_hz: f64) -> Result<AxisSummary, SimError> {
        let los = LosStatistics::of(
            &self.los_rad,
            self.loop_rate_hz,
            settle_s,
            jitter_highpass_hz,
        )?;
        let first = los.first_sample;
        let stuck = self.stuck[first..].iter().filter(|s| **s).count();
        Ok(AxisSummary {
            los_rms_urad: los.reported_rms_rad(self.pointing_loop) * 1e6,
            los_jitter_urad: los.rms_rad * 1e6,
            los_drift_urad: los.drift_rad * 1e6,
            los_peak_urad: los.peak_rad * 1e6,
            los_rms_wideband_urad: los.rms_wideband_rad * 1e6,
            los_mean_urad: los.mean_rad * 1e6,
            torque_rms_nm: rms(&self.torque_nm[first..]),
            torque_peak_nm: peak_abs(&self.torque_nm[first..]),
            disturbance_rms_rad_s: rms(&self.base_rate_rad_s[first..]),
            stuck_fraction: stuck as f64 / (self.stuck.len() - first) as f64,
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::controller::{ControllerShape, LinearAxis, kp_for_crossover};
    use crate::plant::Friction;
    use realfft::num_complex::Complex64;
    use std::f64::consts::TAU;

    pub(crate) fn pan_loop(friction: bool) -> AxisLoop {
        let axis = LinearAxis {
            inertia_kg_m2: 0.00167,
            viscous_nm_s_per_rad: 0.0017,
        };
        AxisLoop {
            plant: AxisPlant {
                inertia_kg_m2: axis.inertia_kg_m2,
                friction: Friction {
                    static_nm: if friction { 0.00144 } else { 0.0 },
                    coulomb_nm: if friction { 0.00144 } else { 0.0 },
                    viscous_nm_s_per_rad: axis.viscous_nm_s_per_rad,
                },
            },
            controller: RateController {
                shape: ControllerShape::PiLpfLead,
                kp_nm_s_per_rad: kp_for_crossover(&axis, 30.0),
                integrator_hz: 5.0,
                boost_hz: 1.5,
                lead_zero_hz: 15.0,
                lead_pole_hz: 90.0,
            },
            torque_limit_nm: 1.0,
            gyro: GyroModel::default(),
            delay_samples: 1,
            remedies: AxisRemedies::default(),
        }
    }

    pub(crate) const TIMING: SimTiming = SimTiming {
        loop_rate_hz: 1000.0,
        plant_rate_hz: 10_000.0,
        settle_s: 2.0,
    };

    #[test]
    fn friction_free_run_matches_the_linear_disturbance_response() {
        // Base rate sine at 3 Hz; with viscous friction only the loop is linear, and the LOS
        // amplitude must follow |θ/ω_base| of the discrete loop. Continuous-time closed form
        // θ/ω_b = c/(Js² + cs + sC(s)) is within 1 % at 3 Hz, far below the 1 kHz loop rate.
        let lp = pan_loop(false);
        let f = 3.0;
        let n = 10_000 * 12 + 1;
        let base: Vec<f64> = (0..n)
            .map(|i| 0.05 * (TAU * f * i as f64 / 1e4).sin())
            .collect();
        let trace = simulate_axis(&lp, &base, &TIMING, 1, 0).unwrap();
        // Amplitude from the last 6 s (18 whole periods), sine/cosine projection.
        let m = 6000;
        let (mut a, mut b) = (0.0, 0.0);
        for i in trace.los_rad.len() - m..trace.los_rad.len() {
            let ph = TAU * f * i as f64 / 1000.0;
            a += trace.los_rad[i] * ph.sin();
            b += trace.los_rad[i] * ph.cos();
        }
        let measured = Complex64::new(a, b).norm() * 2.0 / m as f64;
        let axis = LinearAxis {
            inertia_kg_m2: 0.00167,
            viscous_nm_s_per_rad: 0.0017,
        };
        let expect = lp.controller.base_rate_to_los(&axis).at_hz(f).norm() * 0.05;
        assert!(
            (measured - expect).abs() < 0.01 * expect,
            "{measured} vs {expect}"
        );
    }

    #[test]
    fn same_seed_same_bits_with_gyro_noise() {
        let mut lp = pan_loop(true);
        lp.gyro = GyroModel {
            noise_density_rad_s_sqrt_hz: 1e-4,
            bias_rad_s: 1e-4,
            bandwidth_hz: Some(200.0),
        };
        let base: Vec<f64> = (0..20_001)
            .map(|i| 0.05 * (TAU * 1.3 * i as f64 / 1e4).sin())
            .collect();
        let a = simulate_axis(&lp, &base, &TIMING, 7, 0).unwrap();
        let b = simulate_axis(&lp, &base, &TIMING, 7, 0).unwrap();
        let c = simulate_axis(&lp, &base, &TIMING, 8, 0).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.los_rad, c.los_rad);
    }

    #[test]
    fn friction_makes_the_disturbance_and_the_loop_rejects_it() {
        let base: Vec<f64> = (0..10_000 * 10 + 1)
            .map(|i| 0.05 * (TAU * 0.8 * i as f64 / 1e4).sin())
            .collect();
        let open = AxisLoop {
            torque_limit_nm: 0.0,
            ..pan_loop(true)
        };
        let closed = pan_loop(true);
        let s_open = simulate_axis(&open, &base, &TIMING, 1, 0)
            .unwrap()
            .summary(2.0, 0.0)
            .unwrap();
        let s_closed = simulate_axis(&closed, &base, &TIMING, 1, 0)
            .unwrap()
            .summary(2.0, 0.0)
            .unwrap();
        // Without torque the gimbal is dragged along (stuck); the loop holds the LOS at least
        // 50 times better.
        assert!(s_open.stuck_fraction > 0.5, "{s_open:?}");
        assert!(
            s_closed.los_rms_urad < 0.02 * s_open.los_rms_urad,
            "{s_closed:?} vs {s_open:?}"
        );
        assert!(s_closed.torque_peak_nm <= 1.0);
    }

    #[test]
    fn bad_timing_is_refused() {
        let lp = pan_loop(true);
        let t = SimTiming {
            plant_rate_hz: 2500.0,
            ..TIMING
        };
        assert!(simulate_axis(&lp, &[0.0; 100], &t, 1, 0).is_err());
        assert!(simulate_axis(&lp, &[0.0; 5], &TIMING, 1, 0).is_err());
        let trace = simulate_axis(&lp, &[0.0; 101], &TIMING, 1, 0).unwrap();
        assert!(trace.summary(5.0, 0.0).is_err());
    }
}
