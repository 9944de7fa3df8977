//! `recover_mcap`: an MCAP cut short anywhere (SIGKILL, power loss) gives back every complete
//! chunk as a valid file; a complete one comes back whole; a damaged one gives back what its
//! CRCs vouch for, and says what it dropped and why.

use crate::common;

use eots_io::{BagWriter, BagWriterOptions, ImuMcapWriter, OfferedQos, RecoverError, recover_mcap};
use eots_msgs::RosMessage;
use eots_msgs::std_msgs::Header;
use eots_testkit::scratch_dir;

fn bag(path: &std::path::Path, n: usize) {
    let mut w = ImuMcapWriter::new(path, "/imu", "imu0").unwrap();
    for i in 0..n {
        w.write(i as i64 * 1_000_000, [i as f64, 0.5, -1.0])
            .unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn a_complete_file_comes_back_whole() {
    let dir = scratch_dir("recover_complete");
    let (input, output) = (dir.join("a.mcap"), dir.join("b.mcap"));
    bag(&input, 50_000);
    let r = recover_mcap(&input, &output).unwrap();
    assert!(r.input_was_complete);
    assert_eq!(r.stopped_because, None);
    assert_eq!(r.message_count, 50_000);
    let a = common::read_default(&input).unwrap().series;
    let b = common::read_default(&output).unwrap().series;
    common::assert_bit_identical(&a, &b, "recovered");
}

/// `recover run.mcap.partial --out run.mcap`: the output's work file is the input's own name.
/// It used to truncate the input before reading it, then remove it as a failed output.
#[test]
fn recovering_a_partial_into_its_own_final_name_keeps_the_input() {
    let dir = scratch_dir("recover_own_name");
    let full = dir.join("full.mcap");
    bag(&full, 50_000);
    let bytes = std::fs::read(&full).unwrap();
    let partial = dir.join("run.mcap.partial");
    let cut = &bytes[..bytes.len() * 3 / 4];
    std::fs::write(&partial, cut).unwrap();
    let output = dir.join("run.mcap");
    let r = recover_mcap(&partial, &output).unwrap();
    assert!(r.message_count > 30_000, "{}", r.message_count);
    assert_eq!(std::fs::read(&partial).unwrap(), cut, "the input changed");
    let got = common::read_default(&output).unwrap().series;
    assert_eq!(got.t_ns.len() as u64, r.message_count);
    assert!(!dir.join("run.recovering.mcap").exists());
    assert!(!dir.join("run.recovering.mcap.partial").exists());
}

#[test]
fn a_file_cut_anywhere_gives_back_its_complete_chunks() {
    let dir = scratch_dir("recover_cut");
    let input = dir.join("full.mcap");
    bag(&input, 50_000); // several 1 MiB chunks
    let bytes = std::fs::read(&input).unwrap();
    let original = common::read_default(&input).unwrap().series;
    let mut last = 0;
    for percent in [5, 30, 55, 80, 99] {
        let cut = dir.join(format!("cut{percent}.mcap.partial"));
        std::fs::write(&cut, &bytes[..bytes.len() * percent / 100]).unwrap();
        let fixed = dir.join(format!("fixed{percent}.mcap"));
        let r = recover_mcap(&cut, &fixed).unwrap();
        assert!(!r.input_was_complete);
        assert!(r.stopped_because.is_some());
        assert!(
            r.message_count >= last,
            "{percent} %: fewer messages than a shorter cut"
        );
        last = r.message_count;
        // A valid file holding exactly the first messages of the original.
        let got = common::read_default(&fixed).unwrap().series;
        assert_eq!(got.t_ns.len() as u64, r.message_count);
        assert_eq!(got.t_ns[..], original.t_ns[..got.t_ns.len()]);
        assert_eq!(
            got.rate_rad_s[0][..],
            original.rate_rad_s[0][..got.t_ns.len()]
        );
    }
    assert!(
        last > 40_000,
        "99 % of the file should keep most messages, kept {last}"
    );
}

#[test]
fn several_topics_and_their_qos_survive() {
    let dir = scratch_dir("recover_topics");
    let input = dir.join("multi.mcap");
    let mut w = BagWriter::create(&input, BagWriterOptions::default()).unwrap();
    let a = w
        .add_topic::<Header>("/a", OfferedQos::reliable(7).transient_local())
        .unwrap();
    let b = w
        .add_topic::<Header>("/b", OfferedQos::SENSOR_DATA)
        .unwrap();
    for i in 0..1000 {
        let h = Header {
            stamp: Default::default(),
            frame_id: format!("f{i}"),
        };
        w.write(a, i, i, &h).unwrap();
        w.write(b, i, i, &h).unwrap();
    }
    w.finish().unwrap();
    let output = dir.join("out.mcap");
    let r = recover_mcap(&input, &output).unwrap();
    assert_eq!(r.messages.get("/a"), Some(&1000));
    assert_eq!(r.messages.get("/b"), Some(&1000));
    let original = std::fs::read(&input).unwrap();
    let copy = std::fs::read(&output).unwrap();
    // Same records (schemas, channels with QoS metadata, messages) in the same layout.
    assert_eq!(original, copy);
}

#[test]
fn what_is_not_an_mcap_is_refused_in_one_line() {
    let dir = scratch_dir("recover_bad");
    let out = dir.join("out.mcap");
    let garbage = dir.join("garbage.mcap");
    std::fs::write(&garbage, b"not an mcap at all").unwrap();
    let e = recover_mcap(&garbage, &out).unwrap_err();
    assert!(matches!(e, RecoverError::NotMcap { .. }), "{e}");
    let only_magic = dir.join("magic.mcap");
    std::fs::write(&only_magic, mcap::MAGIC).unwrap();
    let e = recover_mcap(&only_magic, &out).unwrap_err().to_string();
    assert!(
        e.contains("nothing recoverable") && !e.contains('\n'),
        "{e}"
    );
    let e = recover_mcap(&dir.join("missing.mcap"), &out)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no such file"), "{e}");
    assert!(!out.exists() && !dir.join("out.mcap.partial").exists());
}

// --- what recovery keeps of a damaged file, and why --------------------------------------------

use std::collections::BTreeMap;
use std::path::Path;

use eots_io::{ChunkCompression, DropReason, RecoverOptions, recover_mcap_with};

/// (topic, log time, publish time, sequence, data) of every message of a complete MCAP.
fn messages_of(path: &Path) -> Vec<(String, u64, u64, u32, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let topic = m.channel.topic.clone();
            (
                topic,
                m.log_time,
                m.publish_time,
                m.sequence,
                m.data.into_owned(),
            )
        })
        .collect()
}

/// Two topics in small uncompressed chunks, so a chunk's bytes can be changed in place.
fn small_chunk_bag(path: &Path) {
    let options = BagWriterOptions {
        compression: ChunkCompression::None,
        chunk_size: 4096,
        ..BagWriterOptions::default()
    };
    let mut w = BagWriter::create(path, options).unwrap();
    let a = w.add_topic::<Header>("/a", OfferedQos::default()).unwrap();
    let b = w.add_topic::<Header>("/b", OfferedQos::default()).unwrap();
    for i in 0..2000 {
        let h = Header {
            stamp: Default::default(),
            frame_id: format!("frame{i:05}"),
        };
        w.write(if i % 3 == 0 { b } else { a }, i, i, &h).unwrap();
    }
    w.finish().unwrap();
}

/// Offsets of the top-level chunk records: (record start, CRC field).
fn chunks(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if bytes[pos] == 0x06 {
            out.push((pos, pos + 9 + 24));
        }
        if bytes[pos] == 0x02 {
            break;
        }
        pos += 9 + len;
    }
    out
}

fn dropped(r: &eots_io::RecoveryReport, reason: DropReason) -> (u64, u64) {
    r.dropped
        .iter()
        .find(|d| d.reason == reason)
        .map_or((0, 0), |d| (d.chunks, d.messages))
}

/// Before, a chunk's messages were copied before its CRC was checked, and reading stopped
/// there: a changed byte became a message that was never recorded. Now the chunk is checked
/// first and dropped, and every chunk after it is still recovered.
#[test]
fn a_chunk_that_fails_its_crc_is_dropped_whole_and_the_rest_kept() {
    let dir = scratch_dir("recover_crc_mismatch");
    let input = dir.join("in.mcap");
    small_chunk_bag(&input);
    let original = messages_of(&input);
    let mut bytes = std::fs::read(&input).unwrap();
    let chunk_list = chunks(&bytes);
    assert!(chunk_list.len() > 10, "{} chunks", chunk_list.len());
    // Change one frame_id character in the middle of the third chunk; its CRC is now stale.
    let (start, _) = chunk_list[2];
    let (next, _) = chunk_list[3];
    let at = start + (next - start) / 2;
    let target = (at..next).find(|&i| bytes[i] == b'e').unwrap(); // in "frame"
    bytes[target] = b'E';
    let damaged = dir.join("damaged.mcap");
    std::fs::write(&damaged, &bytes).unwrap();
    let out = dir.join("out.mcap");
    let r = recover_mcap(&damaged, &out).unwrap();
    let got = messages_of(&out);
    assert!(
        got.iter().all(|m| original.contains(m)),
        "a message was invented"
    );
    let (chunks_dropped, messages_dropped) = dropped(&r, DropReason::ChunkCrcMismatch);
    assert_eq!(chunks_dropped, 1);
    assert!(messages_dropped > 10, "{messages_dropped}");
    assert_eq!(r.message_count + messages_dropped, original.len() as u64);
    assert_eq!(r.chunks_read, chunk_list.len() as u64);
    assert_eq!(r.chunks_kept, r.chunks_read - 1);
    assert!(r.input_was_complete, "the file itself is whole");
    // Sequence numbers are kept as recorded, so a gap shows where the chunk was.
    assert_eq!(
        got,
        original
            .iter()
            .filter(|m| got.contains(m))
            .cloned()
            .collect::<Vec<_>>()
    );
}

/// A chunk CRC of 0 means "not computed": nothing vouches for the chunk, so by default its
/// messages are not kept; `keep_unverified` keeps them and counts them.
#[test]
fn a_chunk_without_crc_is_kept_only_when_asked() {
    let dir = scratch_dir("recover_no_crc");
    let input = dir.join("in.mcap");
    small_chunk_bag(&input);
    let original = messages_of(&input);
    let mut bytes = std::fs::read(&input).unwrap();
    let (_, crc_at) = chunks(&bytes)[4];
    bytes[crc_at..crc_at + 4].copy_from_slice(&[0; 4]);
    let no_crc = dir.join("no_crc.mcap");
    std::fs::write(&no_crc, &bytes).unwrap();
    let out = dir.join("out.mcap");
    let strict = recover_mcap(&no_crc, &out).unwrap();
    let (chunks_dropped, messages_dropped) = dropped(&strict, DropReason::ChunkWithoutCrc);
    assert_eq!(chunks_dropped, 1);
    assert_eq!(
        strict.message_count + messages_dropped,
        original.len() as u64
    );
    // Zeroing the CRC changed the data section, so its own CRC no longer vouches for it.
    assert!(!strict.data_section_crc_verified);
    let keep = RecoverOptions {
        keep_unverified: true,
    };
    let lenient = recover_mcap_with(&no_crc, &out, &keep).unwrap();
    assert_eq!(lenient.message_count, original.len() as u64);
    assert_eq!(lenient.unverified_messages_kept, messages_dropped);
    assert_eq!(messages_of(&out), original);
}

/// An MCAP without chunks has no chunk CRC at all; the data section CRC of a complete file
/// vouches for its records. Damaged, nothing does, and nothing is kept.
#[test]
fn records_outside_chunks_are_kept_when_the_data_section_crc_vouches_for_them() {
    let dir = scratch_dir("recover_unchunked");
    let input = dir.join("unchunked.mcap");
    let mut w = mcap::WriteOptions::new()
        .use_chunks(false)
        .profile("ros2")
        .create(std::io::BufWriter::new(
            std::fs::File::create(&input).unwrap(),
        ))
        .unwrap();
    let schema = w
        .add_schema(
            "std_msgs/msg/Header",
            "ros2msg",
            Header::ros2msg_schema().as_bytes(),
        )
        .unwrap();
    let channel = w
        .add_channel(schema, "/beat", "cdr", &Default::default())
        .unwrap();
    for i in 0..100u32 {
        let h = Header {
            stamp: Default::default(),
            frame_id: format!("f{i}"),
        };
        let data = eots_msgs::encode_cdr(&h);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: 1000 + 7 * i, // not 0, 1, 2...: recovery keeps them as they are
            log_time: u64::from(i) * 10,
            publish_time: u64::from(i) * 10 + 1,
        };
        w.write_to_known_channel(&header, &data).unwrap();
    }
    w.finish().unwrap();
    drop(w);
    let original = messages_of(&input);
    let out = dir.join("out.mcap");
    let r = recover_mcap(&input, &out).unwrap();
    assert!(r.data_section_crc_verified);
    assert_eq!(r.message_count, 100);
    assert_eq!(messages_of(&out), original);
    // One byte of one message changed: the data section CRC fails, nothing vouches.
    let mut bytes = std::fs::read(&input).unwrap();
    let at = bytes.windows(3).position(|w| w == b"f42").unwrap();
    bytes[at + 1] = b'9';
    let damaged = dir.join("damaged.mcap");
    std::fs::write(&damaged, &bytes).unwrap();
    let out2 = dir.join("out2.mcap");
    let err = recover_mcap(&damaged, &out2).unwrap_err().to_string();
    assert!(
        err.contains("nothing recoverable") && err.contains("outside any chunk"),
        "{err}"
    );
    assert!(!out2.exists());
    // An existing file at the output path is left alone when recovery fails.
    assert_eq!(messages_of(&out), original);
    recover_mcap(&damaged, &out).unwrap_err();
    assert_eq!(messages_of(&out), original);
}

/// A channel must name a schema a verified record defines, carry CDR and have a topic name a
/// ROS 2 bag accepts; otherwise its messages are dropped and the channel is named.
#[test]
fn channels_a_bag_cannot_hold_are_refused_by_name() {
    let dir = scratch_dir("recover_bad_channels");
    let input = dir.join("channels.mcap");
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(None)
        .create(std::io::BufWriter::new(
            std::fs::File::create(&input).unwrap(),
        ))
        .unwrap();
    let schema = w
        .add_schema(
            "std_msgs/msg/Header",
            "ros2msg",
            Header::ros2msg_schema().as_bytes(),
        )
        .unwrap();
    let good = w
        .add_channel(schema, "/good", "cdr", &Default::default())
        .unwrap();
    let json = w
        .add_channel(schema, "/json", "json", &Default::default())
        .unwrap();
    let no_schema = w
        .add_channel(0, "/untyped", "cdr", &Default::default())
        .unwrap();
    let bad_name = w
        .add_channel(schema, "/bad name", "cdr", &Default::default())
        .unwrap();
    let data = eots_msgs::encode_cdr(&Header::default());
    for (i, ch) in [good, json, no_schema, bad_name].into_iter().enumerate() {
        for k in 0..5u64 {
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: k as u32,
                log_time: 100 * i as u64 + k,
                publish_time: 100 * i as u64 + k,
            };
            w.write_to_known_channel(&header, &data).unwrap();
        }
    }
    w.finish().unwrap();
    drop(w);
    let out = dir.join("out.mcap");
    let r = recover_mcap(&input, &out).unwrap();
    assert_eq!(r.messages, BTreeMap::from([("/good".to_string(), 5)]));
    assert_eq!(dropped(&r, DropReason::ChannelRefused), (0, 15));
    let refused = r.channels_refused.join("; ");
    for needle in ["/json", "json", "/untyped", "no schema", "/bad name"] {
        assert!(refused.contains(needle), "{needle}: {refused}");
    }
    // A channel naming a schema no record defines (the schema record's id changed, and the
    // chunk CRC recomputed as a writer with that bug would): refused, not guessed.
    let bytes = std::fs::read(&input).unwrap();
    let mut renamed = bytes.clone();
    let at = renamed
        .windows(19)
        .position(|w| w == b"std_msgs/msg/Header")
        .unwrap();
    // Schema record body: id (u16), then the name's u32 length, then the name.
    let id_at = at - 4 - 2;
    renamed[id_at] = 9;
    fix_chunk_crcs(&mut renamed);
    let unknown = dir.join("unknown_schema.mcap");
    std::fs::write(&unknown, &renamed).unwrap();
    let err = recover_mcap(&unknown, &dir.join("none.mcap"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("20 messages")
            && err.contains("/good (1): names schema 1, which no verified record defines"),
        "{err}"
    );
}

/// Recomputes the CRC of every uncompressed chunk, as a writer would have.
fn fix_chunk_crcs(bytes: &mut [u8]) {
    for (start, crc_at) in chunks(bytes) {
        let body = start + 9;
        let name_len = u32::from_le_bytes(bytes[body + 28..body + 32].try_into().unwrap());
        assert_eq!(name_len, 0, "only for uncompressed chunks");
        let stored_at = body + 32;
        let stored = u64::from_le_bytes(bytes[stored_at..stored_at + 8].try_into().unwrap());
        let data = &bytes[stored_at + 8..stored_at + 8 + stored as usize];
        let crc = crc32(data);
        bytes[crc_at..crc_at + 4].copy_from_slice(&crc.to_le_bytes());
    }
}

fn crc32(data: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A record length beyond what follows, or beyond any sane size, ends recovery there, cleanly:
/// no allocation of it (it used to abort: "memory allocation of 1486142570505 bytes failed").
#[test]
fn absurd_record_lengths_end_recovery_cleanly() {
    let dir = scratch_dir("recover_lengths");
    let input = dir.join("in.mcap");
    small_chunk_bag(&input);
    let bytes = std::fs::read(&input).unwrap();
    let (start, _) = chunks(&bytes)[5];
    let out = dir.join("out.mcap");
    for len in [1_486_142_570_505u64, u64::MAX, bytes.len() as u64] {
        let mut b = bytes.clone();
        b[start + 1..start + 9].copy_from_slice(&len.to_le_bytes());
        let p = dir.join("long.mcap");
        std::fs::write(&p, &b).unwrap();
        let r = recover_mcap(&p, &out).unwrap();
        let why = r.stopped_because.unwrap();
        assert!(why.contains(&format!("claims {len} bytes")), "{why}");
        assert_eq!(r.chunks_read, 5, "the chunks before it");
    }
    // Within the file, but beyond the limit: a sparse file of 300 MB.
    let mut b = bytes[..start].to_vec();
    b.push(0x06);
    b.extend((eots_io::MAX_RECORD_BYTES + 1).to_le_bytes());
    let p = dir.join("huge.mcap");
    std::fs::write(&p, &b).unwrap();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&p)
        .unwrap()
        .set_len(300 << 20)
        .unwrap();
    let r = recover_mcap(&p, &out).unwrap();
    let why = r.stopped_because.unwrap();
    assert!(why.contains("beyond the 268435456-byte limit"), "{why}");
}
