//! Merging the profiles of several flights into one design profile.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::axis_profile::{AxisProfile, BandPower};

/// Per-band statistic over flights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Combine {
    Mean,
    /// The envelope: the worst flight in every band (conservative design profile).
    Max,
    /// The given percentile (0-100) of the band powers, linear between order statistics
    /// (numpy's default method).
    Percentile(f64),
}

impl fmt::Display for Combine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Combine::Mean => write!(f, "mean"),
            Combine::Max => write!(f, "max"),
            Combine::Percentile(p) => write!(f, "p{p}"),
        }
    }
}

impl FromStr for Combine {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "mean" => Ok(Combine::Mean),
            "max" => Ok(Combine::Max),
            _ => s
                .strip_prefix('p')
                .and_then(|p| p.parse::<f64>().ok())
                .filter(|p| (0.0..=100.0).contains(p))
                .map(Combine::Percentile)
                .ok_or_else(|| {
                    format!("combine must be mean, max or pNN with NN in 0..100 (got '{s}')")
                }),
        }
    }
}

impl Serialize for Combine {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> Deserialize<'de> for Combine {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CombineError {
    #[error("combine: no profiles given")]
    Empty,
    #[error("combine: record {0} has different band edges from the first one")]
    EdgesDiffer(usize),
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let pos = p / 100.0 * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

impl Combine {
    /// Combine one axis over several records. The result's `raw_rms_rad_s` is the RMS its
    /// bands carry, since no single raw record stands behind it.
    pub fn apply(&self, profiles: &[&AxisProfile]) -> Result<AxisProfile, CombineError> {
        let first = profiles.first().ok_or(CombineError::Empty)?;
        for (i, p) in profiles.iter().enumerate() {
            let same = p.bands.len() == first.bands.len()
                && p.bands
                    .iter()
                    .zip(&first.bands)
                    .all(|(a, b)| a.selected_hz == b.selected_hz);
            if !same {
                return Err(CombineError::EdgesDiffer(i));
            }
        }
        if profiles.len() == 1 {
            return Ok((*first).clone());
        }
        let bands: Vec<BandPower> = (0..first.bands.len())
            .map(|k| {
                let mut values: Vec<f64> =
                    profiles.iter().map(|p| p.bands[k].averaged_power).collect();
                values.sort_by(f64::total_cmp);
                let power = match self {
                    Combine::Mean => values.iter().sum::<f64>() / values.len() as f64,
                    Combine::Max => values[values.len() - 1],
                    Combine::Percentile(p) => percentile(&values, *p),
                };
                let b = &first.bands[k];
                BandPower::new(b.lower_hz, b.selected_hz, power)
            })
            .collect();
        let mut out = AxisProfile {
            raw_rms_rad_s: 0.0,
            bands,
        };
        out.raw_rms_rad_s = out.band_rms_rad_s();
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(powers: &[f64]) -> AxisProfile {
        let bands = powers
            .iter()
            .enumerate()
            .map(|(i, &p)| BandPower::new(i as f64, i as f64 + 1.0, p))
            .collect();
        AxisProfile {
            raw_rms_rad_s: 1.0,
            bands,
        }
    }

    #[test]
    fn mean_max_and_percentile_per_band() {
        let (a, b, c) = (axis(&[1.0, 4.0]), axis(&[3.0, 2.0]), axis(&[2.0, 0.0]));
        let all = [&a, &b, &c];
        let get = |m: Combine| -> Vec<f64> {
            m.apply(&all)
                .unwrap()
                .bands
                .iter()
                .map(|b| b.averaged_power)
                .collect()
        };
        assert_eq!(get(Combine::Mean), vec![2.0, 2.0]);
        assert_eq!(get(Combine::Max), vec![3.0, 4.0]);
        assert_eq!(get(Combine::Percentile(50.0)), vec![2.0, 2.0]);
        assert_eq!(get(Combine::Percentile(75.0)), vec![2.5, 3.0]);
        let m = Combine::Max.apply(&all).unwrap();
        // Envelope bands [3, 4] over 1 Hz each carry 7 (rad/s)².
        assert!((m.raw_rms_rad_s - 7f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn parse_and_refuse() {
        assert_eq!("p95".parse::<Combine>().unwrap(), Combine::Percentile(95.0));
        assert!("p101".parse::<Combine>().is_err());
        assert!("median".parse::<Combine>().is_err());
        assert!(
            Combine::Mean
                .apply(&[&axis(&[1.0]), &axis(&[1.0, 2.0])])
                .is_err()
        );
    }
}
