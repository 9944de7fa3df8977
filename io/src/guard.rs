//! Catching panics of third-party parsers at our boundary, so a corrupt file is an error.
//!
//! `mcap` can panic on some corrupt inputs (e.g. an arithmetic overflow when a record inside an
//! uncompressed chunk claims more bytes than the chunk holds); we cannot fix that in the
//! dependency, so each call into a parser goes through [`guarded`]; the caller gets a
//! [`ReadErrorKind::ParserPanicked`]. The default panic hook would still print the panic to
//! stderr; a binary that promises one-line errors calls [`silence_parser_panics`] once.

use std::any::Any;
use std::cell::Cell;
use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::ReadErrorKind;

thread_local! {
    /// How many [`guarded`] calls are running on this thread.
    static GUARD_DEPTH: Cell<u32> = const { Cell::new(0) };
}

/// Install a panic hook that stays quiet for panics [`guarded`] will turn into errors, and
/// reports every other panic (our own bugs) through the previous hook as before.
pub fn silence_parser_panics() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if GUARD_DEPTH.with(Cell::get) == 0 {
            previous(info);
        }
    }));
}

/// Runs `f`, turning a panic into [`ReadErrorKind::ParserPanicked`]. The parser's state is not
/// trusted afterwards: callers stop using it on error.
pub(crate) fn guarded<T>(parser: &'static str, f: impl FnOnce() -> T) -> Result<T, ReadErrorKind> {
    GUARD_DEPTH.with(|d| d.set(d.get() + 1));
    let result = catch_unwind(AssertUnwindSafe(f));
    GUARD_DEPTH.with(|d| d.set(d.get() - 1));
    result.map_err(|payload| ReadErrorKind::ParserPanicked {
        parser,
        message: panic_text(payload.as_ref()),
    })
}

fn panic_text(payload: &(dyn Any + Send)) -> String {
    if let Some(text) = payload.downcast_ref::<&str>() {
        (*text).to_string()
    } else if let Some(text) = payload.downcast_ref::<String>() {
        text.clone()
    } else {
        "panic without a message".to_string()
    }
}
