//! Throttled progress reporting, so a callback that redraws a bar is not called per message.

use std::cell::Cell;
use std::io::{self, Read};
use std::rc::Rc;

pub(crate) struct Progress<'a> {
    callback: &'a mut dyn FnMut(u64, u64),
    total: u64,
    /// Work finished in earlier files of a split bag.
    base: u64,
    done: u64,
    last_reported: u64,
}

impl<'a> Progress<'a> {
    pub fn new(callback: &'a mut dyn FnMut(u64, u64)) -> Self {
        Progress {
            callback,
            total: 0,
            base: 0,
            done: 0,
            last_reported: 0,
        }
    }

    /// Sets the total amount of work (bytes or messages), 0 when unknown.
    pub fn set_total(&mut self, total: u64) {
        self.total = total;
    }

    /// Marks the work done so far as finished, for the next file of a bag to count on from.
    pub fn next_file(&mut self) {
        self.base = self.done;
    }

    /// Work done within the current file.
    pub fn update(&mut self, done_in_file: u64) {
        self.done = self.base.saturating_add(done_in_file);
        // About 500 calls over a known total, or one per 256 KiB/messages otherwise.
        let step = if self.total > 0 {
            (self.total / 500).max(1)
        } else {
            256 * 1024
        };
        if self.done >= self.last_reported.saturating_add(step) {
            self.last_reported = self.done;
            (self.callback)(self.done, self.total);
        }
    }

    /// The final call: everything known is done.
    pub fn finish(&mut self) {
        let done = if self.total > 0 {
            self.total
        } else {
            self.done
        };
        (self.callback)(done, self.total);
    }
}

/// Counts the bytes pulled through a reader that something else owns.
pub(crate) struct CountingReader<R> {
    inner: R,
    count: Rc<Cell<u64>>,
}

impl<R: Read> CountingReader<R> {
    pub fn new(inner: R) -> (Self, Rc<Cell<u64>>) {
        let count = Rc::new(Cell::new(0));
        (
            CountingReader {
                inner,
                count: Rc::clone(&count),
            },
            count,
        )
    }
}

impl<R: Read> Read for CountingReader<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.count.set(self.count.get() + n as u64);
        Ok(n)
    }
}
