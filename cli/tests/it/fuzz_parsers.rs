//! Property tests of the parsers behind `eots` and the nodes that take more than one file's
//! bytes (bag directories, recovery) or text (profiles, gimbal configs, node parameters, ROS
//! arguments, launch configs): no input may panic or give an error that is not one line, and a
//! refusal names the file. The single-file readers (MCAP, sqlite3, ULog, CSV) are
//! property-tested over bytes in memory in `io/tests/it/in_memory.rs`.
//!
//! Each parser gets valid seed inputs (written here with `eots_io` and the test helpers, plus the
//! real third-party files of `../shared/data` when present), each read once as it is, then with
//! 1-4 edits drawn by [proptest](https://docs.rs/proptest): bit flips, byte and integer
//! overwrites, truncation, insertion, deletion, chunk duplication, splicing with another seed,
//! and for text formats numbers replaced by NaN/inf/1e308/-0/huge integers and lines deleted,
//! duplicated or swapped. A failure is shrunk to the fewest and smallest edits and printed with
//! the seed it edits. The launch config goes through `eots launch --check` (a process per case,
//! so fewer cases); everything else runs in-process.
//!
//! ```sh
//! cargo nextest run -p eots-cli -E 'test(/^fuzz_parsers::/)' --no-capture   # well under 60 s
//! PROPTEST_CASES=100000 cargo nextest run --release -p eots-cli -E 'test(/^fuzz_parsers::/)'
//! ```
//!
//! `PROPTEST_CASES` is the number of cases per parser (each has its own default), and
//! `EOTS_FUZZ_SEED` shifts every parser's fixed seed (the runs are deterministic otherwise).
//! Each parser prints its cases, refusals, acceptances and duration. A hang is ended by
//! nextest's `slow-timeout` (`.config/nextest.toml`). Panics of a third-party parser that
//! `eots_io` catches at its boundary (for the user an error, exit 2) are counted, not failed.

use crate::common;

use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::inputs::{
    gyro, imu, metadata_yaml, stamp_ns, write_imu_mcap, write_split_bag, write_wrong_type_mcap,
};
use eots_io::{ChunkCompression, ReadErrorKind, ReadOptions, StampSource};
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::{RosMessage, encode_cdr};
use eots_testkit::{scratch_dir, shared_file, workspace_root};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::sample::select;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

// --- edits ------------------------------------------------------------------------------------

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

/// One edit of an input. Positions are taken modulo the length at the time it is applied, so
/// every edit applies to every input and shrinks towards the start.
#[derive(Debug, Clone)]
enum Edit {
    FlipBit {
        at: usize,
        bit: u8,
    },
    Overwrite {
        at: usize,
        byte: u8,
    },
    Truncate {
        at: usize,
    },
    Insert {
        at: usize,
        bytes: Vec<u8>,
    },
    /// A chunk copied in somewhere else.
    Duplicate {
        from: usize,
        len: usize,
        at: usize,
    },
    /// Our head, another seed's tail.
    Splice {
        other: usize,
        head: usize,
        tail: usize,
    },
    /// An integer field overwritten with an edge value.
    Integer {
        at: usize,
        width: usize,
        value: u64,
        big_endian: bool,
    },
    Delete {
        at: usize,
        len: usize,
    },
    /// Many bits flipped in a 32-byte window (a damaged sector).
    Smash {
        at: usize,
        xor: Vec<u8>,
    },
    /// A number of a text format replaced.
    Number {
        token: usize,
        with: &'static str,
    },
    DeleteLine {
        line: usize,
    },
    DuplicateLine {
        line: usize,
    },
    SwapLines {
        a: usize,
        b: usize,
    },
}

fn edit(text: bool) -> BoxedStrategy<Edit> {
    let byte = prop_oneof![select(BYTES), any::<u8>()];
    let inserted = if text {
        vec(select(BYTES), 1..=64).boxed()
    } else {
        vec(any::<u8>(), 1..=64).boxed()
    };
    let binary = prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Edit::FlipBit { at, bit }),
        (any::<usize>(), byte).prop_map(|(at, byte)| Edit::Overwrite { at, byte }),
        any::<usize>().prop_map(|at| Edit::Truncate { at }),
        (any::<usize>(), inserted).prop_map(|(at, bytes)| Edit::Insert { at, bytes }),
        (any::<usize>(), 1usize..=4096, any::<usize>())
            .prop_map(|(from, len, at)| Edit::Duplicate { from, len, at }),
        (any::<usize>(), any::<usize>(), any::<usize>())
            .prop_map(|(other, head, tail)| Edit::Splice { other, head, tail }),
        (
            any::<usize>(),
            select(vec![2usize, 4, 8]),
            select(INTEGERS),
            proptest::bool::weighted(0.2)
        )
            .prop_map(|(at, width, value, big_endian)| Edit::Integer {
                at,
                width,
                value,
                big_endian
            }),
        (any::<usize>(), 1usize..=256).prop_map(|(at, len)| Edit::Delete { at, len }),
        (any::<usize>(), vec(any::<u8>(), 32)).prop_map(|(at, xor)| Edit::Smash { at, xor }),
    ];
    if !text {
        return binary.boxed();
    }
    prop_oneof![
        9 => binary,
        1 => (any::<usize>(), select(NUMBERS)).prop_map(|(token, with)| Edit::Number { token, with }),
        1 => prop_oneof![
            any::<usize>().prop_map(|line| Edit::DeleteLine { line }),
            any::<usize>().prop_map(|line| Edit::DuplicateLine { line }),
            (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines { a, b }),
        ],
    ]
    .boxed()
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

/// (start, end) byte range of each line, its newline included.
fn line_ranges(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, b) in text.iter().enumerate() {
        if *b == b'\n' {
            out.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < text.len() {
        out.push((start, text.len()));
    }
    out
}

fn apply(out: &mut Vec<u8>, edit: &Edit, pool: &[Vec<u8>]) {
    let n = out.len();
    let at = |i: usize| if n == 0 { 0 } else { i % n };
    let gap = |i: usize| i % (n + 1);
    match edit {
        Edit::FlipBit { at: i, bit } if n > 0 => out[at(*i)] ^= 1 << bit,
        Edit::Overwrite { at: i, byte } if n > 0 => out[at(*i)] = *byte,
        Edit::Truncate { at: i } => out.truncate(gap(*i)),
        Edit::Insert { at: i, bytes } => {
            let i = gap(*i);
            out.splice(i..i, bytes.iter().copied());
        }
        Edit::Duplicate { from, len, at: i } if n > 0 => {
            let a = at(*from);
            let chunk = out[a..(a + len).min(n)].to_vec();
            let i = gap(*i);
            out.splice(i..i, chunk);
        }
        Edit::Splice { other, head, tail } if !pool.is_empty() => {
            let other = &pool[other % pool.len()];
            out.truncate(gap(*head));
            out.extend_from_slice(&other[tail % (other.len() + 1)..]);
        }
        Edit::Integer {
            at: i,
            width,
            value,
            big_endian,
        } if n >= *width => {
            let i = i % (n - width + 1);
            let bytes = if *big_endian {
                value.to_be_bytes()
            } else {
                value.to_le_bytes()
            };
            let bytes = if *big_endian {
                &bytes[8 - width..]
            } else {
                &bytes[..*width]
            };
            out[i..i + width].copy_from_slice(bytes);
        }
        Edit::Delete { at: i, len } if n > 0 => {
            let a = at(*i);
            out.drain(a..(a + len).min(n));
        }
        Edit::Smash { at: i, xor } if n > 0 => {
            let a = at(*i);
            for (b, x) in out[a..].iter_mut().zip(xor) {
                *b ^= x;
            }
        }
        Edit::Number { token, with } => {
            let tokens = numeric_tokens(out);
            if !tokens.is_empty() {
                let (a, b) = tokens[token % tokens.len()];
                out.splice(a..b, with.bytes());
            }
        }
        Edit::DeleteLine { line } | Edit::DuplicateLine { line } => {
            let lines = line_ranges(out);
            if let Some(&(a, b)) = lines.get(line % lines.len().max(1)) {
                if matches!(edit, Edit::DeleteLine { .. }) {
                    out.drain(a..b);
                } else {
                    let copy = out[a..b].to_vec();
                    out.splice(a..a, copy);
                }
            }
        }
        Edit::SwapLines { a, b } => {
            let lines = line_ranges(out);
            if lines.len() >= 2 {
                let (x, y) = (a % lines.len(), b % lines.len());
                let (first, second) = (lines[x.min(y)], lines[x.max(y)]);
                if first != second {
                    let (one, two) = (
                        out[first.0..first.1].to_vec(),
                        out[second.0..second.1].to_vec(),
                    );
                    out.splice(second.0..second.1, one);
                    out.splice(first.0..first.1, two);
                }
            }
        }
        _ => {}
    }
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
    /// (an argument or file name): a finding of its own kind.
    RefusedEchoingInput(String),
}

/// What must hold of every outcome; `names` is text every refusal must contain (the file the
/// user gave), if any.
fn check(outcome: &Outcome, names: Option<&str>) -> Result<(), String> {
    match outcome {
        Outcome::Accepted => Ok(()),
        Outcome::RefusedEchoingInput(msg) => Err(format!(
            "error not on one line (it quotes an input holding a line break): {msg:?}"
        )),
        Outcome::Refused(msg) | Outcome::CaughtPanic(msg)
            if msg.trim().is_empty() || msg.contains(['\n', '\r']) =>
        {
            Err(format!("error not on one line: {msg:?}"))
        }
        Outcome::Refused(msg) => match names {
            Some(n) if !msg.contains(n) => Err(format!("error not naming {n}: {msg:?}")),
            _ => Ok(()),
        },
        Outcome::CaughtPanic(_) => Ok(()),
    }
}

/// Runs `parse` on every seed as it is, then on `default_cases` (or `PROPTEST_CASES`) edited
/// seeds drawn from a fixed seed, and fails on any panic, multi-line error or refusal not
/// naming the file, printing the shrunk edits.
fn fuzz(
    parser: &'static str,
    seed: u64,
    seeds: Vec<Vec<u8>>,
    text: bool,
    default_cases: u32,
    names: Option<&str>,
    parse: impl FnMut(&[u8]) -> Outcome,
) {
    static QUIET: std::sync::Once = std::sync::Once::new();
    QUIET.call_once(eots_io::silence_parser_panics);
    assert!(!seeds.is_empty(), "{parser}: no seeds");
    let started = Instant::now();
    let parse = RefCell::new(parse);
    for (k, s) in seeds.iter().enumerate() {
        if let Err(e) = check(&(parse.borrow_mut())(s), names) {
            panic!("{parser}: seed {k} as it is: {e}");
        }
    }
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default_cases);
    let seed = seed
        ^ std::env::var("EOTS_FUZZ_SEED")
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
            .unwrap_or(0);
    let mut rng_seed = [0u8; 32];
    rng_seed[..8].copy_from_slice(&seed.to_le_bytes());
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &rng_seed),
    );
    let max_len = 2 * seeds.iter().map(Vec::len).max().unwrap_or(0) + 4096;
    let (accepted, refused, caught) = (Cell::new(0u64), Cell::new(0u64), Cell::new(0u64));
    let slowest = Cell::new(Duration::ZERO);
    let strategy = (0..seeds.len(), vec(edit(text), 1..=4));
    let result = runner.run(&strategy, |(k, edits)| {
        let mut input = seeds[k].clone();
        for e in &edits {
            apply(&mut input, e, &seeds);
        }
        input.truncate(max_len);
        let t = Instant::now();
        let outcome = (parse.borrow_mut())(&input);
        slowest.set(slowest.get().max(t.elapsed()));
        match &outcome {
            Outcome::Accepted => accepted.set(accepted.get() + 1),
            Outcome::CaughtPanic(_) => {
                caught.set(caught.get() + 1);
                refused.set(refused.get() + 1)
            }
            _ => refused.set(refused.get() + 1),
        }
        check(&outcome, names).map_err(TestCaseError::fail)
    });
    println!(
        "fuzz {parser}: {} seeds + {} of {cases} cases in {:.1} s ({} build): {} accepted, {} refused ({} of them caught dependency panics), slowest {:.0} ms, seed {seed}",
        seeds.len(),
        accepted.get() + refused.get(),
        started.elapsed().as_secs_f64(),
        if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        },
        accepted.get(),
        refused.get(),
        caught.get(),
        slowest.get().as_secs_f64() * 1e3,
    );
    if let Err(e) = result {
        panic!("{parser} (seed {seed}): {e}");
    }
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
