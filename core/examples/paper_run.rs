//! Run launch_configs/paper.yaml once and print LOS statistics and margins per axis.
//! `cargo run --release -p eots-core --example paper_run`
use eots_core::gimbal_config::GimbalConfig;
fn main() {
    let text = std::fs::read_to_string("launch_configs/paper.yaml").unwrap_or_else(|e| {
        eprintln!("paper_run: launch_configs/paper.yaml: {e}");
        std::process::exit(2)
    });
    let cfg = GimbalConfig::from_yaml(&text).unwrap_or_else(|e| {
        eprintln!("paper_run: {e}");
        std::process::exit(2)
    });
    let profile = eots_core::paper::paper_profile();
    let t = std::time::Instant::now();
    let runs = eots_core::stabilization::run(&cfg, &profile).unwrap_or_else(|e| {
        eprintln!("paper_run: {e}");
        std::process::exit(2)
    });
    println!(
        "{:.1} s simulated in {:.2} s",
        cfg.simulation.duration_s,
        t.elapsed().as_secs_f64()
    );
    for r in runs {
        println!("{:?}: {:?}\n   {:?}", r.axis, r.summary, r.margins);
    }
}
