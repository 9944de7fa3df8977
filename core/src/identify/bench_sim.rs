//! The bench experiment run on a simulated axis, period by period as the `gimbal_plant` node
//! steps it in lockstep: what `identify --live` does over DDS, in process. Its tests are the
//! sequencer's and the fit's against plants whose parameters they hide.

use super::sequencer::{Abort, Command, ExperimentSettings, Sample, Sequencer};

/// A bench experiment run on a simulated axis: what was sampled, and how it ended.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulatedRun {
    pub samples: Vec<Sample>,
    pub aborted: Option<Abort>,
    /// The torque applied in the last period simulated, N·m (zero once the experiment ended).
    pub final_torque_nm: f64,
}

/// Runs `settings` on the axis `axis` with its base at rest, period by period as the
/// `gimbal_plant` node steps it in lockstep (the gyro, its noise from `seed` and `stream`, the
/// command's delay), then one more period at zero torque.
pub fn run_on_simulated_axis(
    axis: &crate::simulate::AxisLoop,
    timing: &crate::simulate::SimTiming,
    seed: u64,
    stream: u64,
    settings: ExperimentSettings,
) -> Result<SimulatedRun, String> {
    let mut sim = crate::simulate::AxisSim::new(axis, timing, 0.0, seed, stream)
        .map_err(|e| e.to_string())?;
    let mut seq = Sequencer::new(settings).map_err(|e| e.to_string())?;
    let at_rest = vec![0.0; sim.sub_steps() + 1];
    let longest = seq.longest_periods();
    let mut final_torque = 0.0;
    for _ in 0..longest {
        let gyro = sim.sample_gyro();
        let joint = sim.state().angle_rad - sim.base_angle_rad();
        match seq.step(gyro, joint) {
            Command::Torque(t) => final_torque = sim.advance(t, &at_rest),
            Command::Done | Command::Aborted(_) => break,
        }
    }
    // The command after the end (and the delayed one before it) at zero.
    for _ in 0..=axis.delay_samples {
        sim.sample_gyro();
        final_torque = sim.advance(0.0, &at_rest);
    }
    if !seq.is_finished() {
        return Err(format!(
            "the experiment did not end within {longest} periods"
        ));
    }
    let aborted = seq.abort_reason().cloned();
    Ok(SimulatedRun {
        samples: seq.into_samples(),
        aborted,
        final_torque_nm: final_torque,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gimbal_config::{GimbalAxis, GimbalConfig};
    use crate::identify::fit_bench_experiment;
    use crate::identify::sequencer::BenchPlan;
    use crate::streams;
    use crate::tune::robust::PlantVariant;

    fn paper() -> GimbalConfig {
        GimbalConfig::from_yaml(include_str!("../../../launch_configs/paper.yaml")).unwrap()
    }

    /// `cfg`'s `axis` with inertia and friction scaled: the hidden plant.
    fn hidden(
        cfg: &GimbalConfig,
        axis: GimbalAxis,
        j: f64,
        fs: f64,
        fc: f64,
        c: f64,
    ) -> crate::simulate::AxisLoop {
        let mut l = cfg.axis_loop(axis);
        PlantVariant::mechanics(j, fs, fc, c).scale_plant(&mut l.plant);
        l
    }

    #[test]
    fn hidden_plants_are_identified_within_the_tolerances() {
        let cfg = paper();
        // (inertia, static, Coulomb, viscous) multipliers of the nominal paper axis.
        let cases = [
            (1.0, 1.0, 1.0, 1.0),
            (1.4, 1.3, 0.7, 1.6),
            (0.7, 0.8, 0.5, 2.5),
            (1.8, 1.6, 1.2, 0.8),
        ];
        // The gyro's noise density multiplier of each case.
        let noise = [1.0, 0.5, 2.0, 1.5];
        for axis in GimbalAxis::ALL {
            let nominal = cfg.axis(axis);
            for (n, &(j, fs, fc, c)) in cases.iter().enumerate() {
                let mut truth = hidden(&cfg, axis, j, fs, fc, c);
                truth.gyro.noise_density_rad_s_sqrt_hz *= noise[n];
                assert!(
                    truth.gyro.noise_density_rad_s_sqrt_hz > 0.0,
                    "gyro noise on"
                );
                let settings = ExperimentSettings::for_nominal(nominal, cfg.loop_rate_hz);
                let run = run_on_simulated_axis(
                    &truth,
                    &cfg.timing(),
                    7 + n as u64,
                    streams::gyro_noise(axis),
                    settings,
                )
                .unwrap();
                assert_eq!(run.aborted, None, "{axis:?} case {n}");
                assert_eq!(run.final_torque_nm, 0.0);
                let fit = fit_bench_experiment(&run.samples, cfg.loop_rate_hz).unwrap();
                let p = truth.plant;
                let err = |got: f64, want: f64| (got / want - 1.0).abs();
                let report = format!("{axis:?} case {n}: {fit:#?}\ntruth {p:?}");
                let density = truth.gyro.noise_density_rad_s_sqrt_hz;
                println!(
                    "{axis:?} case {n}: error J {:+.2}% Fs {:+.2}% Fc {:+.2}% c {:+.2}% gyro noise {:+.2}% ({:.1} s, spread {:.3})",
                    100.0 * (fit.inertia_kg_m2 / p.inertia_kg_m2 - 1.0),
                    100.0 * (fit.static_nm / p.friction.static_nm - 1.0),
                    100.0 * (fit.coulomb_nm / p.friction.coulomb_nm - 1.0),
                    100.0 * (fit.viscous_nm_s_per_rad / p.friction.viscous_nm_s_per_rad - 1.0),
                    100.0 * (fit.gyro_noise_density_rad_s_sqrt_hz / density - 1.0),
                    fit.fit.durations_s.total_s,
                    fit.fit.inertia_spread
                );
                assert!(
                    err(fit.gyro_noise_density_rad_s_sqrt_hz, density) < 0.10,
                    "gyro noise {report}"
                );
                assert!(
                    err(fit.inertia_kg_m2, p.inertia_kg_m2) < 0.05,
                    "inertia {report}"
                );
                assert!(
                    err(fit.static_nm, p.friction.static_nm) < 0.10,
                    "static {report}"
                );
                assert!(
                    err(fit.coulomb_nm, p.friction.coulomb_nm) < 0.10,
                    "Coulomb {report}"
                );
                assert!(
                    err(fit.viscous_nm_s_per_rad, p.friction.viscous_nm_s_per_rad) < 0.15,
                    "viscous {report}"
                );
            }
        }
    }

    #[test]
    fn far_less_friction_than_expected_trips_the_rate_limit_and_leaves_zero_torque() {
        let cfg = paper();
        let mut settings =
            ExperimentSettings::for_nominal(cfg.axis(GimbalAxis::Pan), cfg.loop_rate_hz);
        settings.limits.max_rate_rad_s = 3.0;
        // As expected: no abort.
        let nominal = cfg.axis_loop(GimbalAxis::Pan);
        let run = run_on_simulated_axis(&nominal, &cfg.timing(), 1, 16, settings.clone()).unwrap();
        assert_eq!(run.aborted, None);
        // A light payload on slick bearings: the sines sized for the nominal plant drive it
        // past 3 rad/s.
        let slick = hidden(&cfg, GimbalAxis::Pan, 0.15, 0.05, 0.05, 0.05);
        let run = run_on_simulated_axis(&slick, &cfg.timing(), 1, 16, settings).unwrap();
        match &run.aborted {
            Some(Abort::Rate {
                rate_rad_s,
                limit_rad_s,
                ..
            }) => {
                assert!(rate_rad_s.abs() > *limit_rad_s);
            }
            other => panic!("expected the rate limit to trip, got {other:?}"),
        }
        assert_eq!(run.final_torque_nm, 0.0);
        assert_eq!(run.samples.last().map(|s| s.torque_nm), Some(0.0));
    }

    #[test]
    fn the_joint_angle_limit_and_bad_inputs_abort() {
        let cfg = paper();
        let nominal = cfg.axis(GimbalAxis::Tilt);
        // A plan whose holds would run into the angle limit is refused before it starts.
        let short_travel = BenchPlan {
            max_angle_rad: 0.2,
            ..BenchPlan::default()
        };
        match Sequencer::new(ExperimentSettings::planned(
            nominal,
            cfg.loop_rate_hz,
            &short_travel,
        )) {
            Err(Abort::Settings(why)) => assert!(why.contains("travel 0.800 rad"), "{why}"),
            other => panic!("expected the plan refused, got {:?}", other.err()),
        }
        // Slower holds fit within 0.1 rad, and the nominal plant stays inside it...
        let plan = BenchPlan {
            max_angle_rad: 0.1,
            hold_max_rate_rad_s: 0.2,
            max_rate_rad_s: 50.0,
            ..BenchPlan::default()
        };
        let settings = ExperimentSettings::planned(nominal, cfg.loop_rate_hz, &plan);
        let tilt = cfg.axis_loop(GimbalAxis::Tilt);
        let run = run_on_simulated_axis(&tilt, &cfg.timing(), 3, 17, settings.clone()).unwrap();
        assert_eq!(run.aborted, None);
        // ...but a light, slick one swings further in the sine tests: the angle limit trips.
        let slick = hidden(&cfg, GimbalAxis::Tilt, 0.2, 0.1, 0.1, 0.1);
        let run = run_on_simulated_axis(&slick, &cfg.timing(), 3, 17, settings.clone()).unwrap();
        assert!(
            matches!(run.aborted, Some(Abort::Angle { .. })),
            "{:?}",
            run.aborted
        );
        assert_eq!(run.final_torque_nm, 0.0);
        let mut seq = Sequencer::new(settings).unwrap();
        assert!(matches!(
            seq.step(f64::NAN, 0.0),
            Command::Aborted(Abort::NotFinite(_))
        ));
        assert!(
            matches!(seq.step(0.0, 0.0), Command::Aborted(_)),
            "stays aborted"
        );
        let mut bad = ExperimentSettings::for_nominal(cfg.axis(GimbalAxis::Tilt), cfg.loop_rate_hz);
        bad.hold_s = 0.0;
        assert!(Sequencer::new(bad).is_err());
    }
}
