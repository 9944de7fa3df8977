//! EuRoC MAV `imu0.csv`: `#` header line(s), then `timestamp [ns], w_x, w_y, w_z [rad/s]`,
//! optionally followed by the accelerometer (ignored). Our own [`crate::write_rate_csv`]
//! writes the first four columns.
//!
//! Lines are split by the `csv` crate ([`crate::csv_lines`], which keeps the line numbers);
//! numbers are parsed with the standard library (`i64` for the timestamp, `f64` for rates), so
//! a value round-trips bit for bit. A last line without its newline is refused: a cut file's
//! last number could be cut short and still parse.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use csv::StringRecord;
use eots_core::series::RateSeries;

use crate::csv_lines::{CsvLine, CsvLineError, CsvLines};
use crate::detect::io_error;
use crate::progress::Progress;
use crate::{ReadError, ReadErrorKind, ReadSeries};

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
    let mut lines = CsvLines::new(source);
    // ~65 bytes per EuRoC row with accelerometer; a rough guess only sizes the allocation.
    let mut series = RateSeries::with_capacity(usize::try_from(file_len / 48).unwrap_or(0));
    let csv_error =
        |line: u64, problem: String| ReadError::new(path, ReadErrorKind::Csv { line, problem });
    let mut rows: u64 = 0;
    loop {
        let next = lines.next_line().map_err(|e| match e {
            CsvLineError::Io(err) => io_error(path, err),
            CsvLineError::NotUtf8 { line } => csv_error(line, "not UTF-8 text".to_string()),
        })?;
        let Some(row) = next else { break };
        if row.unterminated {
            return Err(csv_error(
                row.line,
                "last line has no newline: the file looks cut short (add a newline if it is complete)"
                    .to_string(),
            ));
        }
        let CsvLine::Fields(fields) = row.content else {
            continue;
        };
        let (t_ns, xyz) = parse_row(fields).map_err(|problem| csv_error(row.line, problem))?;
        series.push(t_ns, xyz);
        rows += 1;
        if rows.is_multiple_of(4096) {
            progress.update(lines.bytes_read());
        }
    }
    progress.update(lines.bytes_read());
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

fn parse_row(fields: &StringRecord) -> Result<(i64, [f64; 3]), String> {
    let mut cells = fields.iter();
    let mut next = |what: &str| {
        cells.next().ok_or_else(|| {
            format!(
                "too few columns ({} found, at least 4 needed: timestamp [ns], w_x, w_y, w_z [rad/s]); missing {what}",
                fields.len()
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
