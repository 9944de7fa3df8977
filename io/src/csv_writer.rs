//! The disturbance as CSV, in EuRoC's column layout, so [`crate::read_flight_log`] and any
//! EuRoC tooling read it back. Rates are printed with Rust's shortest round-trip formatting:
//! reading the file back gives the same bits.

use std::fmt::Write as _;
use std::fs::File;
use std::path::Path;

use eots_core::series::RateSeries;

use crate::WriteError;
use crate::partial::partial_path;

/// EuRoC's header, a `#` comment line of the four column names.
const HEADER: [&str; 4] = [
    "#timestamp [ns]",
    "w_RS_S_x [rad s^-1]",
    "w_RS_S_y [rad s^-1]",
    "w_RS_S_z [rad s^-1]",
];

/// Writes `series` as `timestamp [ns], w_x, w_y, w_z [rad/s]` rows under a `#` header.
///
/// The file appears at `path` only once complete: it is written beside it and renamed.
pub fn write_rate_csv(path: &Path, series: &RateSeries) -> Result<(), WriteError> {
    let n = series.t_ns.len();
    if series.rate_rad_s.iter().any(|axis| axis.len() != n) {
        return Err(WriteError::InvalidSeries {
            path: path.to_path_buf(),
            what: format!(
                "{} timestamps but {}/{}/{} rates",
                n,
                series.rate_rad_s[0].len(),
                series.rate_rad_s[1].len(),
                series.rate_rad_s[2].len()
            ),
        });
    }
    let partial = partial_path(path);
    let io = |source| WriteError::Io {
        path: path.to_path_buf(),
        source,
    };
    let result = (|| {
        let mut out = csv::Writer::from_writer(File::create(&partial)?);
        out.write_record(HEADER)?;
        let [x, y, z] = &series.rate_rad_s;
        let mut field = String::new();
        for i in 0..n {
            out.write_field(series.t_ns[i].to_string())?;
            for axis in [x, y, z] {
                // `{:?}` is the shortest string that parses back to the same f64 (with an
                // exponent for tiny or huge values, where `{}` would print hundreds of digits).
                field.clear();
                let _ = write!(field, "{:?}", axis[i]);
                out.write_field(&field)?;
            }
            out.write_record(None::<&[u8]>)?;
        }
        let file = out.into_inner().map_err(|err| err.into_error())?;
        file.sync_all()?;
        std::fs::rename(&partial, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    result.map_err(io)
}
