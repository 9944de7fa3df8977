//! `eots bag recover` over a seeded mutation corpus of real bags: whatever the damage, it never
//! panics or aborts, and it never puts a message in its output that the input did not record.
//!
//! The seeds are bags of several topics written by our own `BagWriter` (zstd chunks, and
//! uncompressed chunks, whose bytes a mutation can change without breaking the compression) and,
//! when `../shared/data` is there, MCAPs written by rosbag2's libmcap and by the Go mcap library.
//! Each is mutated with a fixed ChaCha8 seed: bit flips, record and chunk length edits, edits
//! that change bytes and leave the CRC stale (message data, topic names, compressed bytes), a
//! chunk CRC set to 0, truncations, and truncation plus a flip. Every mutant goes through
//! `eots_io::recover_mcap` in-process; a sample also through the `eots` binary (exit 0 or 2, one
//! line on error, never a signal). Every message of every recovered file is compared with the
//! original's: topic, log time, publish time, sequence and data must be those of one the
//! original holds (and no more copies of it than the original holds).
//!
//! ```sh
//! cargo test -p eots-cli --test recover_corpus -- --nocapture
//! ```

use crate::common;

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::process::Command;
use std::time::Instant;

use eots_io::{
    BagWriter, BagWriterOptions, ChunkCompression, OfferedQos, ReadErrorKind, RecoverError,
    RecoverOptions, recover_mcap, recover_mcap_with,
};
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::{Float64MultiArray, Header};
use eots_testkit::{scratch_dir, shared_file};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

/// (topic, log time, publish time, sequence, data): what a recovered message must match.
type Key = (String, u64, u64, u32, Vec<u8>);

/// Every message of a complete MCAP, with its multiplicity.
fn messages_of(bytes: &[u8]) -> BTreeMap<Key, u64> {
    let mut out = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).expect("a complete MCAP") {
        let m = m.expect("a readable message");
        let key = (
            m.channel.topic.clone(),
            m.log_time,
            m.publish_time,
            m.sequence,
            m.data.into_owned(),
        );
        *out.entry(key).or_default() += 1;
    }
    out
}

/// A bag of four topics of four types, one message each per period, in small chunks.
fn our_bag(path: &Path, compression: ChunkCompression, periods: usize) {
    let options = BagWriterOptions {
        compression,
        chunk_size: 6 * 1024,
        ..BagWriterOptions::default()
    };
    let mut bag = BagWriter::create(path, options).unwrap();
    let imu = bag
        .add_topic::<Imu>("/imu", OfferedQos::SENSOR_DATA)
        .unwrap();
    let joints = bag
        .add_topic::<JointState>("/gimbal/joint_states", OfferedQos::reliable(100))
        .unwrap();
    let effort = bag
        .add_topic::<Float64MultiArray>("/gimbal/effort_command", OfferedQos::default())
        .unwrap();
    let beat = bag
        .add_topic::<Header>("/heartbeat", OfferedQos::reliable(1).transient_local())
        .unwrap();
    for i in 0..periods {
        let t_ns = 1_000_000_000 + i as i64 * 2_500_000;
        let stamp = Time::from_nanos(t_ns).unwrap();
        let x = i as f64 * 1e-3;
        let header = |frame: &str| Header {
            stamp,
            frame_id: frame.into(),
        };
        bag.write(
            imu,
            t_ns,
            t_ns,
            &Imu::angular_rate_only(header("imu0"), [x.sin(), x.cos(), 0.1 * x]),
        )
        .unwrap();
        bag.write(
            joints,
            t_ns + 1,
            t_ns,
            &JointState {
                header: header(""),
                name: vec!["pan".into(), "tilt".into()],
                position: vec![x, -x],
                velocity: vec![1.0, -1.0],
                effort: vec![0.01 * x, 0.0],
            },
        )
        .unwrap();
        bag.write(
            effort,
            t_ns + 2,
            t_ns + 2,
            &Float64MultiArray::from_data(vec![0.01 * x, -0.02 * x]),
        )
        .unwrap();
        if i % 10 == 0 {
            bag.write(beat, t_ns + 3, t_ns + 3, &header("base_link"))
                .unwrap();
        }
    }
    bag.finish().unwrap();
}

/// Where the fields a length or CRC edit targets are, found by walking the file.
#[derive(Default)]
struct Layout {
    /// Offsets of the u64 length of every top-level record.
    record_lengths: Vec<usize>,
    /// Per chunk: offsets of its uncompressed size, CRC, compression name length and stored size.
    chunk_fields: Vec<[usize; 4]>,
    /// Byte ranges of the stored (compressed or not) records of each chunk.
    chunk_data: Vec<(usize, usize)>,
    /// In uncompressed chunks: offsets of inner record lengths, and the byte ranges of message
    /// data and of channel topic names.
    inner_lengths: Vec<usize>,
    message_data: Vec<(usize, usize)>,
    topic_names: Vec<(usize, usize)>,
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

fn layout(b: &[u8]) -> Layout {
    let mut l = Layout::default();
    let mut pos = 8;
    while pos + 9 <= b.len() {
        let (op, len) = (b[pos], u64_at(b, pos + 1) as usize);
        l.record_lengths.push(pos + 1);
        let body = pos + 9;
        if op == 0x06 {
            let name_len = u32_at(b, body + 28) as usize;
            let stored_at = body + 32 + name_len;
            l.chunk_fields
                .push([body + 16, body + 24, body + 28, stored_at]);
            let data = (stored_at + 8, stored_at + 8 + u64_at(b, stored_at) as usize);
            l.chunk_data.push(data);
            if name_len == 0 {
                let mut at = data.0;
                while at + 9 <= data.1 {
                    let (iop, ilen) = (b[at], u64_at(b, at + 1) as usize);
                    l.inner_lengths.push(at + 1);
                    let ibody = at + 9;
                    if iop == 0x05 && ilen > 22 {
                        l.message_data.push((ibody + 22, ibody + ilen));
                    }
                    if iop == 0x04 {
                        let topic_len = u32_at(b, ibody + 4) as usize;
                        l.topic_names.push((ibody + 8, ibody + 8 + topic_len));
                    }
                    at = ibody + ilen;
                }
            }
        }
        if op == 0x02 {
            break;
        }
        pos = body + len;
    }
    l
}

/// One mutant of `original`, and what was done, for the failure message.
fn mutate(rng: &mut ChaCha8Rng, original: &[u8], l: &Layout) -> (Vec<u8>, String) {
    let mut b = original.to_vec();
    let n = b.len();
    let pick = |rng: &mut ChaCha8Rng, v: &[usize]| v[rng.random_range(0..v.len())];
    let new_len = |rng: &mut ChaCha8Rng, old: u64| -> u64 {
        match rng.random_range(0..8) {
            0 => old.wrapping_add(1),
            1 => old.wrapping_sub(1),
            2 => old.wrapping_add(rng.random_range(1..4096)),
            3 => old / 2,
            4 => 0,
            5 => u64::MAX,
            6 => n as u64 + rng.random_range(0..4096),
            _ => rng.random::<u64>() >> rng.random_range(0..64),
        }
    };
    let set_u64 =
        |b: &mut Vec<u8>, at: usize, v: u64| b[at..at + 8].copy_from_slice(&v.to_le_bytes());
    let mut kind = rng.random_range(0..10);
    // Targeted edits need what they target: fall back to bit flips.
    if (kind == 4 && l.message_data.is_empty())
        || (kind == 5 && l.topic_names.is_empty())
        || (kind == 3 && l.inner_lengths.is_empty())
        || ((kind == 2 || kind == 6 || kind == 7) && l.chunk_fields.is_empty())
    {
        kind = 0;
    }
    let what = match kind {
        0 | 1 => {
            let flips = rng.random_range(1..4);
            let mut at = Vec::new();
            for _ in 0..flips {
                let i = rng.random_range(8..n);
                b[i] ^= 1 << rng.random_range(0..8);
                at.push(i);
            }
            format!("bit flips at {at:?}")
        }
        2 => {
            let fields = l.chunk_fields[rng.random_range(0..l.chunk_fields.len())];
            let which = rng.random_range(0..4);
            let at = fields[which];
            if which == 1 || which == 2 {
                let v = rng.random::<u32>() >> rng.random_range(0..32);
                b[at..at + 4].copy_from_slice(&v.to_le_bytes());
                format!("chunk field at {at} set to {v}")
            } else {
                let v = new_len(rng, u64_at(&b, at));
                set_u64(&mut b, at, v);
                format!("chunk size at {at} set to {v}")
            }
        }
        3 => {
            let at = pick(rng, &l.inner_lengths);
            let v = new_len(rng, u64_at(&b, at));
            set_u64(&mut b, at, v);
            format!("record length in a chunk at {at} set to {v}")
        }
        4 => {
            // The message changes, its chunk's CRC does not.
            let (s, e) = l.message_data[rng.random_range(0..l.message_data.len())];
            let i = rng.random_range(s..e);
            b[i] = b[i].wrapping_add(rng.random_range(1..=255));
            format!("message byte at {i} changed, CRC stale")
        }
        5 => {
            let (s, e) = l.topic_names[rng.random_range(0..l.topic_names.len())];
            let i = rng.random_range(s + 1..e);
            b[i] = b'a' + rng.random_range(0..26u8);
            format!("topic name byte at {i} changed, CRC stale")
        }
        6 => {
            let (s, e) = l.chunk_data[rng.random_range(0..l.chunk_data.len())];
            let i = rng.random_range(s..e.max(s + 1)).min(n - 1);
            b[i] ^= 0xff;
            format!("stored chunk byte at {i} inverted, CRC stale")
        }
        7 => {
            let at = l.chunk_fields[rng.random_range(0..l.chunk_fields.len())][1];
            b[at..at + 4].copy_from_slice(&0u32.to_le_bytes());
            if rng.random_range(0..2) == 0 {
                let i = rng.random_range(8..n);
                b[i] ^= 1 << rng.random_range(0..8);
                format!("chunk CRC at {at} zeroed, and a bit flip at {i}")
            } else {
                format!("chunk CRC at {at} zeroed")
            }
        }
        8 => {
            let at = pick(rng, &l.record_lengths);
            let v = new_len(rng, u64_at(&b, at));
            set_u64(&mut b, at, v);
            format!("record length at {at} set to {v}")
        }
        _ => {
            let cut = rng.random_range(0..n);
            b.truncate(cut);
            if rng.random_range(0..2) == 0 && cut > 9 {
                let i = rng.random_range(8..cut);
                b[i] ^= 1 << rng.random_range(0..8);
                format!("cut at {cut}, bit flip at {i}")
            } else {
                format!("cut at {cut}")
            }
        }
    };
    (b, what)
}

struct Seed {
    name: String,
    bytes: Vec<u8>,
    mutants: usize,
}

#[derive(Default)]
struct Tally {
    inputs: u64,
    recovered: u64,
    refused: u64,
    messages_checked: u64,
    messages_dropped: u64,
    caught_parser_panics: u64,
    binary_runs: u64,
}

/// Recovers `mutant` in-process and checks what came out against `original`. Returns the
/// recovered messages, or `None` when recovery refused.
fn check_in_process(
    dir: &Path,
    what: &str,
    mutant: &[u8],
    original: &BTreeMap<Key, u64>,
    tally: &mut Tally,
) -> Option<BTreeMap<Key, u64>> {
    let input = dir.join("mutant.mcap");
    let output = dir.join("recovered.mcap");
    std::fs::write(&input, mutant).unwrap();
    let _ = std::fs::remove_file(&output);
    tally.inputs += 1;
    let result = catch_unwind(AssertUnwindSafe(|| recover_mcap(&input, &output)))
        .unwrap_or_else(|_| panic!("{what}: recover_mcap panicked"));
    match result {
        Ok(report) => {
            let bytes = std::fs::read(&output).unwrap();
            let got = messages_of(&bytes);
            let n: u64 = got.values().sum();
            assert_eq!(n, report.message_count, "{what}: report and file disagree");
            for (key, count) in &got {
                let had = original.get(key).copied().unwrap_or(0);
                assert!(
                    *count <= had,
                    "{what}: recovered a message that was never recorded ({} at {} ns, sequence \
                     {}, {} bytes; {count} copies, the original holds {had})",
                    key.0,
                    key.1,
                    key.3,
                    key.4.len()
                );
            }
            tally.recovered += 1;
            tally.messages_checked += n;
            tally.messages_dropped += report.dropped_message_count;
            Some(got)
        }
        Err(err) => {
            let text = err.to_string();
            assert!(!text.contains('\n'), "{what}: error not one line: {text}");
            if let RecoverError::Read(e) = &err
                && let ReadErrorKind::ParserPanicked { parser, .. } = e.kind()
            {
                // Our own code runs under "MCAP recovery"; only the mcap crate's parsers may
                // panic (in debug builds, on arithmetic overflow), and that is caught.
                assert_ne!(*parser, "MCAP recovery", "{what}: {text}");
                tally.caught_parser_panics += 1;
            }
            assert!(!output.exists(), "{what}: output left after {text}");
            assert!(
                !dir.join("recovered.mcap.partial").exists(),
                "{what}: partial output left after {text}"
            );
            tally.refused += 1;
            None
        }
    }
}

/// The real binary on `mutant`: exit 0 or 2, never a signal; one line on error; on success the
/// same messages as in-process.
fn check_binary(
    dir: &Path,
    what: &str,
    mutant: &[u8],
    in_process: &Option<BTreeMap<Key, u64>>,
    tally: &mut Tally,
) {
    let input = dir.join("bin-mutant.mcap");
    let output = dir.join("bin-recovered.mcap");
    std::fs::write(&input, mutant).unwrap();
    let _ = std::fs::remove_file(&output);
    let out = Command::new(env!("CARGO_BIN_EXE_eots"))
        .args(["bag", "recover", "--json", "--out"])
        .arg(&output)
        .arg(&input)
        .output()
        .expect("run eots");
    tally.binary_runs += 1;
    let stderr = String::from_utf8_lossy(&out.stderr);
    let code = out
        .status
        .code()
        .unwrap_or_else(|| panic!("{what}: eots died of a signal: {:?}; {stderr}", out.status));
    match code {
        0 => {
            let report: serde_json::Value =
                serde_json::from_slice(&out.stdout).expect("one JSON object");
            let got = messages_of(&std::fs::read(&output).unwrap());
            assert_eq!(
                report["message_count"].as_u64(),
                Some(got.values().sum::<u64>())
            );
            assert_eq!(
                Some(&got),
                in_process.as_ref(),
                "{what}: binary and library differ"
            );
        }
        2 => {
            let lines: Vec<&str> = stderr.lines().collect();
            assert_eq!(lines.len(), 1, "{what}: not one line: {stderr}");
            assert!(lines[0].starts_with("eots: error: "), "{what}: {stderr}");
            assert!(!stderr.contains("panicked"), "{what}: {stderr}");
            assert!(
                in_process.is_none(),
                "{what}: binary refused, library did not"
            );
            assert!(!output.exists(), "{what}: output left after {stderr}");
        }
        other => panic!("{what}: exit code {other}: {stderr}"),
    }
}

fn seeds(dir: &Path) -> Vec<Seed> {
    let mut seeds = Vec::new();
    for (name, compression, mutants) in [
        ("ours-zstd.mcap", ChunkCompression::Zstd, 500),
        ("ours-uncompressed.mcap", ChunkCompression::None, 500),
    ] {
        let path = dir.join(name);
        our_bag(&path, compression, 1500);
        seeds.push(Seed {
            name: name.into(),
            bytes: std::fs::read(&path).unwrap(),
            mutants,
        });
    }
    // rosbag2 (libmcap, chunks without CRCs) and the Go mcap library (zstd, with CRCs).
    for (relative, mutants) in [
        (
            "rosbag2-mcap/rosbag2_cpp_test_rosbag2_cpp_bags_topics_and_services.mcap",
            120,
        ),
        (
            "rosbag2-mcap/rosbag2_py_test_resources_mcap_talker_talker.mcap",
            120,
        ),
    ] {
        if let Some(path) = shared_file("recover_corpus", relative) {
            seeds.push(Seed {
                name: relative.into(),
                bytes: std::fs::read(&path).unwrap(),
                mutants,
            });
        }
    }
    seeds
}

#[test]
fn recover_never_invents_a_message_over_a_mutation_corpus() {
    let dir = scratch_dir("recover_corpus");
    let started = Instant::now();
    let mut tally = Tally::default();
    let seeds = seeds(&dir);
    // Which mutants also go through the binary: about 50 in all.
    let total: usize = seeds.iter().map(|s| s.mutants).sum();
    let binary_every = (total / 50).max(1);
    let mut index = 0usize;
    for (k, seed) in seeds.iter().enumerate() {
        let original = messages_of(&seed.bytes);
        let layout = layout(&seed.bytes);
        // The unmutated file comes back whole when its chunks carry CRCs.
        let whole = check_in_process(&dir, &seed.name, &seed.bytes, &original, &mut tally);
        let has_crcs = layout
            .chunk_fields
            .iter()
            .all(|f| u32_at(&seed.bytes, f[1]) != 0);
        if has_crcs {
            assert_eq!(whole.as_ref(), Some(&original), "{}: not whole", seed.name);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0000 + k as u64);
        let mut seed_recovered = 0u64;
        for m in 0..seed.mutants {
            let (mutant, how) = mutate(&mut rng, &seed.bytes, &layout);
            let what = format!("{} mutant {m} ({how})", seed.name);
            let got = check_in_process(&dir, &what, &mutant, &original, &mut tally);
            seed_recovered += got.as_ref().map_or(0, |g| g.values().sum());
            if index.is_multiple_of(binary_every) {
                check_binary(&dir, &what, &mutant, &got, &mut tally);
            }
            index += 1;
        }
        eprintln!(
            "{}: {} messages, {} mutants, {} messages recovered from them",
            seed.name,
            original.values().sum::<u64>(),
            seed.mutants,
            seed_recovered
        );
    }
    eprintln!(
        "recover corpus: {} inputs ({} recovered, {} refused, {} of them on a caught parser \
         panic), {} recovered messages checked byte for byte, {} dropped as unverifiable, {} \
         binary runs, {:.1} s",
        tally.inputs,
        tally.recovered,
        tally.refused,
        tally.caught_parser_panics,
        tally.messages_checked,
        tally.messages_dropped,
        tally.binary_runs,
        started.elapsed().as_secs_f64()
    );
    assert!(tally.inputs >= 1000, "{}", tally.inputs);
    assert!(tally.binary_runs >= 40);
    // The corpus must exercise recovery, not only refusals.
    assert!(
        tally.messages_checked > 100_000,
        "{}",
        tally.messages_checked
    );
}

/// rosbag2 writes no chunk CRCs: by default nothing of such a file is vouched for and nothing
/// is kept (the error says why); `keep_unverified` keeps it all, as recorded.
#[test]
fn chunks_without_crc_are_kept_only_when_asked() {
    let Some(path) = shared_file(
        "chunks_without_crc_are_kept_only_when_asked",
        "rosbag2-mcap/rosbag2_cpp_test_rosbag2_cpp_bags_topics_and_services.mcap",
    ) else {
        return;
    };
    let dir = scratch_dir("recover_no_crc");
    let out = dir.join("out.mcap");
    let original = messages_of(&std::fs::read(&path).unwrap());
    let n: u64 = original.values().sum();
    let err = recover_mcap(&path, &out).unwrap_err().to_string();
    assert!(
        err.contains("nothing recoverable")
            && err.contains(&format!("{n} messages in 1 chunk:"))
            && err.contains("no CRC"),
        "{err}"
    );
    assert!(!out.exists());
    let report = recover_mcap_with(
        &path,
        &out,
        &RecoverOptions {
            keep_unverified: true,
        },
    )
    .unwrap();
    assert_eq!(report.message_count, n);
    assert_eq!(report.unverified_messages_kept, n);
    assert_eq!(messages_of(&std::fs::read(&out).unwrap()), original);
    // The binary says the same.
    let refused = common::assert_refused(
        &[
            "bag".as_ref(),
            "recover".as_ref(),
            path.as_os_str(),
            "--out".as_ref(),
            out.with_extension("2.mcap").as_os_str(),
        ],
        &["no CRC", "--keep-unverified"],
    );
    eprintln!("{refused}");
}
