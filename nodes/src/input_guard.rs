//! What every subscriber refuses before it acts on a sample: values that are not finite (or
//! beyond what the sensor can measure), and stamps that go backwards or jump far ahead. One bad sample (a glitch, a stray publisher) is
//! refused and changes nothing; a stream that really moved to another timeline (a driver
//! restart, a looped replay) is followed again once a few samples in a row agree with it.

use crate::params::{self, ParamSpec};

/// Samples in a row, each after the last and within the jump limit of it, that make a new
/// timeline the stream's own.
pub const CONFIRM_SAMPLES: u32 = 3;

/// The parameter every guarded subscriber declares.
pub fn max_jump_param() -> ParamSpec {
    params::double(
        "max_stamp_jump_s",
        1.0,
        "refuse a sample stamped further than this past the last one, s",
    )
    .range(1e-3, 1e6)
}

/// Why a sample was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    NotFinite,
    OutOfRange,
    NotIncreasing,
    JumpAhead,
}

impl Refusal {
    pub fn as_str(self) -> &'static str {
        match self {
            Refusal::NotFinite => "NaN/Inf value",
            Refusal::OutOfRange => "value beyond the sensor's range",
            Refusal::NotIncreasing => "stamp not after the last",
            Refusal::JumpAhead => "stamp jumps ahead",
        }
    }
}

/// The checks of one input stream.
#[derive(Debug, Clone)]
pub struct StampGuard {
    max_jump_ns: i64,
    /// Largest magnitude a value may have.
    max_abs: f64,
    last_ns: Option<i64>,
    /// A timeline other than the accepted one: its last stamp and how many samples agree.
    candidate: Option<(i64, u32)>,
    refused: u64,
}

/// What [`StampGuard::check`] decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Accept,
    /// Accepted as the first of a new timeline the stream moved to (worth a log line).
    Resynced,
    Refuse(Refusal),
}

impl StampGuard {
    pub fn new(max_jump_s: f64) -> Self {
        StampGuard {
            max_jump_ns: (max_jump_s * 1e9) as i64,
            max_abs: f64::INFINITY,
            last_ns: None,
            candidate: None,
            refused: 0,
        }
    }

    /// Samples refused so far.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    /// Whether the latest refusal should be logged: the 1st, 2nd, 4th, 8th... so a flood of
    /// bad samples cannot flood the log.
    pub fn should_warn(&self) -> bool {
        self.refused.is_power_of_two()
    }

    pub fn set_max_jump(&mut self, max_jump_s: f64) {
        self.max_jump_ns = (max_jump_s * 1e9) as i64;
    }

    /// Refuse values larger than `max_abs` in magnitude (a sensor's full scale).
    pub fn set_max_abs(&mut self, max_abs: f64) {
        self.max_abs = max_abs;
    }

    /// [`check`](Self::check), with the log line a node gives: the stream followed to a new
    /// timeline, or the refusal (throttled). `what` names the stream, e.g. `gyro sample`.
    pub fn admit(
        &mut self,
        node: &crate::runtime::RosNode,
        what: &str,
        stamp_ns: i64,
        values: &[f64],
    ) -> Verdict {
        let verdict = self.check(stamp_ns, values);
        match verdict {
            Verdict::Accept => {}
            Verdict::Resynced => node.warn(&format!(
                "{what} stamps moved to a new timeline at {:.3} s: followed",
                stamp_ns as f64 * 1e-9
            )),
            Verdict::Refuse(why) if self.should_warn() => node.warn(&format!(
                "{what} refused ({}); {} so far",
                why.as_str(),
                self.refused
            )),
            Verdict::Refuse(_) => {}
        }
        verdict
    }

    pub fn check(&mut self, stamp_ns: i64, values: &[f64]) -> Verdict {
        let verdict = self.judge(stamp_ns, values);
        if let Verdict::Refuse(_) = verdict {
            self.refused += 1;
        }
        verdict
    }

    fn judge(&mut self, stamp_ns: i64, values: &[f64]) -> Verdict {
        if !values.iter().all(|v| v.is_finite()) {
            return Verdict::Refuse(Refusal::NotFinite);
        }
        if values.iter().any(|v| v.abs() > self.max_abs) {
            return Verdict::Refuse(Refusal::OutOfRange);
        }
        let follows = |last: i64| stamp_ns > last && stamp_ns - last <= self.max_jump_ns;
        let Some(last) = self.last_ns else {
            self.last_ns = Some(stamp_ns);
            return Verdict::Accept;
        };
        if follows(last) {
            self.last_ns = Some(stamp_ns);
            self.candidate = None;
            return Verdict::Accept;
        }
        let agreeing = match self.candidate {
            Some((c, n)) if follows(c) => n + 1,
            _ => 1,
        };
        if agreeing >= CONFIRM_SAMPLES {
            self.last_ns = Some(stamp_ns);
            self.candidate = None;
            return Verdict::Resynced;
        }
        self.candidate = Some((stamp_ns, agreeing));
        Verdict::Refuse(if stamp_ns <= last {
            Refusal::NotIncreasing
        } else {
            Refusal::JumpAhead
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    #[test]
    fn glitches_are_refused_and_change_nothing() {
        let mut g = StampGuard::new(1.0);
        assert_eq!(g.check(0, &[0.0]), Verdict::Accept);
        assert_eq!(g.check(MS, &[1.0]), Verdict::Accept);
        assert_eq!(
            g.check(2 * MS, &[f64::NAN]),
            Verdict::Refuse(Refusal::NotFinite)
        );
        assert_eq!(
            g.check(3 * MS, &[f64::INFINITY]),
            Verdict::Refuse(Refusal::NotFinite)
        );
        assert_eq!(g.check(MS, &[0.0]), Verdict::Refuse(Refusal::NotIncreasing));
        assert_eq!(
            g.check(3_600_000 * MS, &[0.0]),
            Verdict::Refuse(Refusal::JumpAhead)
        );
        // The stream goes on where it was, unaffected by the spike.
        assert_eq!(g.check(4 * MS, &[0.0]), Verdict::Accept);
        g.set_max_abs(34.9);
        assert_eq!(
            g.check(5 * MS, &[-35.0]),
            Verdict::Refuse(Refusal::OutOfRange)
        );
        assert_eq!(g.check(6 * MS, &[34.0]), Verdict::Accept);
        assert_eq!(g.refused(), 5);
        assert!(!g.should_warn()); // the 5th: not logged
    }

    #[test]
    fn a_stream_that_moved_is_followed_after_three_agreeing_samples() {
        let mut g = StampGuard::new(1.0);
        for k in 0..10 {
            assert_eq!(g.check(1000 * MS + k * MS, &[0.0]), Verdict::Accept);
        }
        // Restarted from an earlier time (a looped replay): two refused, the third adopted.
        assert_eq!(g.check(0, &[0.0]), Verdict::Refuse(Refusal::NotIncreasing));
        assert_eq!(g.check(MS, &[0.0]), Verdict::Refuse(Refusal::NotIncreasing));
        assert_eq!(g.check(2 * MS, &[0.0]), Verdict::Resynced);
        assert_eq!(g.check(3 * MS, &[0.0]), Verdict::Accept);
        // Jumped far ahead and stayed there: the same.
        let far = 10_000_000 * MS;
        assert_eq!(g.check(far, &[0.0]), Verdict::Refuse(Refusal::JumpAhead));
        assert_eq!(
            g.check(far + MS, &[0.0]),
            Verdict::Refuse(Refusal::JumpAhead)
        );
        assert_eq!(g.check(far + 2 * MS, &[0.0]), Verdict::Resynced);
    }

    #[test]
    fn alternating_bad_stamps_never_take_over() {
        let mut g = StampGuard::new(0.01);
        let mut t = 0;
        for k in 0..100 {
            t += MS;
            assert_eq!(g.check(t, &[0.0]), Verdict::Accept, "good sample {k}");
            // A stray publisher far in the future, interleaved: never three in a row.
            let v = g.check(1_000_000 * MS + k * MS, &[0.0]);
            assert_eq!(v, Verdict::Refuse(Refusal::JumpAhead), "stray sample {k}");
        }
        assert_eq!(g.refused(), 100);
    }
}
