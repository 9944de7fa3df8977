//! What the controller acts on: fresh gyro samples only (never a publisher's history), ramped
//! in from the first one; rate commands within their limit.

use std::time::Duration;

/// Gaps between acted-on gyro samples longer than this (5 periods at 1 kHz) are listed in the
/// stats.
pub(crate) const GAP_LISTED: Duration = Duration::from_millis(5);

/// A pause of the controller's own loop longer than this is listed (its wait is 5 ms).
pub(crate) const PAUSE_LISTED: Duration = Duration::from_millis(10);

/// Which gyro samples are fresh enough to act on.
#[derive(Debug, Default)]
pub(crate) struct Freshness {
    /// Stamp of the first fresh sample: where the start ramp begins.
    pub(crate) first_ns: Option<i64>,
    /// Samples not acted on for their age.
    pub(crate) stale: u64,
}

impl Freshness {
    /// Whether a sample stamped `stamp_ns` may be acted on at `now_ns`: at most `max_age_ns`
    /// old. Samples stamped after now (another clock a little ahead) are taken.
    pub(crate) fn admit(&mut self, stamp_ns: i64, now_ns: i64, max_age_ns: i64) -> bool {
        if now_ns.saturating_sub(stamp_ns) > max_age_ns {
            self.stale += 1;
            return false;
        }
        self.first_ns.get_or_insert(stamp_ns);
        true
    }
}

/// The factor on the rate error `ramp_s` after joining a loop at `first_ns`: 0 → 1, linear.
pub(crate) fn start_ramp(stamp_ns: i64, first_ns: i64, ramp_s: f64) -> f64 {
    if ramp_s <= 0.0 {
        return 1.0;
    }
    ((stamp_ns - first_ns) as f64 * 1e-9 / ramp_s).clamp(0.0, 1.0)
}

/// A rate command `[pan, tilt]` rad/s, finite and within `max_rad_s` on each axis.
pub(crate) fn check_rate_command(data: &[f64], max_rad_s: f64) -> Result<[f64; 2], String> {
    let [pan, tilt] = data else {
        return Err(format!(
            "it must be [pan, tilt] rad/s, got {} values",
            data.len()
        ));
    };
    for v in [pan, tilt] {
        if !v.is_finite() || v.abs() > max_rad_s {
            return Err(format!(
                "{v} rad/s is not finite or beyond max_rate_command_rad_s = {max_rad_s}"
            ));
        }
    }
    Ok([*pan, *tilt])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    pub(crate) fn rate_commands_beyond_the_limit_or_shape_are_refused() {
        assert_eq!(check_rate_command(&[0.5, -1.0], 1.0), Ok([0.5, -1.0]));
        assert!(
            check_rate_command(&[1.01, 0.0], 1.0)
                .unwrap_err()
                .contains("beyond")
        );
        assert!(check_rate_command(&[0.0, f64::NAN], 1.0).is_err());
        assert!(check_rate_command(&[0.0, -f64::INFINITY], 1e3).is_err());
        assert!(
            check_rate_command(&[0.1], 1.0)
                .unwrap_err()
                .contains("[pan, tilt]")
        );
        assert!(check_rate_command(&[0.1, 0.1, 0.1], 1.0).is_err());
    }

    #[test]
    pub(crate) fn only_fresh_samples_are_acted_on_and_the_ramp_starts_at_the_first() {
        let mut f = Freshness::default();
        let now = 10_000_000_000;
        // Seconds of history a transient-local publisher kept: none of it.
        for k in 0..1997 {
            assert!(!f.admit(now - 2_000_000_000 + k * 1_000_000, now, 3_000_000));
        }
        assert_eq!(f.stale, 1997);
        assert_eq!(f.first_ns, None);
        assert!(f.admit(now - 2_999_999, now, 3_000_000));
        assert!(
            f.admit(now + 500_000, now, 3_000_000),
            "a clock slightly ahead"
        );
        assert_eq!(f.first_ns, Some(now - 2_999_999));
        assert!(!f.admit(now - 1, now, 0), "sim time: older than /clock");
        assert_eq!(start_ramp(0, 0, 0.1), 0.0);
        assert!((start_ramp(50_000_000, 0, 0.1) - 0.5).abs() < 1e-12);
        assert_eq!(start_ramp(500_000_000, 0, 0.1), 1.0);
        assert_eq!(start_ramp(0, 0, 0.0), 1.0);
    }
}
