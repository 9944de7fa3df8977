//! One body axis' standardized disturbance: its bands (the paper's Table 1 rows, Eqs. 1-2) and
//! the RMS they carry. What standardization and combining produce and synthesis reads; the
//! profile file ([`crate::profile`]) holds three of these with where they came from.

use serde::{Deserialize, Serialize};

use crate::bands::peak_amplitude;

/// One row of the paper's Table 1, with Eq. 2's amplitude.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BandPower {
    /// Upper band edge, Hz (the paper's "selected frequency").
    pub selected_hz: f64,
    /// Eq. 1: band midpoint, Hz.
    pub representative_hz: f64,
    /// Eq. 1: band width, Hz.
    pub bandwidth_hz: f64,
    /// Band integral of the PSD divided by the bandwidth, (rad/s)²/Hz.
    pub averaged_power: f64,
    /// Eq. 2: peak amplitude of the sine carrying the band's power, rad/s.
    pub amplitude_peak_rad_s: f64,
    /// Lower band edge, Hz: the previous band's `selected_hz` (0 for the first band). Not stored
    /// in the file; restored from the row above when a profile is read.
    #[serde(skip)]
    pub lower_hz: f64,
}

impl BandPower {
    /// A band `(lower_hz, selected_hz]` with the given averaged power; Eq. 1 and 2 fill the rest.
    pub fn new(lower_hz: f64, selected_hz: f64, averaged_power: f64) -> Self {
        let bandwidth_hz = selected_hz - lower_hz;
        BandPower {
            selected_hz,
            representative_hz: (selected_hz + lower_hz) / 2.0,
            bandwidth_hz,
            averaged_power,
            amplitude_peak_rad_s: peak_amplitude(averaged_power, bandwidth_hz),
            lower_hz,
        }
    }

    /// The band's share of the signal's mean square, (rad/s)².
    pub fn mean_square(&self) -> f64 {
        self.averaged_power * self.bandwidth_hz
    }
}

/// The bands of one body axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisProfile {
    /// RMS of the analysed raw signal, rad/s (for a combined profile: the RMS its bands carry).
    pub raw_rms_rad_s: f64,
    /// Bands in ascending frequency.
    pub bands: Vec<BandPower>,
}

impl AxisProfile {
    /// RMS the bands carry: `sqrt(Σ P·BW)`, rad/s. This is what a synthesized signal has.
    pub fn band_rms_rad_s(&self) -> f64 {
        self.bands
            .iter()
            .map(BandPower::mean_square)
            .sum::<f64>()
            .sqrt()
    }

    /// Multiply every band's power by `factor` (amplitudes follow Eq. 2).
    pub fn scale_power(&mut self, factor: f64) {
        for b in &mut self.bands {
            *b = BandPower::new(b.lower_hz, b.selected_hz, b.averaged_power * factor);
        }
        self.raw_rms_rad_s *= factor.sqrt();
    }
}
