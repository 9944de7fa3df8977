//! Identification of an axis from motor experiments (paper §2.4, Eqs. 4-5 and parameter
//! estimation), and the experiments themselves run on a simulated plant.
//!
//! Two kinds of experiment:
//! - a motor experiment file (currents and rates, `eots identify EXPERIMENT.csv`), fitted by
//!   [`identify`] as below;
//! - a bench experiment run through the node suite's topics ([`sequencer`]: rest, breakaway
//!   ramps, sines, constant-rate holds, with safety limits), fitted by
//!   [`fit_bench_experiment`], and run in process on a simulated axis by
//!   [`run_on_simulated_axis`].
//!
//! For the motor experiment file:
//!
//! - **Inertia** (Eq. 4): a sinusoidal current well above the friction corner; the rate follows
//!   `|ω/T_m| = 1/|J jω + c| ≈ 1/(J ω)`, so `J = T / (|ω| · ω)` per test frequency.
//! - **Static friction** (Eq. 5): a slow sawtooth current; the breakaway current (the moment the
//!   gyro leaves its noise floor, walked back to the last quiet sample) times the torque
//!   constant, the largest over the repetitions.
//! - **Viscous (and Coulomb) friction** by least squares on the sine records with J known:
//!   `T_m − J ω̇ = c·ω + F_c·sgn(ω)`.

mod bench_fit;
mod bench_sim;
pub mod sequencer;

pub use bench_fit::{
    AxisFit, BREAKAWAY_ANGLE_RAD, Durations, FitDetails, HoldFit, SineFit, fit_bench_experiment,
};
pub use bench_sim::{SimulatedRun, run_on_simulated_axis};

use std::f64::consts::TAU;

use serde::Serialize;

use crate::plant::{AxisPlant, AxisState, FixedStep};

/// Which part of the experiment a sample belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TestKind {
    /// Slow current ramps from rest (static friction).
    Sawtooth,
    /// Sinusoidal current at one frequency (inertia, viscous friction).
    Sine,
}

impl TestKind {
    pub fn name(self) -> &'static str {
        match self {
            TestKind::Sawtooth => "sawtooth",
            TestKind::Sine => "sine",
        }
    }
}

/// One record: uniform samples of commanded current and measured rate.
#[derive(Debug, Clone, PartialEq)]
pub struct TestRecord {
    pub kind: TestKind,
    pub sample_rate_hz: f64,
    pub current_a: Vec<f64>,
    pub rate_rad_s: Vec<f64>,
}

/// A motor experiment: the records and the motor's torque constant.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    pub torque_constant_nm_per_a: f64,
    pub records: Vec<TestRecord>,
}

/// What was identified.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Identified {
    pub inertia_kg_m2: f64,
    pub static_friction_nm: f64,
    pub viscous_nm_s_per_rad: f64,
    pub coulomb_friction_nm: f64,
    /// Spread of the per-frequency inertia estimates (max − min) / mean.
    pub inertia_spread: f64,
    /// Breakaway torques of the sawtooth repetitions, N·m.
    pub breakaways: usize,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    #[error("identification: the experiment has no {0} record")]
    Missing(&'static str),
    #[error("identification: {0}")]
    Bad(String),
}

/// Amplitude of the `f_hz` component of `x` over its last whole periods.
fn amplitude_at(x: &[f64], rate_hz: f64, f_hz: f64) -> f64 {
    let per_period = rate_hz / f_hz;
    let periods = ((x.len() as f64 / per_period).floor() - 1.0).max(1.0);
    let n = (periods * per_period).round() as usize;
    let start = x.len() - n.min(x.len());
    let (mut a, mut b) = (0.0, 0.0);
    for (i, v) in x.iter().enumerate().skip(start) {
        let ph = TAU * f_hz * i as f64 / rate_hz;
        a += v * ph.sin();
        b += v * ph.cos();
    }
    2.0 * (a * a + b * b).sqrt() / (x.len() - start) as f64
}

/// Dominant frequency of a sine record: the current's, found by projection on a fine grid.
fn sine_frequency(current: &[f64], rate_hz: f64) -> f64 {
    // Zero crossings (upward) give the period without an FFT.
    let ups: Vec<usize> = (1..current.len())
        .filter(|&i| current[i - 1] < 0.0 && current[i] >= 0.0)
        .collect();
    if ups.len() < 2 {
        return 0.0;
    }
    (ups.len() - 1) as f64 * rate_hz / (ups[ups.len() - 1] - ups[0]) as f64
}

/// Least squares on the sine records, away from the reversals:
/// `T − J ω̇ = c·ω + F_c·sgn(ω)` → (c, F_c).
fn friction_least_squares(
    sines: &[&TestRecord],
    kt: f64,
    inertia: f64,
) -> Result<(f64, f64), IdentifyError> {
    let (mut s_ww, mut s_ws, mut s_ss, mut s_wy, mut s_sy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for r in sines {
        let dt = 1.0 / r.sample_rate_hz;
        let w = &r.rate_rad_s;
        let peak = crate::stats::peak_abs(w);
        for i in 1..w.len().saturating_sub(1) {
            if w[i].abs() < 0.1 * peak {
                continue;
            }
            let accel = (w[i + 1] - w[i - 1]) / (2.0 * dt);
            let y = kt * r.current_a[i] - inertia * accel;
            let s = w[i].signum();
            s_ww += w[i] * w[i];
            s_ws += w[i] * s;
            s_ss += s * s;
            s_wy += w[i] * y;
            s_sy += s * y;
        }
    }
    let det = s_ww * s_ss - s_ws * s_ws;
    if det.abs() < 1e-300 {
        return Err(IdentifyError::Bad(
            "sine records do not determine the friction".into(),
        ));
    }
    Ok((
        (s_wy * s_ss - s_sy * s_ws) / det,
        (s_ww * s_sy - s_ws * s_wy) / det,
    ))
}

/// Eq. 4: the inertia from a sine test, |θ̇/T_m| = |1/(Js + c)|, solved for J at the test's
/// frequency: J = √((T_m/|θ̇|)² − c²)/ω, kg·m². With `damping` 0 it is the paper's
/// high-frequency form J = T_m/(|θ̇|·ω); [`identify`] refines it with the friction it finds
/// (viscous plus the Coulomb term's fundamental, 4F_c/(π|θ̇|)).
pub fn eq4_inertia_kg_m2(
    torque_amplitude_nm: f64,
    rate_amplitude_rad_s: f64,
    frequency_hz: f64,
    damping_nm_s_per_rad: f64,
) -> f64 {
    let reactive = ((torque_amplitude_nm / rate_amplitude_rad_s).powi(2)
        - damping_nm_s_per_rad * damping_nm_s_per_rad)
        .max(0.0)
        .sqrt();
    reactive / (TAU * frequency_hz)
}

/// Eq. 5: static friction = torque constant × friction-overcoming current, N·m.
pub fn eq5_static_friction_nm(torque_constant_nm_per_a: f64, breakaway_current_a: f64) -> f64 {
    torque_constant_nm_per_a * breakaway_current_a
}

/// Identify inertia, static, viscous and Coulomb friction from `exp`.
pub fn identify(exp: &Experiment) -> Result<Identified, IdentifyError> {
    let kt = exp.torque_constant_nm_per_a;
    if !(kt.is_finite() && kt > 0.0) {
        return Err(IdentifyError::Bad(format!(
            "torque constant must be > 0 (got {kt})"
        )));
    }
    let sines: Vec<&TestRecord> = exp
        .records
        .iter()
        .filter(|r| r.kind == TestKind::Sine)
        .collect();
    if sines.is_empty() {
        return Err(IdentifyError::Missing("sine"));
    }
    // Eq. 4 per frequency: first its high-frequency form J = T/(|ω|·ω), then refined with the
    // friction found by least squares, |T/ω| = |J jω + c + 4F_c/(π|ω|)| (the Coulomb term's
    // fundamental acts as extra damping), alternating three times.
    let mut tests = Vec::with_capacity(sines.len());
    for r in &sines {
        let f = sine_frequency(&r.current_a, r.sample_rate_hz);
        if f <= 0.0 {
            return Err(IdentifyError::Bad(
                "a sine record has fewer than two periods".into(),
            ));
        }
        let torque = kt * amplitude_at(&r.current_a, r.sample_rate_hz, f);
        let rate = amplitude_at(&r.rate_rad_s, r.sample_rate_hz, f);
        if rate <= 0.0 {
            return Err(IdentifyError::Bad(format!("no rate response at {f:.2} Hz")));
        }
        tests.push((f, torque, rate));
    }
    let (mut viscous, mut coulomb) = (0.0, 0.0);
    let mut inertias = Vec::new();
    let mut inertia = 0.0;
    for _ in 0..3 {
        inertias = tests
            .iter()
            .map(|&(f, torque, rate)| {
                let damping = viscous + 4.0 * coulomb / (std::f64::consts::PI * rate);
                eq4_inertia_kg_m2(torque, rate, f, damping)
            })
            .collect();
        inertia = inertias.iter().sum::<f64>() / inertias.len() as f64;
        (viscous, coulomb) = friction_least_squares(&sines, kt, inertia)?;
    }
    let spread = (inertias.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - inertias.iter().cloned().fold(f64::INFINITY, f64::min))
        / inertia;

    // Eq. 5: breakaway current of each sawtooth ramp.
    let saws: Vec<&TestRecord> = exp
        .records
        .iter()
        .filter(|r| r.kind == TestKind::Sawtooth)
        .collect();
    if saws.is_empty() {
        return Err(IdentifyError::Missing("sawtooth"));
    }
    let mut breakaways = Vec::new();
    for r in &saws {
        // Noise floor from the leading samples with no current (the axis at rest).
        let rest = r.current_a.iter().take_while(|c| **c == 0.0).count().max(1);
        let quiet = &r.rate_rad_s[..rest.min(r.rate_rad_s.len())];
        let floor = 5.0 * crate::stats::rms(quiet) + 1e-9;
        let mut i = 1;
        while i < r.rate_rad_s.len() {
            if r.rate_rad_s[i].abs() > 10.0 * floor {
                // Walk back to the last quiet sample: the breakaway.
                let mut j = i;
                while j > 0 && r.rate_rad_s[j - 1].abs() > floor {
                    j -= 1;
                }
                breakaways.push(eq5_static_friction_nm(
                    kt,
                    r.current_a[j.saturating_sub(1)].abs(),
                ));
                // Skip to the next ramp: wait for the current to drop back to zero.
                while i < r.current_a.len() && r.current_a[i].abs() > 1e-12 {
                    i += 1;
                }
                while i < r.rate_rad_s.len() && r.rate_rad_s[i].abs() > floor {
                    i += 1;
                }
            }
            i += 1;
        }
    }
    if breakaways.is_empty() {
        return Err(IdentifyError::Bad(
            "the sawtooth never broke the axis loose: raise its peak current".into(),
        ));
    }
    let static_friction = breakaways.iter().cloned().fold(0.0, f64::max);
    Ok(Identified {
        inertia_kg_m2: inertia,
        static_friction_nm: static_friction,
        viscous_nm_s_per_rad: viscous,
        coulomb_friction_nm: coulomb,
        inertia_spread: spread,
        breakaways: breakaways.len(),
    })
}

/// Settings of the experiments run on a simulated axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExperimentPlan {
    pub torque_constant_nm_per_a: f64,
    pub sample_rate_hz: f64,
    /// Sine test frequencies, Hz, and current amplitude, A.
    pub sine_hz: [f64; 3],
    pub sine_current_a: f64,
    /// Sawtooth: peak current, A; ramp time, s; repetitions.
    pub sawtooth_peak_a: f64,
    pub sawtooth_ramp_s: f64,
    pub sawtooth_repeats: usize,
}

/// Run the sawtooth and sine experiments on `plant` (base at rest), sampled like a real rig.
pub fn run_experiments(plant: &AxisPlant, plan: &ExperimentPlan) -> Experiment {
    let dt = 1.0 / plan.sample_rate_hz;
    let kt = plan.torque_constant_nm_per_a;
    let plant = FixedStep::new(*plant, dt);
    let mut records = Vec::new();
    // Sawtooth: 1 s at rest, then ramps separated by 1.5 s rests (the axis coasts to a stop).
    let mut state = AxisState {
        stuck: true,
        ..Default::default()
    };
    let mut current = Vec::new();
    let mut rate = Vec::new();
    let mut push = |state: &mut AxisState, i_a: f64| {
        plant.step(state, kt * i_a, 0.0, 0.0);
        current.push(i_a);
        rate.push(state.rate_rad_s);
    };
    let rest = (1.0 * plan.sample_rate_hz) as usize;
    for _ in 0..rest {
        push(&mut state, 0.0);
    }
    let ramp = (plan.sawtooth_ramp_s * plan.sample_rate_hz) as usize;
    for k in 0..plan.sawtooth_repeats {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        for i in 0..ramp {
            push(
                &mut state,
                sign * plan.sawtooth_peak_a * i as f64 / ramp as f64,
            );
        }
        for _ in 0..(1.5 * plan.sample_rate_hz) as usize {
            push(&mut state, 0.0);
        }
    }
    records.push(TestRecord {
        kind: TestKind::Sawtooth,
        sample_rate_hz: plan.sample_rate_hz,
        current_a: current,
        rate_rad_s: rate,
    });
    for &f in &plan.sine_hz {
        let mut state = AxisState {
            stuck: true,
            ..Default::default()
        };
        let n = (20.0 / f * plan.sample_rate_hz) as usize; // 20 periods
        let mut current = Vec::with_capacity(n);
        let mut rate = Vec::with_capacity(n);
        for i in 0..n {
            let i_a = plan.sine_current_a * (TAU * f * i as f64 * dt).sin();
            plant.step(&mut state, kt * i_a, 0.0, 0.0);
            current.push(i_a);
            rate.push(state.rate_rad_s);
        }
        records.push(TestRecord {
            kind: TestKind::Sine,
            sample_rate_hz: plan.sample_rate_hz,
            current_a: current,
            rate_rad_s: rate,
        });
    }
    Experiment {
        torque_constant_nm_per_a: kt,
        records,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq4_and_eq5_by_hand() {
        // J = T/(|θ̇|·ω): 0.01 N·m moving the axis at 0.5 rad/s peak at 10 Hz.
        let j = eq4_inertia_kg_m2(0.01, 0.5, 10.0, 0.0);
        assert!((j - 0.01 / (0.5 * TAU * 10.0)).abs() < 1e-15);
        // Damping takes its share of |T/θ̇| out of the reactive part.
        let with_c = eq4_inertia_kg_m2(0.01, 0.5, 10.0, 0.012);
        assert!((with_c - 0.016 / (TAU * 10.0)).abs() < 1e-12, "{with_c}");
        assert_eq!(eq5_static_friction_nm(0.048, 0.03), 0.048 * 0.03);
    }
    use crate::plant::Friction;

    #[test]
    fn identification_round_trip_is_within_5_percent() {
        for (j, fs) in [(0.001670, 0.00144), (0.000622, 0.00144), (0.004, 0.003)] {
            let plant = AxisPlant {
                inertia_kg_m2: j,
                friction: Friction {
                    static_nm: fs,
                    coulomb_nm: 0.8 * fs,
                    viscous_nm_s_per_rad: 0.0017,
                },
            };
            let plan = ExperimentPlan {
                torque_constant_nm_per_a: 0.1,
                sample_rate_hz: 10_000.0,
                sine_hz: [0.5, 1.0, 2.0],
                sine_current_a: 0.5,
                sawtooth_peak_a: 0.1,
                sawtooth_ramp_s: 4.0,
                sawtooth_repeats: 4,
            };
            let id = identify(&run_experiments(&plant, &plan)).unwrap();
            let close = |a: f64, b: f64| (a / b - 1.0).abs() < 0.05;
            assert!(close(id.inertia_kg_m2, j), "{id:?}");
            assert!(close(id.static_friction_nm, fs), "{id:?}");
            assert!(close(id.viscous_nm_s_per_rad, 0.0017), "{id:?}");
            assert!(close(id.coulomb_friction_nm, 0.8 * fs), "{id:?}");
            assert_eq!(id.breakaways, 4);
        }
    }
}
