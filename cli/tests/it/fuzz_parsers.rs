//! Seeded mutation fuzzing of the parsers behind `eots` and the nodes that take more than one
//! file's bytes (bag directories, recovery) or text (profiles, gimbal configs, node parameters,
//! ROS arguments, launch configs): no input may panic, hang or give an error that is not one
//! line. The single-file readers (MCAP, sqlite3, ULog, CSV) are property-tested over bytes in
//! memory instead, in `io/tests/it/in_memory.rs`.
//!
//! Each parser gets valid seed inputs (written here with `eots_io` and the test helpers, plus the
//! real third-party files of `../shared/data` when present), mutated at random: bit flips, byte
//! and integer overwrites, truncation, insertion, deletion, chunk duplication, splicing of two
//! inputs, and for text formats numeric tokens replaced by NaN/inf/1e308/-0/huge integers and
//! lines deleted, duplicated or swapped. Everything runs in-process inside `catch_unwind`, except
//! the launch config, which goes through `eots launch --check` (a process per input, so fewer).
//!
//! ```sh
//! cargo test -p eots-cli --test fuzz_parsers -- --nocapture       # the default, well under 60 s
//! EOTS_FUZZ_INPUTS=100000 cargo test --release -p eots-cli --test fuzz_parsers -- --nocapture
//! EOTS_FUZZ_SECONDS=240 cargo test --release -p eots-cli --test fuzz_parsers -- --nocapture
//! ```
//!
//! `EOTS_FUZZ_INPUTS` is the number of inputs per parser, `EOTS_FUZZ_SECONDS` a time budget per
//! parser instead (inputs unbounded), `EOTS_FUZZ_SEED` shifts every parser's fixed seed. Each
//! parser prints its inputs, refusals, acceptances and duration. An input that panics, hangs
//! (`EOTS_FUZZ_HANG_S`, default 120 s: then the process aborts) or gives a multi-line error is
//! saved under `/tmp/fuzz-findings/` and fails the test. Inputs slower than `EOTS_FUZZ_SLOW_S`
//! (default 5 s) are saved under `/tmp/fuzz-findings/slow/` and listed. Panics of a third-party
//! parser that `eots_io` catches at its boundary (for the user an error, exit 2) are counted and
//! saved under `/tmp/fuzz-findings/caught/`, not failed.

use crate::common;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::inputs::{
    gyro, imu, metadata_yaml, stamp_ns, write_imu_mcap, write_split_bag, write_wrong_type_mcap,
};
use eots_io::{ChunkCompression, ReadErrorKind, ReadOptions, StampSource};
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::{RosMessage, encode_cdr};
use eots_testkit::{scratch_dir, shared_file, workspace_root};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

const FINDINGS: &str = "/tmp/fuzz-findings";

// --- mutation ---------------------------------------------------------------------------------

/// Replacements for a numeric token of a text format.
const NUMBERS: &[&str] = &[
    "NaN",
    "nan",
    ".nan",
    "inf",
    "-inf",
    ".inf",
    "-.inf",
    "1e308",
    "1e309",
    "-1e308",
    "1e300",
    "1e-320",
    "-0",
    "-0.0",
    "0",
    "-1",
    "4294967296",
    "65536",
    "18446744073709551616",
    "9223372036854775808",
    "-9223372036854775809",
    "99999999999999999999999999999",
    "0x7fffffff",
    "1e9",
];

/// Bytes that mean something to one of the formats.
const BYTES: &[u8] = &[
    0, 0xff, 0x7f, 0x80, b'\n', b':', b'-', b' ', b'"', b'[', b'{', b',', b'#',
];

const INTEGERS: &[u64] = &[
    0,
    1,
    2,
    0x7f,
    0xff,
    0x7fff,
    0xffff,
    0x7fff_ffff,
    0xffff_ffff,
    0x7fff_ffff_ffff_ffff,
    u64::MAX,
];

fn below(rng: &mut ChaCha8Rng, n: usize) -> usize {
    if n == 0 { 0 } else { rng.random_range(0..n) }
}

/// Byte ranges of the numbers in `text` (digits with sign, point, exponent).
fn numeric_tokens(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let starts = text[i].is_ascii_digit()
            || ((text[i] == b'-' || text[i] == b'.')
                && text.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && (i == 0 || !text[i - 1].is_ascii_alphanumeric()) {
            let start = i;
            i += 1;
            while i < text.len()
                && (text[i].is_ascii_digit()
                    || matches!(text[i], b'.' | b'e' | b'E')
                    || (matches!(text[i], b'-' | b'+') && matches!(text[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
            out.push((start, i));
        } else {
            i += 1;
        }
    }
    out
}

fn line_starts(text: &[u8]) -> Vec<usize> {
    let mut starts = vec![0];
    starts.extend(
        text.iter()
            .enumerate()
            .filter(|(_, b)| **b == b'\n')
            .map(|(i, _)| i + 1)
            .filter(|&i| i < text.len()),
    );
    starts
}

/// One to four stacked mutations of `input`; `pool` holds the inputs to splice with.
fn mutate(
    rng: &mut ChaCha8Rng,
    input: &[u8],
    pool: &[Vec<u8>],
    text: bool,
    max_len: usize,
) -> Vec<u8> {
    let mut out = input.to_vec();
    for _ in 0..rng.random_range(1..=4) {
        let kinds = if text { 11 } else { 9 };
        match rng.random_range(0..kinds) {
            0 if !out.is_empty() => {
                let i = below(rng, out.len());
                out[i] ^= 1 << rng.random_range(0..8);
            }
            1 if !out.is_empty() => {
                let i = below(rng, out.len());
                out[i] = if rng.random_bool(0.5) {
                    BYTES[below(rng, BYTES.len())]
                } else {
                    rng.random()
                };
            }
            2 => {
                let at = below(rng, out.len() + 1);
                out.truncate(at);
            }
            3 => {
                let at = below(rng, out.len() + 1);
                let n = rng.random_range(1..=64);
                let bytes: Vec<u8> = (0..n)
                    .map(|_| {
                        if text {
                            BYTES[below(rng, BYTES.len())]
                        } else {
                            rng.random()
                        }
                    })
                    .collect();
                out.splice(at..at, bytes);
            }
            4 if !out.is_empty() => {
                // Duplicate a chunk somewhere else.
                let a = below(rng, out.len());
                let len = 1 + below(rng, (out.len() - a).min(4096));
                let chunk = out[a..a + len].to_vec();
                let at = below(rng, out.len() + 1);
                out.splice(at..at, chunk);
            }
            5 if !pool.is_empty() => {
                // Splice: our head, another input's tail.
                let other = &pool[below(rng, pool.len())];
                let a = below(rng, out.len() + 1);
                let b = below(rng, other.len() + 1);
                out.truncate(a);
                out.extend_from_slice(&other[b..]);
            }
            6 if out.len() >= 8 => {
                // An integer field overwritten with an edge value, little- or big-endian.
                let width = [2usize, 4, 8][below(rng, 3)];
                let at = below(rng, out.len() - width + 1);
                let v = INTEGERS[below(rng, INTEGERS.len())];
                let bytes = if rng.random_bool(0.8) {
                    v.to_le_bytes()
                } else {
                    v.to_be_bytes()
                };
                out[at..at + width].copy_from_slice(&bytes[..width]);
            }
            7 if !out.is_empty() => {
                let a = below(rng, out.len());
                let len = 1 + below(rng, (out.len() - a).min(256));
                out.drain(a..a + len);
            }
            8 if !out.is_empty() => {
                // Many bit flips in a window (a damaged sector).
                let a = below(rng, out.len());
                for i in a..(a + 32).min(out.len()) {
                    if rng.random_bool(0.3) {
                        out[i] ^= rng.random::<u8>();
                    }
                }
            }
            9 => {
                let tokens = numeric_tokens(&out);
                if !tokens.is_empty() {
                    let (a, b) = tokens[below(rng, tokens.len())];
                    let new = NUMBERS[below(rng, NUMBERS.len())].as_bytes().to_vec();
                    out.splice(a..b, new);
                }
            }
            10 => {
                let starts = line_starts(&out);
                let pick = |rng: &mut ChaCha8Rng| {
                    let k = below(rng, starts.len());
                    let end = starts.get(k + 1).copied().unwrap_or(out.len());
                    (starts[k], end)
                };
                let (a, b) = pick(rng);
                match rng.random_range(0..3) {
                    0 => {
                        out.drain(a..b);
                    }
                    1 => {
                        let line = out[a..b].to_vec();
                        out.splice(a..a, line);
                    }
                    _ => {
                        let (c, d) = pick(rng);
                        if b <= c {
                            let first = out[a..b].to_vec();
                            let second = out[c..d].to_vec();
                            out.splice(c..d, first);
                            out.splice(a..b, second);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    out.truncate(max_len);
    out
}

// --- the harness ------------------------------------------------------------------------------

/// What a parser made of one input.
enum Outcome {
    Accepted,
    /// The error as the user sees it.
    Refused(String),
    /// A third-party parser panicked and `eots_io` turned it into this error.
    CaughtPanic(String),
    /// An error that spans lines only because it quotes part of the input holding a line break
    /// (an argument or file name): reported as its own kind of finding.
    RefusedEchoingInput(String),
}

/// How many inputs, or for how long.
enum Budget {
    Inputs(u64),
    Seconds(f64),
}

fn budget(default_inputs: u64) -> Budget {
    let env = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
    if let Some(s) = env("EOTS_FUZZ_SECONDS") {
        return Budget::Seconds(s.parse().expect("EOTS_FUZZ_SECONDS is a number of seconds"));
    }
    match env("EOTS_FUZZ_INPUTS") {
        Some(n) => Budget::Inputs(n.parse().expect("EOTS_FUZZ_INPUTS is a count")),
        None => Budget::Inputs(default_inputs),
    }
}

fn save(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    std::fs::create_dir_all(dir).expect("create the findings folder");
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("save a reproducer");
    p
}

/// Aborts the process, saving the input, when one input runs longer than `EOTS_FUZZ_HANG_S`.
struct Watchdog {
    current: Arc<Mutex<(Instant, Vec<u8>)>>,
    done: Arc<AtomicBool>,
}

impl Watchdog {
    fn start(parser: &'static str) -> Watchdog {
        let limit = std::env::var("EOTS_FUZZ_HANG_S")
            .ok()
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(120.0);
        let current = Arc::new(Mutex::new((Instant::now(), Vec::new())));
        let done = Arc::new(AtomicBool::new(false));
        let (c, d) = (Arc::clone(&current), Arc::clone(&done));
        std::thread::spawn(move || {
            while !d.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(500));
                let guard = c.lock().unwrap_or_else(|e| e.into_inner());
                if guard.0.elapsed().as_secs_f64() > limit {
                    let p = save(Path::new(FINDINGS), &format!("{parser}-hang.bin"), &guard.1);
                    eprintln!(
                        "FUZZ HANG: {parser} ran over {limit} s on one input, saved to {}; aborting",
                        p.display()
                    );
                    std::process::abort();
                }
            }
        });
        Watchdog { current, done }
    }

    fn begin(&self, input: &[u8]) {
        let mut guard = self.current.lock().unwrap_or_else(|e| e.into_inner());
        guard.0 = Instant::now();
        guard.1.clear();
        guard.1.extend_from_slice(input);
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Relaxed);
    }
}

/// Runs `parse` on mutations of `seeds` and fails on any panic, hang or multi-line error.
/// `names` is text every refusal must contain (the file the user gave), if any.
fn fuzz(
    parser: &'static str,
    seed: u64,
    seeds: Vec<Vec<u8>>,
    text: bool,
    default_inputs: u64,
    names: Option<&str>,
    mut parse: impl FnMut(&[u8]) -> Outcome,
) {
    static QUIET: std::sync::Once = std::sync::Once::new();
    QUIET.call_once(eots_io::silence_parser_panics);
    assert!(!seeds.is_empty(), "{parser}: no seeds");
    let seed = seed
        ^ std::env::var("EOTS_FUZZ_SEED")
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
            .unwrap_or(0);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let max_len = 2 * seeds.iter().map(Vec::len).max().unwrap_or(0) + 4096;
    let budget = budget(default_inputs);
    let watchdog = Watchdog::start(parser);
    // Inputs slower than this are saved and listed (not failed): a hang shows as one first.
    let slow_s = std::env::var("EOTS_FUZZ_SLOW_S")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(5.0);
    let started = Instant::now();
    let (mut inputs, mut accepted, mut refused, mut caught) = (0u64, 0u64, 0u64, 0u64);
    let mut slowest = (Duration::ZERO, 0u64);
    let mut findings: BTreeMap<&str, (u64, Vec<String>)> = BTreeMap::new();
    let mut caught_kinds: BTreeMap<String, u64> = BTreeMap::new();
    loop {
        let more = match budget {
            Budget::Inputs(n) => inputs < n,
            Budget::Seconds(s) => started.elapsed().as_secs_f64() < s,
        };
        if !more {
            break;
        }
        // Every seed once as it is, then mutations.
        let input = match seeds.get(inputs as usize) {
            Some(s) => s.clone(),
            None => {
                let base = &seeds[below(&mut rng, seeds.len())];
                mutate(&mut rng, base, &seeds, text, max_len)
            }
        };
        watchdog.begin(&input);
        let t = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| parse(&input)));
        let took = t.elapsed();
        if took > slowest.0 {
            slowest = (took, inputs);
        }
        if took.as_secs_f64() > slow_s {
            let p = save(
                &Path::new(FINDINGS).join("slow"),
                &format!("{parser}-{seed}-{inputs}.bin"),
                &input,
            );
            println!(
                "fuzz {parser}: input {inputs} took {:.1} s ({})",
                took.as_secs_f64(),
                p.display()
            );
        }
        let problem = match outcome {
            Err(payload) => {
                let text = payload
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                Some(("panic", text))
            }
            Ok(Outcome::Accepted) => {
                accepted += 1;
                None
            }
            Ok(Outcome::RefusedEchoingInput(msg)) => {
                refused += 1;
                Some((
                    "error not on one line (it quotes an input holding a line break)",
                    format!("{msg:?}"),
                ))
            }
            Ok(Outcome::Refused(msg)) | Ok(Outcome::CaughtPanic(msg))
                if msg.trim().is_empty() || msg.contains(['\n', '\r']) =>
            {
                refused += 1;
                Some(("error not on one line", format!("{msg:?}")))
            }
            Ok(Outcome::Refused(msg)) => {
                refused += 1;
                match names {
                    Some(n) if !msg.contains(n) => Some(("error not naming the file", msg)),
                    _ => None,
                }
            }
            Ok(Outcome::CaughtPanic(msg)) => {
                refused += 1;
                caught += 1;
                // One reproducer per distinct panic message (its end: the path varies).
                let key: String = msg.chars().rev().take(80).collect::<String>();
                let n = caught_kinds.entry(key).or_insert(0);
                *n += 1;
                if *n == 1 {
                    let p = save(
                        &Path::new(FINDINGS).join("caught"),
                        &format!("{parser}-{seed}-{inputs}.bin"),
                        &input,
                    );
                    println!(
                        "fuzz {parser}: caught dependency panic on input {inputs} ({}): {msg}",
                        p.display()
                    );
                }
                None
            }
        };
        if let Some((kind, detail)) = problem {
            // Every finding counted, the first few of each kind saved and listed.
            let n = findings.entry(kind).or_default();
            n.0 += 1;
            if n.1.len() < 5 {
                let p = save(
                    Path::new(FINDINGS),
                    &format!("{parser}-{seed}-{inputs}.bin"),
                    &input,
                );
                n.1.push(format!("input {inputs} ({}): {detail}", p.display()));
            }
        }
        inputs += 1;
    }
    drop(watchdog);
    println!(
        "fuzz {parser}: {inputs} inputs in {:.1} s ({} build): {accepted} accepted, {refused} refused ({caught} of them caught dependency panics), slowest {:.0} ms (input {}), seed {seed}, {} seeds",
        started.elapsed().as_secs_f64(),
        if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        },
        slowest.0.as_secs_f64() * 1e3,
        slowest.1,
        seeds.len(),
    );
    let report: Vec<String> = findings
        .iter()
        .map(|(kind, (n, examples))| {
            format!("{n} inputs: {kind}, e.g.\n  {}", examples.join("\n  "))
        })
        .collect();
    for line in &report {
        println!("fuzz {parser}: FINDING {line}");
    }
    assert!(
        findings.is_empty(),
        "{parser}: findings:\n{}",
        report.join("\n")
    );
}

/// The outcome of an `eots_io` read, followed (when it succeeds) by the sampling checks every
/// command applies next.
fn read_outcome(path: &Path, opts: &ReadOptions) -> Outcome {
    match eots_io::read_flight_log(path, opts, &mut |_, _| {}) {
        Ok(log) => {
            match eots_core::sampling::regularize(&log.series, &Default::default()) {
                Ok(_) => Outcome::Accepted,
                // As the CLI prints it.
                Err(e) => Outcome::Refused(format!("{}: {e}", path.display())),
            }
        }
        Err(e) if matches!(e.kind(), ReadErrorKind::ParserPanicked { .. }) => {
            Outcome::CaughtPanic(e.to_string())
        }
        Err(e) => Outcome::Refused(e.to_string()),
    }
}

fn info_outcome(path: &Path) -> Outcome {
    match eots_io::bag_info(path) {
        Ok(_) => Outcome::Accepted,
        Err(e) if matches!(e.kind(), ReadErrorKind::ParserPanicked { .. }) => {
            Outcome::CaughtPanic(e.to_string())
        }
        Err(e) => Outcome::Refused(e.to_string()),
    }
}

/// The read options a user may pass, in turn.
fn options(k: u64) -> ReadOptions {
    match k % 4 {
        0 => ReadOptions::default(),
        1 => ReadOptions {
            stamp: StampSource::Log,
            ..ReadOptions::default()
        },
        2 => ReadOptions {
            topic: Some("/imu".into()),
            ..ReadOptions::default()
        },
        _ => ReadOptions {
            topic: Some("/test/sensor_msgs/imu".into()),
            ..ReadOptions::default()
        },
    }
}

/// The worse of a read and an info of the same file: a panic or bad error in either is found.
fn worse(a: Outcome, b: Outcome) -> Outcome {
    match (a, b) {
        (Outcome::CaughtPanic(m), _) | (_, Outcome::CaughtPanic(m)) => Outcome::CaughtPanic(m),
        (Outcome::Refused(m), _) if m.contains(['\n', '\r']) => Outcome::Refused(m),
        (_, Outcome::Refused(m)) if m.contains(['\n', '\r']) => Outcome::Refused(m),
        (a, _) => a,
    }
}

fn read_bytes(path: PathBuf) -> Option<Vec<u8>> {
    std::fs::read(path).ok()
}

/// Real third-party files as extra seeds, when `../shared/data` is there (else a loud SKIP).
fn shared_seeds(test: &str, files: &[&str]) -> Vec<Vec<u8>> {
    files
        .iter()
        .filter_map(|f| shared_file(test, f).and_then(read_bytes))
        .collect()
}

// --- bag readers ------------------------------------------------------------------------------

/// MCAP layouts our writer never makes: no chunk CRCs (so a mutation reaches the records and the
/// CDR decoder), unchunked, no summary.
fn mcap_with_layout(path: &Path, n: usize, chunked: bool, summary: bool) {
    let mut writer = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(None)
        .use_chunks(chunked)
        .chunk_size(Some(4096))
        .calculate_chunk_crcs(false)
        .calculate_data_section_crc(false)
        .calculate_summary_section_crc(false)
        .emit_summary_records(summary)
        .emit_summary_offsets(summary)
        .create(BufWriter::new(File::create(path).expect("create")))
        .expect("mcap writer");
    let schema = writer
        .add_schema(Imu::TYPE_NAME, "ros2msg", Imu::ros2msg_schema().as_bytes())
        .expect("schema");
    let channel = writer
        .add_channel(schema, "/imu", "cdr", &BTreeMap::new())
        .expect("channel");
    for i in 0..n {
        let t = stamp_ns(i, 200.0);
        writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: i as u32,
                    log_time: t as u64,
                    publish_time: t as u64,
                },
                &encode_cdr(&imu(t, gyro(i, 200.0))),
            )
            .expect("write");
    }
    writer.finish().expect("finish");
}

fn mcap_seeds(dir: &Path) -> Vec<Vec<u8>> {
    let mut seeds = Vec::new();
    let p = dir.join("seed.mcap");
    for compression in [
        ChunkCompression::Zstd,
        ChunkCompression::Lz4,
        ChunkCompression::None,
    ] {
        write_imu_mcap(&p, 200.0, 60, compression, |i| gyro(i, 200.0));
        seeds.push(std::fs::read(&p).unwrap());
    }
    for (chunked, summary) in [(true, true), (false, true), (true, false), (false, false)] {
        mcap_with_layout(&p, 60, chunked, summary);
        seeds.push(std::fs::read(&p).unwrap());
    }
    write_wrong_type_mcap(&p, 20, 3);
    seeds.push(std::fs::read(&p).unwrap());
    seeds.extend(shared_seeds(
        "fuzz_mcap_reader",
        &[
            "rosbag2-mcap/rosbag2_py_test_resources_mcap_talker_talker.mcap",
            "rosbag2-mcap/rosbag2_tests_resources_mcap_cdr_test_cdr_test_0.mcap",
            "rosbag2-mcap/rosbag2_tests_resources_mcap_wrong_rmw_test_wrong_rmw_test_0.mcap",
            "rosbag2-mcap/rosbag2_cpp_test_rosbag2_cpp_bags_topics_and_services.mcap",
            "rosbags-testbag/test_bag_mcap/test_bag_mcap.mcap",
        ],
    ));
    seeds
}

/// `eots bag recover` on the MCAP seeds, strict and `--keep-unverified` in turn: whatever it
/// writes must be a bag the readers take. (Our own code runs under the panic guard as "MCAP
/// recovery"; a panic caught there is our bug, and found.)
#[test]
fn fuzz_bag_recover() {
    let dir = scratch_dir("fuzz_recover");
    let seeds = mcap_seeds(&dir);
    let (path, out) = (dir.join("input.mcap"), dir.join("recovered.mcap"));
    let mut k = 0u64;
    fuzz(
        "recover",
        0x7265_636f,
        seeds,
        false,
        1500,
        Some("input.mcap"),
        |bytes| {
            std::fs::write(&path, bytes).unwrap();
            let _ = std::fs::remove_file(&out);
            k += 1;
            let options = eots_io::RecoverOptions {
                keep_unverified: k.is_multiple_of(2),
            };
            match eots_io::recover_mcap_with(&path, &out, &options) {
                Ok(_) => match eots_io::bag_info(&out) {
                    Ok(_) => Outcome::Accepted,
                    Err(e) => Outcome::Refused(format!(
                        "input.mcap: recovered into a file the readers refuse\n({e})"
                    )),
                },
                Err(eots_io::RecoverError::Read(e)) => match e.kind() {
                    ReadErrorKind::ParserPanicked { parser, .. } if *parser != "MCAP recovery" => {
                        Outcome::CaughtPanic(e.to_string())
                    }
                    // A panic of our own code: reported as a multi-line error, i.e. found.
                    ReadErrorKind::ParserPanicked { .. } => {
                        Outcome::Refused(format!("our own code panicked:\n{e}"))
                    }
                    _ => Outcome::Refused(e.to_string()),
                },
                Err(e) => Outcome::Refused(e.to_string()),
            }
        },
    );
}

#[test]
fn fuzz_bag_directory_metadata() {
    // The parts stay good: metadata.yaml is what is mutated.
    let dir = scratch_dir("fuzz_bag_dir");
    let names = write_split_bag(&dir, 3, 40, 200.0);
    let listed: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut seeds = vec![
        metadata_yaml("mcap", &listed).into_bytes(),
        metadata_yaml("sqlite3", &listed[..2]).into_bytes(),
    ];
    seeds.extend(shared_seeds(
        "fuzz_bag_directory_metadata",
        &[
            "rosbags-testbag/test_bag_mcap/metadata.yaml",
            "rosbag2-db3-imu/metadata.yaml",
            "euroc-v1-01-easy-rosbag2-mcap/metadata.yaml",
            "rosbag2-mcap/rosbag2_py_test_resources_mcap_talker_metadata.yaml",
        ],
    ));
    let meta = dir.join("metadata.yaml");
    let mut k = 0u64;
    fuzz("bag_dir", 0x6d65_7461, seeds, true, 3000, None, |bytes| {
        std::fs::write(&meta, bytes).unwrap();
        k += 1;
        let read = read_outcome(&dir, &options(k));
        if k.is_multiple_of(3) {
            worse(read, info_outcome(&dir))
        } else {
            read
        }
    });
}

// --- CSV and ULog -----------------------------------------------------------------------------

// --- YAML files: profile, gimbal config, node parameters --------------------------------------

fn repo_text(relative: &str) -> Vec<u8> {
    std::fs::read(workspace_root().join(relative)).expect("a file of the repository")
}

#[test]
fn fuzz_profile_loader() {
    let dir = scratch_dir("fuzz_profile");
    let mut small = eots_core::paper::paper_profile();
    for axis in [
        &mut small.axes.roll,
        &mut small.axes.pitch,
        &mut small.axes.yaw,
    ] {
        axis.bands.truncate(3);
    }
    let seeds = vec![
        eots_core::paper::paper_profile().to_yaml().into_bytes(),
        small.to_yaml().into_bytes(),
        repo_text("launch_configs/profiles/paper.yaml"),
    ];
    let path = dir.join("input.yaml");
    fuzz(
        "profile",
        0x7072_6f66,
        seeds,
        true,
        3000,
        Some("input.yaml"),
        |bytes| {
            std::fs::write(&path, bytes).unwrap();
            match eots_io::load_profile(Some(&path)) {
                Err(e) => Outcome::Refused(e),
                Ok((profile, _)) => {
                    // What `eots synth` does next, briefly.
                    for axis in [&profile.axes.roll, &profile.axes.pitch, &profile.axes.yaw] {
                        if let Err(e) = eots_core::synth::synthesize(
                            &axis.bands,
                            0.5,
                            250.0,
                            1,
                            0,
                            eots_core::synth::SynthMethod::Sines,
                        ) {
                            return Outcome::Refused(format!("{}: {e}", path.display()));
                        }
                    }
                    Outcome::Accepted
                }
            }
        },
    );
}

#[test]
fn fuzz_gimbal_config_loader() {
    let dir = scratch_dir("fuzz_gimbal_config");
    std::fs::create_dir_all(dir.join("profiles")).unwrap();
    std::fs::write(
        dir.join("profiles/paper.yaml"),
        repo_text("launch_configs/profiles/paper.yaml"),
    )
    .unwrap();
    let paper = String::from_utf8(repo_text("launch_configs/paper.yaml")).unwrap();
    let seeds = vec![
        paper.clone().into_bytes(),
        paper
            .replace("profile: profiles/paper.yaml", "profile: embedded:paper")
            .replace("shape: pi_lpf_lead", "shape: pi")
            .into_bytes(),
    ];
    let path = dir.join("input.yaml");
    fuzz(
        "gimbal_config",
        0x6769_6d62,
        seeds,
        true,
        3000,
        Some("input.yaml"),
        |bytes| {
            std::fs::write(&path, bytes).unwrap();
            match eots_io::load_gimbal_config(Some(&path)) {
                Ok(_) => Outcome::Accepted,
                Err(e) => Outcome::Refused(e),
            }
        },
    );
}

#[test]
fn fuzz_node_params_file() {
    let dir = scratch_dir("fuzz_params");
    let seeds: Vec<Vec<u8>> = vec![
        b"/gimbal_plant:\n  ros__parameters:\n    config_file: ''\n    lockstep: true\n    duration_s: 20.0\n    use_sim_time: true\n".to_vec(),
        b"/**:\n  ros__parameters:\n    use_sim_time: true\n    kp: 1.0\n/rig/gimbal_plant:\n  ros__parameters:\n    kp: 2.0\n    pan:\n      inertia_kg_m2: 0.00167\n    axes: [pan, tilt]\n    gains: [1, 2.5]\nother:\n  ros__parameters:\n    kp: 9.0\n".to_vec(),
        b"gimbal_plant:\n  ros__parameters:\n    flags: [true, false]\n    ids: [1, 2, 3]\n    name: \"x\"\n".to_vec(),
    ];
    let path = dir.join("input.yaml");
    fuzz(
        "params_file",
        0x7061_7261,
        seeds,
        true,
        5000,
        Some("input.yaml"),
        |bytes| {
            std::fs::write(&path, bytes).unwrap();
            let full = if bytes.len() % 2 == 0 {
                "/gimbal_plant"
            } else {
                "/rig/gimbal_plant"
            };
            match eots_nodes::ros_args::read_params_file(&path, full) {
                Ok(_) => Outcome::Accepted,
                Err(e) => Outcome::Refused(e),
            }
        },
    );
}

/// Found by this fuzzer and fixed: an argument holding a line break (a
/// `--params-file` path, a `-p` name) is quoted verbatim in the error, which a node prints as
/// `<node>: error: …` over two lines.
#[test]
fn fuzz_ros_arguments() {
    let dir = scratch_dir("fuzz_ros_args");
    let file = dir.join("p.yaml");
    std::fs::write(
        &file,
        "/**:\n  ros__parameters:\n    use_sim_time: true\n/rig/plant:\n  ros__parameters:\n    kp: 2.0\n",
    )
    .unwrap();
    // Arguments joined by NUL; mutations may move, merge or split them.
    let line = |args: &[&str]| args.join("\0").into_bytes();
    let f = file.display().to_string();
    let seeds = vec![
        line(&[
            "--ros-args",
            "-r",
            "__node:=plant",
            "-r",
            "__ns:=/rig",
            "-r",
            "gyro:=/imu/gyro",
            "-p",
            "kp:=0.3",
            "-p",
            "n:=4",
            "-p",
            "on:=true",
            "-p",
            "axes:=[pan,tilt]",
            "--log-level",
            "WARN",
        ]),
        line(&[
            "--ros-args",
            "-r",
            "__node:=plant",
            "-r",
            "__ns:=/rig",
            "--params-file",
            &f,
            "-p",
            "use_sim_time:=false",
            "--",
        ]),
        line(&[
            "--ros-args",
            "-p",
            "gains:=[1.0, 2, 3e4]",
            "-e",
            "/enclave",
            "--disable-rosout-logs",
            "-p",
            "name:='x y'",
        ]),
    ];
    fuzz(
        "ros_args",
        0x726f_7361,
        seeds,
        true,
        20_000,
        None,
        |bytes| {
            let text = String::from_utf8_lossy(bytes);
            let args: Vec<String> = text.split('\0').map(String::from).collect();
            match eots_nodes::ros_args::parse(&args, "gimbal_plant") {
                Ok(_) => Outcome::Accepted,
                Err(e) if e == "help" => Outcome::Accepted,
                Err(e) if e.contains(['\n', '\r']) => {
                    // Does the line break come from an argument the error quotes (whole, or the
                    // name or value of a NAME:=VALUE)? Longest first, so that removing a short
                    // piece cannot break a longer one.
                    let mut pieces: Vec<&str> = Vec::new();
                    for a in args.iter().filter(|a| a.contains(['\n', '\r'])) {
                        pieces.push(a);
                        if let Some((name, value)) = a.split_once(":=") {
                            pieces.extend([name, value]);
                        }
                    }
                    pieces.sort_by_key(|p| std::cmp::Reverse(p.len()));
                    let mut rest = e.clone();
                    for piece in pieces.into_iter().filter(|p| !p.is_empty()) {
                        rest = rest.replace(piece, "");
                    }
                    if rest.contains(['\n', '\r']) {
                        Outcome::Refused(e)
                    } else {
                        Outcome::RefusedEchoingInput(e)
                    }
                }
                Err(e) => Outcome::Refused(e),
            }
        },
    );
}

// --- launch config, through `eots launch --check` ---------------------------------------------

#[test]
fn fuzz_launch_config_check() {
    let dir = scratch_dir("fuzz_launch");
    std::fs::create_dir_all(dir.join("profiles")).unwrap();
    std::fs::write(
        dir.join("profiles/paper.yaml"),
        repo_text("launch_configs/profiles/paper.yaml"),
    )
    .unwrap();
    std::fs::write(
        dir.join("paper.yaml"),
        repo_text("launch_configs/paper.yaml"),
    )
    .unwrap();
    // --check only looks for the executables: empty files do.
    let nodes = dir.join("nodes");
    common::write_fake_nodes(&nodes);
    let seeds = vec![
        repo_text("launch_configs/paper_launch.yaml"),
        repo_text("launch_configs/realtime_launch.yaml"),
    ];
    let path = dir.join("input.yaml");
    fuzz(
        "launch_check",
        0x6c61_756e,
        seeds,
        true,
        150,
        Some("input.yaml"),
        |bytes| {
            std::fs::write(&path, bytes).unwrap();
            let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_eots"))
                .arg("launch")
                .arg("--check")
                .arg(&path)
                .arg("--node-dir")
                .arg(&nodes)
                .stdin(std::process::Stdio::null())
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .expect("run eots");
            let until = Instant::now() + Duration::from_secs(30);
            while child.try_wait().expect("wait").is_none() {
                if Instant::now() > until {
                    let _ = child.kill();
                    let _ = child.wait();
                    panic!("eots launch --check ran over 30 s");
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            let out = child.wait_with_output().expect("output");
            let stdout = String::from_utf8_lossy(&out.stdout);
            let stderr = String::from_utf8_lossy(&out.stderr);
            match out.status.code() {
                Some(0)
                    if stdout.starts_with("OK ")
                        && stdout.lines().count() == 1
                        && stderr.is_empty() =>
                {
                    Outcome::Accepted
                }
                Some(2)
                    if stdout.is_empty()
                        && stderr.starts_with("eots: error: ")
                        && stderr.lines().count() == 1 =>
                {
                    Outcome::Refused(stderr.trim_end().to_string())
                }
                code => panic!("exit {code:?}, stdout {stdout:?}, stderr {stderr:?}"),
            }
        },
    );
}
