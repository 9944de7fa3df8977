//! PX4 ULog: the gyro from `sensor_combined` or `vehicle_angular_velocity`, via `yule_log`'s
//! derive API (only the chosen topic's messages are decoded).
//!
//! `yule_log` treats an end of file inside a message as a normal end and hands out that last,
//! partly zero-filled message. A cut log must not yield an invented last sample, so the bytes
//! it reads pass through [`Framing`], which hands it whole messages only and tells us whether
//! the file ended on a message boundary (it also keeps `yule_log` from printing to stdout).

use std::cell::{Cell, RefCell};
use std::fs::File;
use std::io::{self, BufReader, Read};
use std::path::Path;
use std::rc::Rc;

use eots_core::series::RateSeries;
use yule_log::errors::ULogError;
use yule_log::model::msg::UlogMessage;

use crate::detect::io_error;
use crate::guard::guarded;
use crate::progress::{CountingReader, Progress};
use crate::{ReadError, ReadErrorKind, ReadSeries, UlogTopic};

// The derive macros name the enum `LoggedMessages` in the code they generate, so each stream
// lives in its own module.
#[allow(deprecated)]
mod sensor_combined {
    use yule_log::{ULogData, ULogMessages};

    #[derive(ULogData)]
    pub struct SensorCombined {
        pub timestamp: u64,
        pub gyro_rad: Vec<f32>,
    }

    #[derive(ULogMessages)]
    pub enum LoggedMessages {
        SensorCombined(SensorCombined),
        #[yule_log(forward_other)]
        Other(yule_log::model::msg::UlogMessage),
    }

    /// The stream as [`super::Item`]s (the generated iterator type is private to this module).
    pub(super) fn items<R: std::io::Read + 'static>(reader: R) -> super::Items {
        let stream = LoggedMessages::builder(reader)
            .forward_subscriptions(true)?
            .stream()?;
        Ok(Box::new(stream.map(|item| {
            item.map(|m| match m {
                LoggedMessages::SensorCombined(s) => super::Item::Sample {
                    t_us: s.timestamp,
                    xyz: s.gyro_rad,
                },
                LoggedMessages::Other(msg) => super::other(msg),
            })
        })))
    }
}

#[allow(deprecated)]
mod vehicle_angular_velocity {
    use yule_log::{ULogData, ULogMessages};

    #[derive(ULogData)]
    pub struct VehicleAngularVelocity {
        pub timestamp: u64,
        /// When the gyro sample behind this estimate was taken (PX4 v1.11 and later).
        pub timestamp_sample: Option<u64>,
        pub xyz: Vec<f32>,
    }

    #[derive(ULogMessages)]
    pub enum LoggedMessages {
        VehicleAngularVelocity(VehicleAngularVelocity),
        #[yule_log(forward_other)]
        Other(yule_log::model::msg::UlogMessage),
    }

    /// The stream as [`super::Item`]s, stamped with `timestamp_sample` when present.
    pub(super) fn items<R: std::io::Read + 'static>(reader: R) -> super::Items {
        let stream = LoggedMessages::builder(reader)
            .forward_subscriptions(true)?
            .stream()?;
        Ok(Box::new(stream.map(|item| {
            item.map(|m| match m {
                LoggedMessages::VehicleAngularVelocity(v) => super::Item::Sample {
                    t_us: v.timestamp_sample.unwrap_or(v.timestamp),
                    xyz: v.xyz,
                },
                LoggedMessages::Other(msg) => super::other(msg),
            })
        })))
    }
}

type Items = Result<Box<dyn Iterator<Item = Result<Item, ULogError>>>, ULogError>;

/// A sample, or another message (whose subscription name we note), or nothing of interest.
enum Item {
    Sample {
        t_us: u64,
        xyz: Vec<f32>,
    },
    Subscription(String),
    /// `incompat_flags[0]` with bits beyond "data appended" set: the spec says not to read on.
    UnknownIncompatFlags(u8),
    Other,
}

fn other(msg: UlogMessage) -> Item {
    match msg {
        UlogMessage::AddSubscription(sub) if sub.multi_id > 0 => {
            Item::Subscription(format!("{}[{}]", unrename(sub.message_name), sub.multi_id))
        }
        UlogMessage::AddSubscription(sub) => Item::Subscription(unrename(sub.message_name)),
        // yule_log refuses unknown bits in bytes 1-7 only; bit 0 of byte 0 is "data appended".
        UlogMessage::FlagBits(flags) if flags.incompat_flags[0] & !1 != 0 => {
            Item::UnknownIncompatFlags(flags.incompat_flags[0])
        }
        _ => Item::Other,
    }
}

pub(crate) fn read(
    path: &Path,
    topic: UlogTopic,
    progress: &mut Progress,
) -> Result<ReadSeries, ReadError> {
    let file = File::open(path).map_err(|err| io_error(path, err))?;
    let file_len = file.metadata().map_err(|err| io_error(path, err))?.len();
    read_from(path, file, file_len, topic, progress)
}

/// Reads the ULog from `source` (`file_len` bytes), `path` naming it in errors.
pub(crate) fn read_from(
    path: &Path,
    source: impl Read + 'static,
    file_len: u64,
    topic: UlogTopic,
    progress: &mut Progress,
) -> Result<ReadSeries, ReadError> {
    progress.set_total(file_len);
    let (framed, end) = Framing::new(BufReader::with_capacity(1 << 16, source));
    let (source, bytes_read) = CountingReader::new(framed);
    let fail = |kind: ReadErrorKind| ReadError::new(path, kind);
    let ulog_error = |err: ULogError| match err {
        ULogError::Io(io) => io_error(path, io),
        ULogError::InvalidFieldName(_) | ULogError::TypeMismatch(_) => {
            fail(ReadErrorKind::UlogField {
                stream: topic.topic_name().to_string(),
                problem: format!("not the PX4 layout this tool reads ({err})"),
            })
        }
        other => fail(ReadErrorKind::Ulog(other.to_string())),
    };

    let items = guarded("ULog", || match topic {
        UlogTopic::SensorCombined => sensor_combined::items(source),
        UlogTopic::VehicleAngularVelocity => vehicle_angular_velocity::items(source),
    });
    // A refused format ends the stream the parser sees, so it comes first.
    let cut = |end: &StreamEnd| {
        if let Some(problem) = end.refused() {
            return Some(fail(ReadErrorKind::Ulog(problem)));
        }
        end.truncated_at().map(|at| {
            fail(ReadErrorKind::Ulog(format!(
                "file ends inside a message at byte {at}: it is cut short"
            )))
        })
    };
    let mut items = match items.map_err(fail)? {
        Ok(items) => items,
        Err(err) => return Err(cut(&end).unwrap_or_else(|| ulog_error(err))),
    };

    let mut series = RateSeries::default();
    let mut logged: Vec<String> = Vec::new();
    let mut count: u64 = 0;
    while let Some(item) = guarded("ULog", || items.next()).map_err(fail)? {
        let item = match item {
            Ok(item) => item,
            Err(err) => return Err(cut(&end).unwrap_or_else(|| ulog_error(err))),
        };
        match item {
            Item::Sample { t_us, xyz } => {
                let field_problem = |problem: String| {
                    fail(ReadErrorKind::UlogField {
                        stream: topic.to_string(),
                        problem,
                    })
                };
                let t_ns = i64::try_from(t_us)
                    .ok()
                    .and_then(|us| us.checked_mul(1000))
                    .ok_or_else(|| {
                        field_problem(format!(
                            "message {count}: timestamp {t_us} us is out of range"
                        ))
                    })?;
                let [x, y, z] = xyz.as_slice() else {
                    return Err(field_problem(format!(
                        "message {count} has {} values, expected 3",
                        xyz.len()
                    )));
                };
                series.push(t_ns, [f64::from(*x), f64::from(*y), f64::from(*z)]);
                count += 1;
            }
            Item::Subscription(name) => logged.push(name),
            Item::UnknownIncompatFlags(bits) => {
                return Err(fail(ReadErrorKind::Ulog(format!(
                    "incompat_flags[0] = {bits:#04x} sets bits this reader does not know; the ULog format says such a log must not be read"
                ))));
            }
            Item::Other => {}
        }
        progress.update(bytes_read.get());
    }
    if let Some(err) = cut(&end) {
        return Err(err);
    }
    if series.is_empty() {
        logged.sort();
        logged.dedup();
        return Err(fail(ReadErrorKind::UlogTopicMissing {
            wanted: topic.topic_name().to_string(),
            available: logged,
        }));
    }
    Ok(ReadSeries {
        source: topic.to_string(),
        series,
        notes: Vec::new(),
        messages: Vec::new(),
    })
}

/// Where a ULog byte stream ended, shared between the reader and whoever owns it.
#[derive(Clone)]
pub(crate) struct StreamEnd(Rc<EndState>);

#[derive(Default)]
pub(crate) struct EndState {
    truncated_at: Cell<Option<u64>>,
    refused: RefCell<Option<String>>,
}

impl StreamEnd {
    /// The offset where the file ended inside a message, if it did.
    pub fn truncated_at(&self) -> Option<u64> {
        self.0.truncated_at.get()
    }

    /// Why the stream was ended at a format definition no ULog message could hold, if it was.
    pub fn refused(&self) -> Option<String> {
        self.0.refused.borrow().clone()
    }
}

/// Most bytes a ULog message holds: its size is a u16.
const MAX_MESSAGE_BYTES: u64 = u16::MAX as u64;

/// What is wrong with a format definition (`name:type[n] field;...`, the body of an `F`
/// message), if its arrays or its fields together need more bytes than any message can hold.
/// `yule_log` reserves an array's stated length when it parses a message of the format, so
/// `float[4294967295] gyro_rad` would reserve 17 GB: such a format is refused before it is
/// parsed. Nested types count at least a byte per element.
fn format_problem(definition: &[u8]) -> Option<String> {
    let text = String::from_utf8_lossy(definition);
    let (name, fields) = text.split_once(':')?;
    let mut total: u64 = 0;
    for field in fields.split(';').map(str::trim).filter(|f| !f.is_empty()) {
        let (type_part, field_name) = field.split_once(char::is_whitespace).unwrap_or((field, ""));
        let (base, count) = match type_part.split_once('[') {
            Some((base, rest)) => {
                let Ok(count) = rest.trim_end_matches(']').trim().parse::<u64>() else {
                    continue; // not a number: the parser says what is wrong
                };
                (base, count)
            }
            None => (type_part, 1),
        };
        let element: u64 = match base {
            "int8_t" | "uint8_t" | "bool" | "char" => 1,
            "int16_t" | "uint16_t" => 2,
            "int32_t" | "uint32_t" | "float" => 4,
            "int64_t" | "uint64_t" | "double" => 8,
            _ => 1,
        };
        let bytes = count.saturating_mul(element);
        let shown = |s: &str| s.escape_debug().to_string();
        if bytes > MAX_MESSAGE_BYTES {
            return Some(format!(
                "format '{}': field '{}' is {count} x {} ({bytes} bytes), more than a ULog \
                 message holds ({MAX_MESSAGE_BYTES} bytes)",
                shown(name),
                shown(field_name.trim()),
                shown(base)
            ));
        }
        total = total.saturating_add(bytes);
    }
    (total > MAX_MESSAGE_BYTES).then(|| {
        format!(
            "format '{}' needs at least {total} bytes per message, more than a ULog message \
             holds ({MAX_MESSAGE_BYTES} bytes)",
            name.escape_debug()
        )
    })
}

/// Size of the ULog file header: 7 magic bytes, a version byte, a u64 start time.
const FILE_HEADER_LEN: u64 = 16;

/// `yule_log` prints a line to stdout for every format whose name contains this (a debugging
/// leftover), which would corrupt our CLI's output. We rename it where it is defined and
/// subscribed (`F` and `A` messages), consistently, so the parser never sees the word.
const NOISY: &[u8] = b"heartbeat";
const RENAMED: &[u8] = b"heartbeaT";

/// Undoes [`RENAMED`] in a subscription name shown to the user.
fn unrename(name: String) -> String {
    name.replace("heartbeaT", "heartbeat")
}

/// A reader that hands the ULog parser whole messages only (the 16-byte file header, then
/// messages of a u16 size, a u8 type and `size` bytes). A message the file ends inside of is
/// withheld and recorded in [`StreamEnd`], so the parser sees a clean end and we report the cut.
pub(crate) struct Framing<R> {
    inner: R,
    message: Vec<u8>,
    served: usize,
    offset: u64,
    started: bool,
    end: StreamEnd,
}

impl<R: Read> Framing<R> {
    pub fn new(inner: R) -> (Self, StreamEnd) {
        let end = StreamEnd(Rc::new(EndState::default()));
        (
            Framing {
                inner,
                message: Vec::with_capacity(1 << 16),
                served: 0,
                offset: 0,
                started: false,
                end: end.clone(),
            },
            end,
        )
    }

    /// Appends up to `n` bytes to `message`; fewer only at the end of the file.
    fn take(&mut self, n: u64) -> io::Result<u64> {
        let got = (&mut self.inner).take(n).read_to_end(&mut self.message)? as u64;
        self.offset += got;
        Ok(got)
    }

    /// Loads the next whole message (or the file header) into `message`; leaves it empty at
    /// the end of the file or at a cut.
    fn fill(&mut self) -> io::Result<()> {
        self.message.clear();
        self.served = 0;
        if self.end.truncated_at().is_some() || self.end.refused().is_some() {
            return Ok(());
        }
        let complete = if !self.started {
            self.started = true;
            self.take(FILE_HEADER_LEN)? == FILE_HEADER_LEN
        } else {
            match self.take(3)? {
                0 => return Ok(()),
                3 => {
                    let size = u64::from(u16::from_le_bytes([self.message[0], self.message[1]]));
                    let kind = self.message[2];
                    let complete = self.take(size)? == size;
                    if complete
                        && kind == b'F'
                        && let Some(problem) = format_problem(&self.message[3..])
                    {
                        *self.end.0.refused.borrow_mut() = Some(problem);
                        self.message.clear();
                        return Ok(());
                    }
                    if complete && (kind == b'F' || kind == b'A') {
                        rename_noisy(&mut self.message[3..]);
                    }
                    complete
                }
                _ => false,
            }
        };
        if !complete {
            self.end.0.truncated_at.set(Some(self.offset));
            self.message.clear();
        }
        Ok(())
    }
}

fn rename_noisy(bytes: &mut [u8]) {
    let mut i = 0;
    while i + NOISY.len() <= bytes.len() {
        if &bytes[i..i + NOISY.len()] == NOISY {
            bytes[i..i + NOISY.len()].copy_from_slice(RENAMED);
            i += NOISY.len();
        } else {
            i += 1;
        }
    }
}

impl<R: Read> Read for Framing<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        if self.served == self.message.len() {
            self.fill()?;
        }
        let n = buf.len().min(self.message.len() - self.served);
        buf[..n].copy_from_slice(&self.message[self.served..self.served + n]);
        self.served += n;
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What the parser would see, and where the cut was recorded.
    fn pass(bytes: &[u8]) -> (Vec<u8>, Option<u64>) {
        let (mut framed, end) = Framing::new(bytes);
        let mut seen = Vec::new();
        framed.read_to_end(&mut seen).expect("in-memory read");
        (seen, end.truncated_at())
    }

    #[test]
    fn framing_withholds_a_cut_message_and_records_the_cut() {
        let mut log = vec![0u8; 16];
        log.extend([2, 0, b'I', 0xaa, 0xbb]); // a 2-byte message
        log.extend([0, 0, b'L']); // an empty message
        assert_eq!(pass(&log), (log.clone(), None));
        assert_eq!(pass(&log[..16]), (log[..16].to_vec(), None));
        assert_eq!(pass(&log[..21]), (log[..21].to_vec(), None));
        for cut in [1, 15] {
            assert_eq!(
                pass(&log[..cut]),
                (Vec::new(), Some(cut as u64)),
                "cut at {cut}"
            );
        }
        for cut in [17, 18, 19, 20] {
            assert_eq!(
                pass(&log[..cut]),
                (log[..16].to_vec(), Some(cut as u64)),
                "cut at {cut}"
            );
        }
        for cut in [22, 23] {
            assert_eq!(
                pass(&log[..cut]),
                (log[..21].to_vec(), Some(cut as u64)),
                "cut at {cut}"
            );
        }
    }

    #[test]
    fn formats_no_message_can_hold_are_refused() {
        let ok = b"sensor_combined:uint64_t timestamp;float[3] gyro_rad;uint8_t[16383] pad;";
        assert_eq!(format_problem(ok), None);
        let huge =
            format_problem(b"sensor_combined:uint64_t timestamp;float[4294967295] gyro_rad;")
                .expect("refused");
        assert!(
            huge.contains("'gyro_rad'") && huge.contains("17179869180 bytes"),
            "{huge}"
        );
        // Each field fits, together they do not.
        let wide = format_problem(b"wide:double[8000] a;double[8000] b;").expect("refused");
        assert!(wide.contains("128000 bytes"), "{wide}");
        // A nested type counts a byte per element at least; u64 overflow saturates.
        assert!(format_problem(b"n:other_t[70000] x;").is_some());
        assert!(format_problem(b"n:uint64_t[18446744073709551615] x;").is_some());
        // Not a number: left for the parser to refuse.
        assert_eq!(format_problem(b"n:float[abc] x;"), None);
        // The framing stops at such a format and says why.
        let mut log = vec![0u8; 16];
        let format = b"sensor_combined:uint64_t timestamp;float[4294967295] gyro_rad;";
        log.extend((format.len() as u16).to_le_bytes());
        log.push(b'F');
        log.extend(format);
        log.extend([2, 0, b'I', 0xaa, 0xbb]);
        let (mut framed, end) = Framing::new(log.as_slice());
        let mut seen = Vec::new();
        framed.read_to_end(&mut seen).expect("in-memory read");
        assert_eq!(seen, log[..16].to_vec());
        assert!(end.refused().is_some());
        assert_eq!(end.truncated_at(), None);
    }

    #[test]
    fn heartbeat_is_renamed_in_formats_and_subscriptions_only() {
        let mut log = vec![0u8; 16];
        let format = b"heartbeat:uint64_t timestamp;";
        log.extend((format.len() as u16).to_le_bytes());
        log.push(b'F');
        log.extend(format);
        let info = b"heartbeat";
        log.extend((info.len() as u16).to_le_bytes());
        log.push(b'I');
        log.extend(info);
        let (seen, cut) = pass(&log);
        assert_eq!(cut, None);
        let text = String::from_utf8_lossy(&seen);
        assert!(text.contains("heartbeaT:uint64_t"), "{text}");
        assert!(text.ends_with("Iheartbeat"), "{text}");
        assert_eq!(unrename("heartbeaT".to_string()), "heartbeat");
    }
}
