//! Frequency bands of the paper's standardization (§2.2, Eq. 1).
//!
//! The analysis range `0..fmax` is cut by repeatedly taking the 3/4 point of what remains:
//! 100, 75, 56.25, … down to about 0.1 Hz, then 0. The bands are therefore narrow at low
//! frequency (0.03 Hz wide near 0.1 Hz) and wide at high frequency (25 Hz at the top), which
//! resolves the slow attitude motion of the drone that dominates LOS error.

use serde::{Deserialize, Serialize};

/// How band edges are rounded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EdgeRounding {
    /// Edges are exactly `fmax * ratio^k`.
    #[default]
    Exact,
    /// Edges rounded to two decimals, as printed in Table 1 of the paper (0.1, 0.13, 0.18, …,
    /// 10.01, 13.35, …). Use it to reproduce the paper's table, not for new analyses.
    Paper,
}

/// The rule that produces the band edges.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BandRule {
    /// Top of the analysed range, Hz (paper: 100).
    pub fmax_hz: f64,
    /// The descent stops at the last edge not below this, Hz (paper: 0.1).
    pub fmin_hz: f64,
    /// Each edge is this fraction of the one above (paper: 3/4).
    pub ratio: f64,
    #[serde(default)]
    pub rounding: EdgeRounding,
}

impl Default for BandRule {
    fn default() -> Self {
        BandRule {
            fmax_hz: 100.0,
            fmin_hz: 0.1,
            ratio: 0.75,
            rounding: EdgeRounding::Exact,
        }
    }
}

/// Edges closer than this to `fmin` (relative) still count as reaching it, so that `fmin = 0.1`
/// keeps `100 * 0.75^24 = 0.1003` exactly as the paper does.
const FMIN_TOLERANCE: f64 = 0.01;

/// Most bands a band rule makes (and so a profile may hold): the sines of Eq. 3 cost
/// bands × samples.
pub const MAX_BANDS: usize = 1000;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BandError {
    #[error("band rule: fmax_hz must be finite and > 0 (got {0})")]
    BadFmax(f64),
    #[error("band rule: fmin_hz must be finite, > 0 and below fmax_hz (got {0})")]
    BadFmin(f64),
    #[error("band rule: ratio must be in (0, 1) (got {0})")]
    BadRatio(f64),
    #[error(
        "band rule: {0} bands is more than the {MAX_BANDS} allowed; raise fmin_hz or lower ratio"
    )]
    TooManyBands(usize),
    #[error("band rule: paper rounding merges edges below 0.01 Hz; use exact rounding")]
    RoundingCollapses,
}

/// One frequency band: `(lower_hz, selected_hz]` with the paper's Eq. 1 quantities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// Lower edge, Hz (the previous selected frequency; 0 for the first band).
    pub lower_hz: f64,
    /// Upper edge: the paper's "selected frequency", Hz.
    pub selected_hz: f64,
}

impl Band {
    /// Eq. 1: midpoint of the band.
    pub fn representative_hz(&self) -> f64 {
        (self.selected_hz + self.lower_hz) / 2.0
    }

    /// Eq. 1: width of the band.
    pub fn bandwidth_hz(&self) -> f64 {
        self.selected_hz - self.lower_hz
    }
}

impl BandRule {
    pub fn validate(&self) -> Result<(), BandError> {
        if !(self.fmax_hz.is_finite() && self.fmax_hz > 0.0) {
            return Err(BandError::BadFmax(self.fmax_hz));
        }
        if !(self.fmin_hz.is_finite() && self.fmin_hz > 0.0 && self.fmin_hz < self.fmax_hz) {
            return Err(BandError::BadFmin(self.fmin_hz));
        }
        if !(self.ratio > 0.0 && self.ratio < 1.0) {
            return Err(BandError::BadRatio(self.ratio));
        }
        Ok(())
    }

    /// Band edges in ascending order, starting with 0 and ending with `fmax_hz`.
    pub fn edges_hz(&self) -> Result<Vec<f64>, BandError> {
        self.validate()?;
        let mut descending = vec![self.fmax_hz];
        let mut k = 1;
        loop {
            // Power of the ratio rather than repeated multiplication, so that edge k is exactly
            // fmax * ratio^k however many bands there are.
            let edge = self.fmax_hz * self.ratio.powi(k);
            if edge < self.fmin_hz * (1.0 - FMIN_TOLERANCE) {
                break;
            }
            descending.push(edge);
            k += 1;
            if descending.len() > MAX_BANDS {
                return Err(BandError::TooManyBands(descending.len()));
            }
        }
        if self.rounding == EdgeRounding::Paper {
            for e in &mut descending {
                *e = (*e * 100.0).round() / 100.0;
            }
            if descending.windows(2).any(|w| w[1] >= w[0] || w[1] <= 0.0) {
                return Err(BandError::RoundingCollapses);
            }
        }
        descending.push(0.0);
        descending.reverse();
        Ok(descending)
    }

    /// The bands in ascending frequency.
    pub fn bands(&self) -> Result<Vec<Band>, BandError> {
        let edges = self.edges_hz()?;
        Ok(edges
            .windows(2)
            .map(|w| Band {
                lower_hz: w[0],
                selected_hz: w[1],
            })
            .collect())
    }
}

/// Eq. 2 of the paper: the peak amplitude of the sine that carries a band's power,
/// `A = sqrt(P · BW) · sqrt(2)`, with `P` in (rad/s)²/Hz and `BW` in Hz, `A` in rad/s.
pub fn peak_amplitude(averaged_power: f64, bandwidth_hz: f64) -> f64 {
    (averaged_power * bandwidth_hz).sqrt() * std::f64::consts::SQRT_2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_rule_gives_25_bands_by_the_three_quarter_rule() {
        let edges = BandRule::default().edges_hz().unwrap();
        assert_eq!(edges.len(), 26);
        assert_eq!(edges[0], 0.0);
        assert_eq!(edges[25], 100.0);
        for (i, e) in edges[1..].iter().rev().enumerate() {
            assert_eq!(*e, 100.0 * 0.75f64.powi(i as i32));
        }
        assert!((edges[1] - 0.100_339_1).abs() < 1e-6);
        assert_eq!(edges[24], 75.0);
        assert_eq!(edges[23], 56.25);
    }

    #[test]
    fn paper_rounding_reproduces_table1_edges() {
        let rule = BandRule {
            rounding: EdgeRounding::Paper,
            ..BandRule::default()
        };
        let edges = rule.edges_hz().unwrap();
        let printed_low = [0.0, 0.1, 0.13, 0.18, 0.24];
        assert_eq!(&edges[..5], &printed_low);
        let printed_high = [10.01, 13.35, 17.8, 23.73, 31.64, 42.19, 56.25, 75.0, 100.0];
        assert_eq!(&edges[17..], &printed_high);
        assert!(edges.contains(&1.0));
        let bands = rule.bands().unwrap();
        // Table 1 row "10.01 | 8.76 | 2.5" and "0.13 | 0.115 | 0.03".
        let b = bands.iter().find(|b| b.selected_hz == 10.01).unwrap();
        assert!((b.representative_hz() - 8.76).abs() < 1e-12);
        assert!((b.bandwidth_hz() - 2.5).abs() < 1e-12);
        let b = bands.iter().find(|b| b.selected_hz == 0.13).unwrap();
        assert!((b.representative_hz() - 0.115).abs() < 1e-12);
        assert!((b.bandwidth_hz() - 0.03).abs() < 1e-12);
    }

    #[test]
    fn other_ratios_and_limits_follow_the_same_rule() {
        let rule = BandRule {
            fmax_hz: 50.0,
            fmin_hz: 1.0,
            ratio: 0.5,
            rounding: EdgeRounding::Exact,
        };
        let edges = rule.edges_hz().unwrap();
        assert_eq!(edges, vec![0.0, 1.5625, 3.125, 6.25, 12.5, 25.0, 50.0]);
    }

    #[test]
    fn invalid_rules_are_refused() {
        let bad = |r: BandRule| r.edges_hz().is_err();
        assert!(bad(BandRule {
            ratio: 1.0,
            ..BandRule::default()
        }));
        assert!(bad(BandRule {
            fmin_hz: 0.0,
            ..BandRule::default()
        }));
        assert!(bad(BandRule {
            fmax_hz: f64::NAN,
            ..BandRule::default()
        }));
        assert!(bad(BandRule {
            fmin_hz: 200.0,
            ..BandRule::default()
        }));
        assert!(bad(BandRule {
            ratio: 0.999,
            fmin_hz: 1e-6,
            ..BandRule::default()
        }));
    }

    #[test]
    fn eq2_peak_amplitude_matches_hand_computation() {
        // Table 1, 100 Hz row: P = 0.000230829, BW = 25 -> sqrt(0.005770725) * sqrt(2).
        let a = peak_amplitude(0.000230829, 25.0);
        assert!((a - 0.107_431_14).abs() < 1e-7, "{a}");
        // 1 (rad/s)^2/Hz over 2 Hz is 2 (rad/s)^2 mean square: a sine of peak 2 rad/s.
        assert!((peak_amplitude(1.0, 2.0) - 2.0).abs() < 1e-15);
    }
}
