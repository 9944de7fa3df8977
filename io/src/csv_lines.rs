//! CSV text as lines a person can be told about: the `csv` crate splits the records, this
//! module says which line of the file each one is on.
//!
//! Our CSV files (EuRoC `imu0.csv`, `eots identify` experiments) carry `#` comment lines and may
//! have blank lines, a UTF-8 byte order mark (spreadsheet tools write one) and CRLF line ends.
//! csv's own record position points at the first comment or blank line skipped *before* a
//! record (a bad header on line 3 after two comments is "line 1"), so comments are not left to
//! csv: every physical line is a record (terminator `\n`, no quoting, any number of fields), and
//! a record's line is read from the reader's position *after* it, which counts every newline.

use std::io::{self, Read};

use csv::{ReaderBuilder, StringRecord, Terminator, Trim};

/// One non-blank line.
pub enum CsvLine<'a> {
    /// A line whose first non-blank character is `#`: its text after the `#`, trimmed.
    Comment(String),
    /// Any other line: its comma-separated fields, each trimmed.
    Fields(&'a StringRecord),
}

/// Why a line could not be read.
#[derive(Debug)]
pub enum CsvLineError {
    Io(io::Error),
    NotUtf8 { line: u64 },
}

/// Lines of CSV text from `source`, blank ones skipped.
pub struct CsvLines<R: Read> {
    rdr: csv::Reader<Tail<R>>,
    record: StringRecord,
}

/// A line as [`CsvLines::next_line`] gives it.
pub struct NumberedLine<'a> {
    /// 1-based line number in the file.
    pub line: u64,
    /// The line ended at the end of the file, not with a newline: a cut file's last number
    /// could be cut short and still parse.
    pub unterminated: bool,
    pub content: CsvLine<'a>,
}

impl<R: Read> CsvLines<R> {
    pub fn new(source: R) -> Self {
        let rdr = ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .quoting(false)
            // `\n` only, so that `\r` of a CRLF line stays in its last field and is trimmed:
            // csv's CRLF terminator would also end a record at a lone `\r`.
            .terminator(Terminator::Any(b'\n'))
            // Unicode whitespace, as `str::trim`.
            .trim(Trim::All)
            .buffer_capacity(1 << 16)
            .from_reader(Tail::new(source));
        CsvLines {
            rdr,
            record: StringRecord::new(),
        }
    }

    /// Bytes of the source consumed so far (for progress).
    pub fn bytes_read(&self) -> u64 {
        self.rdr.position().byte()
    }

    /// The next non-blank line, or `None` at the end of the text.
    pub fn next_line(&mut self) -> Result<Option<NumberedLine<'_>>, CsvLineError> {
        loop {
            let read = self.rdr.read_record(&mut self.record);
            let after = self.rdr.position().clone();
            // At the end of the source with its last byte not a newline: this record is the
            // unterminated last line, and the position has not counted a newline after it.
            let tail = self.rdr.get_ref();
            let unterminated =
                tail.at_end() && after.byte() == tail.consumed && !tail.ends_in_newline();
            let line = if unterminated {
                after.line()
            } else {
                after.line().saturating_sub(1)
            };
            match read {
                Ok(false) => return Ok(None),
                Ok(true) => {}
                Err(e) => {
                    return Err(match e.into_kind() {
                        csv::ErrorKind::Io(err) => CsvLineError::Io(err),
                        _ => CsvLineError::NotUtf8 { line },
                    });
                }
            }
            if self.record.iter().all(str::is_empty) {
                continue;
            }
            let content = match self.record.get(0).and_then(|f| f.strip_prefix('#')) {
                Some(_) => {
                    let text = self.record.iter().collect::<Vec<_>>().join(",");
                    CsvLine::Comment(text[1..].trim().to_string())
                }
                None => CsvLine::Fields(&self.record),
            };
            return Ok(Some(NumberedLine {
                line,
                unterminated,
                content,
            }));
        }
    }
}

/// The source as csv reads it: a leading UTF-8 byte order mark dropped, and what was read
/// remembered (how much, its last byte, whether the end was reached).
struct Tail<R> {
    inner: R,
    started: bool,
    consumed: u64,
    last: Option<u8>,
    end: bool,
}

/// The UTF-8 byte order mark.
const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

impl<R: Read> Tail<R> {
    fn new(inner: R) -> Self {
        Tail {
            inner,
            started: false,
            consumed: 0,
            last: None,
            end: false,
        }
    }

    fn at_end(&self) -> bool {
        self.end
    }

    fn ends_in_newline(&self) -> bool {
        self.last == Some(b'\n')
    }
}

impl<R: Read> Read for Tail<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if !self.started {
            self.started = true;
            // Read until 3 bytes are in (or the source ends), to see a byte order mark whole.
            let mut head = [0u8; 3];
            let mut n = 0;
            while n < 3 {
                match self.inner.read(&mut head[n..]) {
                    Ok(0) => break,
                    Ok(k) => n += k,
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                    Err(e) => return Err(e),
                }
            }
            let keep = if head[..n] == *UTF8_BOM {
                &[][..]
            } else {
                &head[..n]
            };
            if keep.is_empty() && n < 3 {
                self.end = true;
                return Ok(0);
            }
            if !keep.is_empty() {
                let k = keep.len().min(buf.len());
                buf[..k].copy_from_slice(&keep[..k]);
                // csv reads into a 64 KiB buffer: a head that does not fit is not expected, but
                // must not be lost.
                if k < keep.len() {
                    return Err(io::Error::other("CSV read buffer smaller than 3 bytes"));
                }
                self.consumed += k as u64;
                self.last = Some(keep[k - 1]);
                return Ok(k);
            }
        }
        let n = self.inner.read(buf)?;
        if n == 0 && !buf.is_empty() {
            self.end = true;
        } else if n > 0 {
            self.consumed += n as u64;
            self.last = Some(buf[n - 1]);
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (line, unterminated, what) of every line csv_lines gives for `text`.
    fn lines(text: &[u8]) -> Vec<(u64, bool, String)> {
        let mut out = Vec::new();
        let mut lines = CsvLines::new(text);
        while let Some(l) = lines.next_line().unwrap() {
            let what = match l.content {
                CsvLine::Comment(c) => format!("#{c}"),
                CsvLine::Fields(f) => f.iter().collect::<Vec<_>>().join("|"),
            };
            out.push((l.line, l.unterminated, what));
        }
        out
    }

    #[test]
    fn each_line_is_numbered_as_in_the_file() {
        let text = b"# one\n  # two, with a comma\n\nrecord,test\n \n1 , 2\n";
        assert_eq!(
            lines(text),
            [
                (1, false, "#one".to_string()),
                (2, false, "#two,with a comma".to_string()),
                (4, false, "record|test".to_string()),
                (6, false, "1|2".to_string()),
            ]
        );
    }

    #[test]
    fn crlf_bom_and_a_cut_last_line() {
        let text = b"\xEF\xBB\xBF# c\r\n\r\na,b\r\nc,d";
        assert_eq!(
            lines(text),
            [
                (1, false, "#c".to_string()),
                (3, false, "a|b".to_string()),
                (4, true, "c|d".to_string()),
            ]
        );
        // Blank after the last newline is no line; a BOM alone is an empty text.
        assert_eq!(lines(b"a\n  "), [(1, false, "a".to_string())]);
        assert!(lines(b"\xEF\xBB\xBF").is_empty());
        assert!(lines(b"").is_empty());
        // A BOM not at the start is text.
        assert_eq!(lines(b"a\n\xEF\xBB\xBFb\n")[1].2, "\u{feff}b");
    }

    #[test]
    fn a_line_that_is_not_utf8_is_named() {
        let mut lines = CsvLines::new(&b"# ok\n\nx,\xff\n"[..]);
        assert!(matches!(lines.next_line(), Ok(Some(_))));
        match lines.next_line() {
            Err(CsvLineError::NotUtf8 { line }) => assert_eq!(line, 3),
            _ => panic!("line 3 is not UTF-8"),
        }
    }

    #[test]
    fn a_source_read_one_byte_at_a_time_reads_alike() {
        struct Trickle<'a>(&'a [u8]);
        impl Read for Trickle<'_> {
            fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
                let Some((&b, rest)) = self.0.split_first() else {
                    return Ok(0);
                };
                buf[0] = b;
                self.0 = rest;
                Ok(1)
            }
        }
        let text = b"\xEF\xBB\xBF# c\n1,2\n\n3,4";
        let mut a = Vec::new();
        let mut lines = CsvLines::new(Trickle(text));
        while let Some(l) = lines.next_line().unwrap() {
            a.push((l.line, l.unterminated));
        }
        assert_eq!(a, [(1, false), (2, false), (4, true)]);
    }
}
