//! Simulated seconds per wall second of the two-axis loop (1 kHz control, 10 kHz plant), the
//! disturbance synthesis timed apart, best of REPEATS runs.
//! `sim_speed [CONFIG] [DURATION_S] [REPEATS]` prints one JSON object.
use std::time::Instant;

use eots_core::gimbal_config::{GimbalAxis, GimbalConfig};
use eots_core::simulate::simulate_axis;
use eots_core::stabilization::base_rate;

fn fail(msg: String) -> ! {
    eprintln!("sim_speed: error: {msg}");
    std::process::exit(2)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or_else(|| "launch_configs/paper.yaml".into());
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| fail(format!("{path}: {e}")));
    let mut cfg = GimbalConfig::from_yaml(&text).unwrap_or_else(|e| fail(format!("{path}: {e}")));
    if let Some(d) = args.next() {
        cfg.simulation.duration_s = d
            .parse()
            .unwrap_or_else(|_| fail(format!("bad duration {d}")));
    }
    let repeats: usize = match args.next() {
        Some(r) => r
            .parse()
            .ok()
            .filter(|&r| r > 0)
            .unwrap_or_else(|| fail(format!("bad repeat count {r}"))),
        None => 1,
    };
    let profile = eots_core::paper::paper_profile();
    let (mut synth_s, mut sim_s) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..repeats {
        let t = Instant::now();
        let bases: Vec<Vec<f64>> = GimbalAxis::ALL
            .iter()
            .map(|&a| base_rate(&cfg, &profile, a).unwrap_or_else(|e| fail(e.to_string())))
            .collect();
        synth_s = synth_s.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        for (&axis, base) in GimbalAxis::ALL.iter().zip(&bases) {
            simulate_axis(
                &cfg.axis_loop(axis),
                base,
                &cfg.timing(),
                cfg.simulation.seed,
                16,
            )
            .unwrap_or_else(|e| fail(e.to_string()));
        }
        sim_s = sim_s.min(t.elapsed().as_secs_f64());
    }
    let d = cfg.simulation.duration_s;
    println!(
        "{{\"duration_s\": {d}, \"repeats\": {repeats}, \"synthesis_s\": {synth_s}, \"loop_s\": {sim_s}, \"loop_realtime_factor\": {}, \"with_synthesis_realtime_factor\": {}}}",
        d / sim_s,
        d / (sim_s + synth_s)
    );
}
