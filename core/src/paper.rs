//! The paper's own disturbance profile, rebuilt from its Tables 1 and 2.
//!
//! Table 1 prints 14 of the 25 bands (selected frequencies rounded to 0.01 Hz); the rows it
//! elides (0.32-0.75 Hz and 1.34-7.51 Hz) are filled by straight-line interpolation of
//! log(averaged power) against log(representative frequency) between the printed neighbours.
//! The completed table carries 0.1255 rad/s RMS — Table 2's *pitch* level, although the caption
//! says yaw — so its shape is used for all three axes, each scaled to its Table 2 raw RMS.

use crate::bands::{BandRule, EdgeRounding};
use crate::combine::Combine;
use crate::gimbal_config::GimbalAxis;
use crate::profile::{
    AxisProfile, BandPower, DisturbanceProfile, PROFILE_FORMAT, ProfileAxes, Units,
};
use crate::series::BodyAxis;
use crate::standardize::StandardizeOptions;

/// Table 1 rows as printed: (selected frequency Hz, averaged power (rad/s)²/Hz).
pub const TABLE1_PRINTED: [(f64, f64); 14] = [
    (0.1, 0.000314788),
    (0.13, 0.000789216),
    (0.18, 0.000412551),
    (0.24, 0.001833269),
    (1.0, 0.001449112),
    (10.01, 2.84012e-06),
    (13.35, 3.35689e-06),
    (17.8, 5.98566e-06),
    (23.73, 1.51075e-05),
    (31.64, 1.50416e-05),
    (42.19, 2.88575e-05),
    (56.25, 0.000520185),
    (75.0, 1.02517e-05),
    (100.0, 0.000230829),
];

/// Table 2, raw disturbance RMS per axis, rad/s.
pub const TABLE2_RAW_RMS_RAD_S: [(BodyAxis, f64); 3] = [
    (BodyAxis::Roll, 0.0841),
    (BodyAxis::Pitch, 0.126),
    (BodyAxis::Yaw, 0.0559),
];

/// Table 4, the EOTS dynamic characteristics of one axis, in SI (the paper prints inertia as
/// "kg.mm²": only kg·m² is plausible for a 2 kg EOTS).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table4Axis {
    pub inertia_kg_m2: f64,
    /// Breakaway torque (Eq. 5), N·m.
    pub static_friction_nm: f64,
    pub viscous_nm_s_per_rad: f64,
}

/// Table 4: pan and tilt.
pub const TABLE4: [(GimbalAxis, Table4Axis); 2] = [
    (
        GimbalAxis::Pan,
        Table4Axis {
            inertia_kg_m2: 0.001670,
            static_friction_nm: 0.00144,
            viscous_nm_s_per_rad: 0.0017,
        },
    ),
    (
        GimbalAxis::Tilt,
        Table4Axis {
            inertia_kg_m2: 0.000622,
            static_friction_nm: 0.00144,
            viscous_nm_s_per_rad: 0.0017,
        },
    ),
];

/// Table 4's row of `axis`.
pub fn table4(axis: GimbalAxis) -> Table4Axis {
    TABLE4[axis as usize].1
}

/// Table 5: LOS RMS of PI(LPF) LEAD under the standardized disturbance, µrad.
pub const TABLE5_LOS_RMS_URAD: [(GimbalAxis, f64); 2] =
    [(GimbalAxis::Pan, 46.0), (GimbalAxis::Tilt, 107.0)];

/// The options the paper's analysis corresponds to: 100 Hz down to 0.1 Hz by 3/4, Table 1's
/// two-decimal edges.
pub fn paper_options() -> StandardizeOptions {
    StandardizeOptions {
        bands: BandRule {
            rounding: EdgeRounding::Paper,
            ..BandRule::default()
        },
        ..StandardizeOptions::default()
    }
}

/// Table 1 completed over all 25 bands (printed rows as printed, elided rows interpolated).
pub fn table1_completed() -> Vec<BandPower> {
    // The rule is a constant that always validates; an empty table would show in every test.
    let bands = paper_options().bands.bands().unwrap_or_default();
    let printed: Vec<(f64, f64)> = TABLE1_PRINTED
        .iter()
        .filter_map(|&(sel, p)| {
            bands
                .iter()
                .find(|b| (b.selected_hz - sel).abs() < 1e-9)
                .map(|b| (b.representative_hz(), p))
        })
        .collect();
    bands
        .iter()
        .map(|b| {
            let f = b.representative_hz();
            let power = match TABLE1_PRINTED
                .iter()
                .find(|(sel, _)| (b.selected_hz - sel).abs() < 1e-9)
            {
                Some(&(_, p)) => p,
                None => {
                    let lo = printed.iter().rev().find(|(fr, _)| *fr < f);
                    let hi = printed.iter().find(|(fr, _)| *fr > f);
                    match (lo, hi) {
                        (Some(&(f0, p0)), Some(&(f1, p1))) => {
                            let u = (f / f0).ln() / (f1 / f0).ln();
                            (p0.ln() + u * (p1 / p0).ln()).exp()
                        }
                        _ => 0.0,
                    }
                }
            };
            BandPower::new(b.lower_hz, b.selected_hz, power)
        })
        .collect()
}

/// The paper profile: Table 1's shape on every axis, scaled to Table 2's raw RMS levels.
pub fn paper_profile() -> DisturbanceProfile {
    let shape = AxisProfile {
        raw_rms_rad_s: 0.0,
        bands: table1_completed(),
    };
    let shape_rms = shape.band_rms_rad_s();
    let scaled = |axis: BodyAxis| {
        let target = TABLE2_RAW_RMS_RAD_S
            .iter()
            .find(|(a, _)| *a == axis)
            .map_or(0.0, |&(_, r)| r);
        let mut p = shape.clone();
        p.scale_power((target / shape_rms).powi(2));
        // Exactly the table value, not the product of two roundings.
        p.raw_rms_rad_s = target;
        p
    };
    DisturbanceProfile {
        format: PROFILE_FORMAT.into(),
        description: format!(
            "Paper profile: Table 1 band powers (printed rows as printed, elided rows filled by \
             log-log interpolation; the completed table carries {shape_rms:.4} rad/s RMS), scaled \
             per axis to the raw RMS of Table 2 (roll 0.0841, pitch 0.126, yaw 0.0559 rad/s). \
             Regenerate with `eots paper-profile`."
        ),
        created_by: format!(
            "eots-core {} paper::paper_profile",
            env!("CARGO_PKG_VERSION")
        ),
        units: Units::default(),
        options: paper_options(),
        combine: Combine::Mean,
        sources: Vec::new(),
        axes: ProfileAxes {
            roll: scaled(BodyAxis::Roll),
            pitch: scaled(BodyAxis::Pitch),
            yaw: scaled(BodyAxis::Yaw),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_paper_config_is_table4() {
        let cfg = crate::gimbal_config::GimbalConfig::from_yaml(include_str!(
            "../../launch_configs/paper.yaml"
        ))
        .unwrap();
        for (axis, row) in TABLE4 {
            let plant = cfg.axis(axis).plant;
            assert_eq!(plant.inertia_kg_m2, row.inertia_kg_m2, "{axis:?}");
            assert_eq!(plant.friction.static_nm, row.static_friction_nm, "{axis:?}");
            assert_eq!(
                plant.friction.viscous_nm_s_per_rad,
                row.viscous_nm_s_per_rad
            );
            assert_eq!(table4(axis), row);
        }
        assert_eq!(TABLE5_LOS_RMS_URAD[1], (GimbalAxis::Tilt, 107.0));
    }

    #[test]
    fn completed_table1_carries_the_pitch_level() {
        let t = table1_completed();
        assert_eq!(t.len(), 25);
        assert!(t.iter().all(|b| b.averaged_power > 0.0));
        let rms = t.iter().map(BandPower::mean_square).sum::<f64>().sqrt();
        assert!((rms - 0.1255).abs() < 0.0005, "{rms}");
        // Printed rows survive untouched, interpolated ones lie between their neighbours.
        let at = |sel: f64| {
            t.iter()
                .find(|b| (b.selected_hz - sel).abs() < 1e-9)
                .unwrap()
        };
        assert_eq!(at(0.24).averaged_power, 0.001833269);
        let mid = at(0.42).averaged_power;
        assert!(mid < 0.001833269 && mid > 0.001449112);
        assert!((at(10.01).representative_hz - 8.76).abs() < 1e-12);
    }

    #[test]
    fn paper_profile_axes_match_table2_and_round_trip() {
        let p = paper_profile();
        for (axis, rms) in TABLE2_RAW_RMS_RAD_S {
            let a = p.axes.get(axis);
            assert!((a.band_rms_rad_s() - rms).abs() < 1e-12 * rms);
            assert_eq!(a.raw_rms_rad_s, rms);
        }
        let text = p.to_yaml();
        let back = DisturbanceProfile::from_yaml(&text).unwrap();
        assert_eq!(back, p);
    }
}
