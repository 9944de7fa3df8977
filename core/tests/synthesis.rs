//! Properties of the synthesized standardized disturbance on the paper profile.

use eots_core::paper::paper_profile;
use eots_core::profile::BandPower;
use eots_core::psd::{Detrend, Welch, WelchConfig, Window};
use eots_core::series::BodyAxis;
use eots_core::stats::{rms, signal_stats};
use eots_core::synth::{SynthMethod, synthesize};

#[test]
fn random_phase_welch_psd_follows_the_profile_within_1_5_db_above_1_hz() {
    let profile = paper_profile();
    let rate_hz = 1000.0;
    for axis in BodyAxis::ALL {
        let bands = &profile.axes.get(axis).bands;
        let s = synthesize(
            bands,
            600.0,
            rate_hz,
            11,
            axis.index() as u64,
            SynthMethod::RandomPhase,
        )
        .unwrap();
        // 20 s Hann segments (0.05 Hz bins: at least 5 bins in every band above 1 Hz).
        let welch = Welch::new(WelchConfig {
            segment_len: 20_000,
            overlap_len: 10_000,
            window: Window::Hann,
            detrend: Detrend::None,
        })
        .unwrap();
        let psd = welch.psd(&s.samples, rate_hz).unwrap();
        for b in bands.iter().filter(|b| b.lower_hz >= 1.0) {
            let measured = psd.integrate(b.lower_hz, b.selected_hz) / b.bandwidth_hz;
            let db = 10.0 * (measured / b.averaged_power).log10();
            assert!(
                db.abs() <= 1.5,
                "{axis:?} band {:.2}-{:.2} Hz: {db:+.2} dB",
                b.lower_hz,
                b.selected_hz
            );
        }
        let target = bands.iter().map(BandPower::mean_square).sum::<f64>().sqrt();
        assert!((rms(&s.samples) - target).abs() < 0.01 * target);
        // Many lines with random phases: close to Gaussian, unlike 25 sines.
        let k = signal_stats(&s.samples).kurtosis;
        assert!((k - 3.0).abs() < 0.3, "kurtosis {k}");
    }
}

#[test]
fn eq3_signal_rms_matches_the_profile_over_a_long_run() {
    let profile = paper_profile();
    for axis in BodyAxis::ALL {
        let bands = &profile.axes.get(axis).bands;
        let s = synthesize(
            bands,
            400.0,
            1000.0,
            5,
            axis.index() as u64,
            SynthMethod::Sines,
        )
        .unwrap();
        let target = profile.axes.get(axis).raw_rms_rad_s;
        let got = rms(&s.samples);
        assert!(
            (got - target).abs() < 0.01 * target,
            "{axis:?}: {got} vs {target}"
        );
    }
}
