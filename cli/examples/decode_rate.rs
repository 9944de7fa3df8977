//! Imu decoding rate of the flight-log reader: `decode_rate BAG [REPEATS]`.
//!
//! Reads the bag's Imu topic through `eots_io::read_flight_log` (the path `eots standardize`
//! takes) and prints `{"messages": …, "seconds": …, "messages_per_s": …}` for the best run.

use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next().map(PathBuf::from) else {
        eprintln!("decode_rate: error: usage: decode_rate BAG [REPEATS]");
        std::process::exit(2);
    };
    let repeats: usize = args.next().and_then(|r| r.parse().ok()).unwrap_or(3);
    let mut best = f64::INFINITY;
    let mut messages = 0;
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        match eots_io::read_flight_log(&path, &Default::default(), &mut |_, _| {}) {
            Ok(log) => messages = log.series.len(),
            Err(e) => {
                eprintln!("decode_rate: error: {e}");
                std::process::exit(2);
            }
        }
        best = best.min(start.elapsed().as_secs_f64());
    }
    println!(
        "{{\"messages\": {messages}, \"seconds\": {best}, \"messages_per_s\": {}}}",
        messages as f64 / best
    );
}
