//! Welch PSD of a raw little-endian f64 file, for comparison with `scipy.signal.welch`.
//!
//! ```text
//! cargo run --release -p eots-core --example welch_file -- IN.f64 FS NPERSEG NOVERLAP WINDOW DETREND OUT.f64
//! ```
//! WINDOW: boxcar|hann|hamming|blackman, DETREND: none|constant. Writes the one-sided density
//! (bins 0..=NPERSEG/2) to OUT.f64 and prints `{"seconds": …, "warm_seconds": …, "segments": …}`:
//! the time of the PSD computation alone (file I/O excluded), as scipy's is timed in the bench
//! script, of the process's first call and of the same call again (warm: FFT plans and
//! allocations made).

use std::time::Instant;

use eots_core::psd::{Detrend, Welch, WelchConfig, Window};

fn fail(msg: &str) -> ! {
    eprintln!("welch_file: error: {msg}");
    std::process::exit(2)
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 8 {
        fail("usage: welch_file IN.f64 FS NPERSEG NOVERLAP WINDOW DETREND OUT.f64");
    }
    let bytes = std::fs::read(&a[1]).unwrap_or_else(|e| fail(&format!("{}: {e}", a[1])));
    if !bytes.len().is_multiple_of(8) {
        fail(&format!("{}: length is not a multiple of 8 bytes", a[1]));
    }
    let x: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect();
    let num = |s: &str| {
        s.parse::<f64>()
            .unwrap_or_else(|_| fail(&format!("not a number: {s}")))
    };
    let fs = num(&a[2]);
    let window = match a[5].as_str() {
        "boxcar" => Window::Boxcar,
        "hann" => Window::Hann,
        "hamming" => Window::Hamming,
        "blackman" => Window::Blackman,
        w => fail(&format!("unknown window {w}")),
    };
    let detrend = match a[6].as_str() {
        "none" => Detrend::None,
        "constant" => Detrend::Constant,
        d => fail(&format!("unknown detrend {d}")),
    };
    let welch = Welch::new(WelchConfig {
        segment_len: num(&a[3]) as usize,
        overlap_len: num(&a[4]) as usize,
        window,
        detrend,
    })
    .unwrap_or_else(|e| fail(&e.to_string()));
    let start = Instant::now();
    let psd = welch.psd(&x, fs).unwrap_or_else(|e| fail(&e.to_string()));
    let seconds = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let again = welch.psd(&x, fs).unwrap_or_else(|e| fail(&e.to_string()));
    let warm_seconds = start.elapsed().as_secs_f64();
    assert_eq!(again.density, psd.density, "the same call, the same bits");
    let out: Vec<u8> = psd.density.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&a[7], out).unwrap_or_else(|e| fail(&format!("{}: {e}", a[7])));
    println!(
        "{{\"seconds\": {seconds}, \"warm_seconds\": {warm_seconds}, \"segments\": {}}}",
        psd.segments
    );
}
