//! Robust tuning (issue 13): gains that hold on a set of plants, not one. The set spans the
//! uncertainty of an identified gimbal — inertia, breakaway, Coulomb and viscous friction scaled
//! within bounds, gyro noise ×0.5–2, an extra sample of delay — drawn from a seed (the nominal
//! plant is always variant 0). A candidate must keep the margins on *every* variant (checked
//! first, by frequency sweeps) and the torque under the limit; among those, the search
//! minimises the worst (or a chosen percentile) LOS jitter over the set. The variants of a
//! candidate are simulated on all cores, and every variant sees the same base rate and gyro
//! noise stream, so two candidates differ only by their gains.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{TuneError, TuneLimits, compass_search};
use crate::controller::RateController;
pub use crate::gimbal_config::VariantBounds;
use crate::gimbal_config::{GimbalAxis, GimbalConfig};
use crate::lti::Margins;
use crate::plant::AxisPlant;
use crate::profile::DisturbanceProfile;
use crate::rate_loop::LoopModel;
use crate::simulate::{AxisLoop, simulate_axis_pointed};
use crate::stabilization::axis_pointing;
use crate::stabilization::base_rate;
use crate::synth::unit_interval;

/// One plant of the set, as multipliers of the config's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlantVariant {
    pub index: usize,
    pub inertia_scale: f64,
    pub static_scale: f64,
    pub coulomb_scale: f64,
    pub viscous_scale: f64,
    pub gyro_noise_scale: f64,
    pub extra_delay_samples: u32,
}

impl PlantVariant {
    pub const NOMINAL: PlantVariant = PlantVariant {
        index: 0,
        inertia_scale: 1.0,
        static_scale: 1.0,
        coulomb_scale: 1.0,
        viscous_scale: 1.0,
        gyro_noise_scale: 1.0,
        extra_delay_samples: 0,
    };

    /// The nominal plant with only its mechanics scaled: inertia, breakaway, Coulomb and
    /// viscous friction (the tests' "unknown" gimbals are these).
    pub fn mechanics(inertia: f64, static_friction: f64, coulomb: f64, viscous: f64) -> Self {
        PlantVariant {
            inertia_scale: inertia,
            static_scale: static_friction,
            coulomb_scale: coulomb,
            viscous_scale: viscous,
            ..PlantVariant::NOMINAL
        }
    }

    /// Scale `plant`'s inertia and friction as this variant does (Coulomb kept at most the
    /// breakaway).
    pub fn scale_plant(&self, plant: &mut AxisPlant) {
        let f = &mut plant.friction;
        plant.inertia_kg_m2 *= self.inertia_scale;
        f.static_nm *= self.static_scale;
        f.coulomb_nm = (f.coulomb_nm * self.coulomb_scale).min(f.static_nm);
        f.viscous_nm_s_per_rad *= self.viscous_scale;
    }

    /// `axis` of `cfg` as this variant: its loop (plant, gyro, delay) and its linear model.
    pub fn apply(&self, cfg: &GimbalConfig, axis: GimbalAxis) -> (AxisLoop, LoopModel) {
        let mut l = cfg.axis_loop(axis);
        self.scale_plant(&mut l.plant);
        l.gyro.noise_density_rad_s_sqrt_hz *= self.gyro_noise_scale;
        l.delay_samples += self.extra_delay_samples;
        let mut m = cfg.loop_model(axis);
        m.inertia_kg_m2 = l.plant.inertia_kg_m2;
        m.viscous_nm_s_per_rad = l.plant.friction.viscous_nm_s_per_rad;
        m.delay_samples = l.delay_samples;
        (l, m)
    }
}

/// `n` plants: the nominal one first, then `n − 1` drawn uniformly within `bounds` from `seed`;
/// half of the drawn ones (alternately) with the extra delay.
pub fn variants(bounds: &VariantBounds, n: usize, seed: u64) -> Vec<PlantVariant> {
    let mut rng = crate::streams::rng(seed, crate::streams::ROBUST_VARIANTS);
    let mut out = vec![PlantVariant::NOMINAL];
    let within = |rng: &mut ChaCha8Rng, frac: f64| 1.0 + frac * (2.0 * unit_interval(rng) - 1.0);
    for index in 1..n.max(1) {
        let log_noise = bounds.gyro_noise_min.ln()
            + (bounds.gyro_noise_max.ln() - bounds.gyro_noise_min.ln()) * unit_interval(&mut rng);
        out.push(PlantVariant {
            index,
            inertia_scale: within(&mut rng, bounds.inertia),
            static_scale: within(&mut rng, bounds.static_friction),
            coulomb_scale: within(&mut rng, bounds.coulomb_friction),
            viscous_scale: within(&mut rng, bounds.viscous),
            gyro_noise_scale: log_noise.exp(),
            extra_delay_samples: if index % 2 == 1 {
                bounds.extra_delay_samples
            } else {
                0
            },
        });
    }
    out
}

/// What the set's score is made of.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The largest LOS jitter over the variants.
    WorstCase,
    /// This percentile (0-100) of the variants' LOS jitter.
    Percentile(f64),
}

/// One variant under one design.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VariantOutcome {
    pub variant: usize,
    pub los_rms_urad: f64,
    pub gain_margin_db: f64,
    pub phase_margin_deg: f64,
    pub torque_peak_nm: f64,
}

/// A design over the whole set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetEvaluation {
    pub controller: RateController,
    pub nominal: VariantOutcome,
    /// The variant of the largest LOS jitter.
    pub worst_case: VariantOutcome,
    /// The smallest margins over the set (each from its own variant).
    pub min_gain_margin_db: f64,
    pub min_phase_margin_deg: f64,
    /// Every variant holds the margin limits.
    pub margins_held: bool,
    /// The objective's value, µrad.
    pub objective_urad: f64,
    pub per_variant: Vec<VariantOutcome>,
}

/// The result of [`robust_tune_axis`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobustTuneResult {
    /// The config's design over the set (its margins may not hold on every variant).
    pub before: SetEvaluation,
    pub after: SetEvaluation,
    pub simulated: usize,
    pub rejected: usize,
}

fn margins_of(models: &[LoopModel], c: &RateController) -> Vec<Margins> {
    models.iter().map(|m| m.margins(c)).collect()
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = (p / 100.0).clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (lo, hi) = (rank.floor() as usize, rank.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (rank - lo as f64)
}

/// The evaluator of one axis over one set: base rate and variants fixed.
struct SetEvaluator<'a> {
    cfg: GimbalConfig,
    axis: GimbalAxis,
    base: Vec<f64>,
    loops: Vec<AxisLoop>,
    models: Vec<LoopModel>,
    limits: &'a TuneLimits,
    objective: Objective,
}

impl SetEvaluator<'_> {
    /// Every variant simulated under `c` (on all cores), with its margins.
    fn evaluate(&self, c: RateController) -> Result<SetEvaluation, TuneError> {
        self.evaluate_with(c, margins_of(&self.models, &c))
    }

    /// [`Self::evaluate`] with the variants' margins under `c` already swept.
    fn evaluate_with(
        &self,
        c: RateController,
        margins: Vec<Margins>,
    ) -> Result<SetEvaluation, TuneError> {
        let threads = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(self.loops.len().max(1));
        let chunk = self.loops.len().div_ceil(threads);
        let cfg = &self.cfg;
        let results: Vec<Result<(f64, f64), TuneError>> = std::thread::scope(|scope| {
            let handles: Vec<_> = self
                .loops
                .chunks(chunk.max(1))
                .map(|part| {
                    scope.spawn(move || {
                        part.iter()
                            .map(|l| {
                                let mut l = *l;
                                l.controller = c;
                                let trace = simulate_axis_pointed(
                                    &l,
                                    &self.base,
                                    &cfg.timing(),
                                    cfg.simulation.seed,
                                    crate::streams::gyro_noise(self.axis),
                                    axis_pointing(cfg, self.axis),
                                    cfg.isolator.as_ref(),
                                )?;
                                let s = trace.summary(
                                    cfg.simulation.settle_s,
                                    cfg.simulation.jitter_highpass_hz,
                                )?;
                                Ok((s.los_rms_urad, s.torque_peak_nm))
                            })
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().unwrap_or_else(|_| vec![Err(TuneError::Panicked)]))
                .collect()
        });
        let mut per_variant = Vec::with_capacity(results.len());
        for (i, (r, m)) in results.into_iter().zip(&margins).enumerate() {
            let (los, torque) = r?;
            per_variant.push(VariantOutcome {
                variant: i,
                los_rms_urad: los,
                gain_margin_db: m.gain_margin_db,
                phase_margin_deg: m.phase_margin_deg,
                torque_peak_nm: torque,
            });
        }
        let worst = *per_variant
            .iter()
            .max_by(|a, b| a.los_rms_urad.total_cmp(&b.los_rms_urad))
            .ok_or(TuneError::NoVariants)?;
        let mut los: Vec<f64> = per_variant.iter().map(|v| v.los_rms_urad).collect();
        los.sort_by(f64::total_cmp);
        let objective_urad = match self.objective {
            Objective::WorstCase => worst.los_rms_urad,
            Objective::Percentile(p) => percentile(&los, p),
        };
        let min_gm = margins
            .iter()
            .map(|m| m.gain_margin_db)
            .fold(f64::INFINITY, f64::min);
        let min_pm = margins
            .iter()
            .map(|m| m.phase_margin_deg)
            .fold(f64::INFINITY, f64::min);
        Ok(SetEvaluation {
            controller: c,
            nominal: per_variant[0],
            worst_case: worst,
            min_gain_margin_db: min_gm,
            min_phase_margin_deg: min_pm,
            margins_held: self.hold(&margins),
            objective_urad,
            per_variant,
        })
    }

    fn torque_ok(&self, e: &SetEvaluation) -> bool {
        let limit = self.cfg.axis(self.axis).actuator.torque_limit_nm;
        e.per_variant.iter().all(|v| v.torque_peak_nm < limit)
    }

    /// How far `c` is from holding the margins on every variant: the worst gain-margin
    /// shortfall, dB, plus the worst phase-margin shortfall, in units of 6.67° (so 1 dB and
    /// 6.67° weigh alike); 0 when it holds them.
    fn margin_deficit(&self, c: &RateController) -> f64 {
        margins_of(&self.models, c)
            .iter()
            .map(|m| {
                (self.limits.min_gain_margin_db - m.gain_margin_db).max(0.0)
                    + (self.limits.min_phase_margin_deg - m.phase_margin_deg).max(0.0) / 6.67
            })
            .fold(0.0, f64::max)
    }

    /// A design near `from` that holds the margins on every variant: the same pattern search on
    /// the margin deficit alone (frequency sweeps, no simulation), stopped at the first design
    /// with none; `None` if it finds none.
    fn feasible_start(&self, from: RateController) -> Option<RateController> {
        let best = std::cell::Cell::new((from, self.margin_deficit(&from)));
        let tried = std::cell::Cell::new(0usize);
        let _ = compass_search(
            from,
            self.cfg.loop_rate_hz / 2.0,
            &|| best.get().1 == 0.0 || tried.get() >= 2_000,
            &mut |c| {
                tried.set(tried.get() + 1);
                let d = self.margin_deficit(&c);
                if d < best.get().1 {
                    best.set((c, d));
                    return Ok(true);
                }
                Ok(false)
            },
        );
        let (c, d) = best.get();
        (d == 0.0).then_some(c)
    }

    /// Every variant's margins at least the limits.
    fn hold(&self, margins: &[Margins]) -> bool {
        margins.iter().all(|m| {
            m.gain_margin_db >= self.limits.min_gain_margin_db
                && m.phase_margin_deg >= self.limits.min_phase_margin_deg
        })
    }
}

fn evaluator<'a>(
    config: &GimbalConfig,
    profile: &DisturbanceProfile,
    axis: GimbalAxis,
    limits: &'a TuneLimits,
    set: &[PlantVariant],
    objective: Objective,
) -> Result<SetEvaluator<'a>, TuneError> {
    if set.is_empty() {
        return Err(TuneError::NoVariants);
    }
    let mut cfg = config.clone();
    cfg.simulation.duration_s = limits.evaluation_s + cfg.simulation.settle_s;
    let base = base_rate(&cfg, profile, axis)?;
    let (loops, models) = set.iter().map(|v| v.apply(&cfg, axis)).unzip();
    Ok(SetEvaluator {
        cfg,
        axis,
        base,
        loops,
        models,
        limits,
        objective,
    })
}

/// `controller` on `axis` over the set, as [`robust_tune_axis`] scores it (for a table of
/// designs over the same variants).
pub fn evaluate_over_set(
    config: &GimbalConfig,
    profile: &DisturbanceProfile,
    axis: GimbalAxis,
    controller: RateController,
    limits: &TuneLimits,
    set: &[PlantVariant],
    objective: Objective,
) -> Result<SetEvaluation, TuneError> {
    evaluator(config, profile, axis, limits, set, objective)?.evaluate(controller)
}

/// Search the design of `axis` that minimises `objective` over `set` with the margins held on
/// every variant and the torque under the limit on every one. A configured design that does
/// not hold the margins on the whole set is first detuned (its gain ×0.8 at a time, at most 30
/// times) to a start that does.
pub fn robust_tune_axis(
    config: &GimbalConfig,
    profile: &DisturbanceProfile,
    axis: GimbalAxis,
    limits: &TuneLimits,
    set: &[PlantVariant],
    objective: Objective,
) -> Result<RobustTuneResult, TuneError> {
    let ev = evaluator(config, profile, axis, limits, set, objective)?;
    let configured = config.axis(axis).controller;
    let before = ev.evaluate(configured)?;
    let start = if before.margins_held {
        configured
    } else {
        ev.feasible_start(configured).ok_or_else(|| {
            let m = ev.models[0].margins(&configured);
            TuneError::InfeasibleStart {
                axis: axis.name(),
                gm: m.gain_margin_db,
                pm: m.phase_margin_deg,
                torque: before.nominal.torque_peak_nm,
            }
        })?
    };
    let first = ev.evaluate(start)?;
    if !ev.torque_ok(&first) {
        return Err(TuneError::InfeasibleStart {
            axis: axis.name(),
            gm: first.min_gain_margin_db,
            pm: first.min_phase_margin_deg,
            torque: first.worst_case.torque_peak_nm,
        });
    }
    let (simulated, rejected) = (std::cell::Cell::new(1usize), std::cell::Cell::new(0usize));
    let mut best = first;
    compass_search(
        start,
        ev.cfg.loop_rate_hz / 2.0,
        &|| simulated.get() + rejected.get() >= limits.max_evaluations,
        &mut |c| {
            // The sweeps first: a candidate that loses a margin is not simulated.
            let margins = margins_of(&ev.models, &c);
            if !ev.hold(&margins) {
                rejected.set(rejected.get() + 1);
                return Ok(false);
            }
            simulated.set(simulated.get() + 1);
            let e = ev.evaluate_with(c, margins)?;
            if ev.torque_ok(&e) && e.objective_urad < best.objective_urad {
                best = e;
                return Ok(true);
            }
            Ok(false)
        },
    )?;
    Ok(RobustTuneResult {
        before,
        after: best,
        simulated: simulated.get(),
        rejected: rejected.get(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> GimbalConfig {
        let mut cfg =
            GimbalConfig::from_yaml(include_str!("../../../launch_configs/paper.yaml")).unwrap();
        cfg.simulation.settle_s = 1.0;
        cfg
    }

    #[test]
    fn the_set_is_seeded_and_within_its_bounds() {
        let b = VariantBounds::default();
        let set = variants(&b, 32, 7);
        assert_eq!(set, variants(&b, 32, 7));
        assert_ne!(set, variants(&b, 32, 8));
        assert_eq!(set[0], PlantVariant::NOMINAL);
        assert_eq!(
            set.iter().filter(|v| v.extra_delay_samples == 1).count(),
            16
        );
        for v in &set {
            assert!((0.8..=1.2).contains(&v.inertia_scale), "{v:?}");
            assert!((0.5..=1.5).contains(&v.static_scale), "{v:?}");
            assert!((0.5..=1.5).contains(&v.viscous_scale), "{v:?}");
            assert!((0.5..=2.0).contains(&v.gyro_noise_scale), "{v:?}");
        }
        // Coulomb never above breakaway in the applied plant.
        let cfg = paper();
        for v in &set {
            let (l, m) = v.apply(&cfg, GimbalAxis::Pan);
            assert!(l.plant.friction.coulomb_nm <= l.plant.friction.static_nm);
            assert_eq!(m.delay_samples, cfg.delay_samples + v.extra_delay_samples);
        }
    }

    #[test]
    fn the_bounds_come_from_the_config_file_and_are_checked() {
        let text = include_str!("../../../launch_configs/paper.yaml").to_string()
            + "robust_tuning:\n  inertia: 0.1\n  static_friction: 0.2\n  coulomb_friction: 0.3\n  \
               viscous: 0.4\n  gyro_noise_min: 0.9\n  gyro_noise_max: 1.1\n  extra_delay_samples: 2\n";
        let cfg = GimbalConfig::from_yaml(&text).unwrap();
        let b = cfg.robust_tuning.unwrap();
        assert_eq!((b.inertia, b.extra_delay_samples), (0.1, 2));
        for v in variants(&b, 16, 5) {
            assert!((0.9..=1.1).contains(&v.inertia_scale), "{v:?}");
            assert!((0.9..=1.1).contains(&v.gyro_noise_scale), "{v:?}");
            assert!([0, 2].contains(&v.extra_delay_samples));
        }
        // Written back as read; a fraction beyond 0.95 is refused naming the field.
        assert_eq!(GimbalConfig::from_yaml(&cfg.to_yaml()).unwrap(), cfg);
        let bad = text.replace("inertia: 0.1", "inertia: 1.5");
        let e = GimbalConfig::from_yaml(&bad).unwrap_err().to_string();
        assert!(e.contains("robust_tuning.inertia"), "{e}");
    }

    #[test]
    fn robust_gains_hold_the_margins_on_every_variant_and_lower_the_worst_case() {
        let cfg = paper();
        let limits = TuneLimits {
            evaluation_s: 2.0,
            max_evaluations: 40,
            ..TuneLimits::default()
        };
        let set = variants(&VariantBounds::default(), 8, 1);
        let profile = crate::paper::paper_profile();
        let r = robust_tune_axis(
            &cfg,
            &profile,
            GimbalAxis::Tilt,
            &limits,
            &set,
            Objective::WorstCase,
        )
        .unwrap();
        assert!(r.after.margins_held, "{:?}", r.after);
        for v in &r.after.per_variant {
            assert!(
                v.gain_margin_db >= 6.0 && v.phase_margin_deg >= 40.0,
                "{v:?}"
            );
            assert!(v.torque_peak_nm < cfg.tilt.actuator.torque_limit_nm);
        }
        // Better than the start it searched from (the configured design, or its detuned form
        // where the configured one does not hold the margins on every variant).
        if r.before.margins_held {
            assert!(r.after.objective_urad <= r.before.objective_urad, "{r:?}");
        }
        assert!(r.simulated + r.rejected <= 40 + 1);
        // Deterministic.
        let again = robust_tune_axis(
            &cfg,
            &profile,
            GimbalAxis::Tilt,
            &limits,
            &set,
            Objective::WorstCase,
        )
        .unwrap();
        assert_eq!(r, again);
        // The worst case is one of the set's, and the objective is it.
        assert_eq!(r.after.objective_urad, r.after.worst_case.los_rms_urad);
        assert!(
            r.after
                .per_variant
                .iter()
                .all(|v| v.los_rms_urad <= r.after.worst_case.los_rms_urad)
        );
    }
}
