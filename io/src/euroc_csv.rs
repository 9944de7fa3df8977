//! EuRoC MAV `imu0.csv`: `#` header line(s), then `timestamp [ns], w_x, w_y, w_z [rad/s]`,
//! optionally followed by the accelerometer (ignored). Our own [`crate::write_rate_csv`]
//! writes the first four columns.
//!
//! Numbers are parsed with the standard library (`i64` for the timestamp, `f64` for rates), so
//! a value round-trips bit for bit. A last line without its newline is refused: a cut file's
//! last number could be cut short and still parse.

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use eots_core::series::RateSeries;

use crate::detect::io_error;
use crate::progress::Progress;
use crate::{ReadError, ReadErrorKind, ReadSeries};

/// The UTF-8 byte order mark, which some tools write at the start of a text file.
const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

pub(crate) fn read(path: &Path, progress: &mut Progress) -> Result<ReadSeries, ReadError> {
    let file = File::open(path).map_err(|err| io_error(path, err))?;
    let file_len = file.metadata().map_err(|err| io_error(path, err))?.len();
    read_from(path, file, file_len, progress)
}

/// Reads the CSV text from `source` (`file_len` bytes), `path` naming it in errors.
pub(crate) fn read_from(
    path: &Path,
    source: impl Read,
    file_len: u64,
    progress: &mut Progress,
) -> Result<ReadSeries, ReadError> {
    progress.set_total(file_len);
    let mut reader = BufReader::with_capacity(1 << 16, source);
    // ~65 bytes per EuRoC row with accelerometer; a rough guess only sizes the allocation.
    let mut series = RateSeries::with_capacity(usize::try_from(file_len / 48).unwrap_or(0));
    let mut line = Vec::new();
    let mut line_no: u64 = 0;
    let mut bytes_done: u64 = 0;
    let csv_error =
        |line: u64, problem: String| ReadError::new(path, ReadErrorKind::Csv { line, problem });
    loop {
        line.clear();
        let n = reader
            .read_until(b'\n', &mut line)
            .map_err(|err| io_error(path, err))?;
        if n == 0 {
            break;
        }
        line_no += 1;
        bytes_done += n as u64;
        // Spreadsheet tools save CSV with a UTF-8 byte order mark: it is not part of the text.
        if line_no == 1 && line.starts_with(UTF8_BOM) {
            line.drain(..UTF8_BOM.len());
        }
        if line.last() != Some(&b'\n') {
            if line.iter().all(u8::is_ascii_whitespace) {
                break;
            }
            return Err(csv_error(
                line_no,
                "last line has no newline: the file looks cut short (add a newline if it is complete)"
                    .to_string(),
            ));
        }
        let text = std::str::from_utf8(&line)
            .map_err(|_| csv_error(line_no, "not UTF-8 text".to_string()))?
            .trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let (t_ns, xyz) = parse_row(text).map_err(|problem| csv_error(line_no, problem))?;
        series.push(t_ns, xyz);
        if line_no.is_multiple_of(4096) {
            progress.update(bytes_done);
        }
    }
    progress.update(bytes_done);
    if series.is_empty() {
        return Err(ReadError::new(
            path,
            ReadErrorKind::NoSamples {
                what: "the CSV".to_string(),
            },
        ));
    }
    Ok(ReadSeries {
        source: "gyro (columns 2-4)".to_string(),
        series,
        notes: Vec::new(),
        messages: Vec::new(),
    })
}

fn parse_row(text: &str) -> Result<(i64, [f64; 3]), String> {
    let mut fields = text.split(',').map(str::trim);
    let mut next = |what: &str| {
        fields.next().ok_or_else(|| {
            format!(
                "too few columns ({} found, at least 4 needed: timestamp [ns], w_x, w_y, w_z [rad/s]); missing {what}",
                text.split(',').count()
            )
        })
    };
    let t_field = next("the timestamp")?;
    let names = ["w_x", "w_y", "w_z"];
    let mut raw = [""; 3];
    for (slot, name) in raw.iter_mut().zip(names) {
        *slot = next(name)?;
    }
    let t_ns = t_field.parse::<i64>().map_err(|_| {
        format!(
            "timestamp '{}' is not an integer number of nanoseconds",
            t_field.escape_debug()
        )
    })?;
    let mut xyz = [0.0; 3];
    for ((value, field), name) in xyz.iter_mut().zip(raw).zip(names) {
        *value = field
            .parse::<f64>()
            .map_err(|_| format!("{name} '{}' is not a number", field.escape_debug()))?;
    }
    Ok((t_ns, xyz))
}
