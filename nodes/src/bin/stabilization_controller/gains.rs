//! The controller's parameters: every gain and limit of both axes as a ROS 2 parameter, and the
//! check of a live change (the config's field ranges, then the stability of the discrete loop),
//! whose refusal names the ROS parameter.

use eots_core::gimbal_config::{AxisConfig, ConfigError, GimbalAxis, GimbalConfig, shape_from_key};
use eots_core::stability::loop_is_stable;
use eots_nodes::input_guard;
use eots_nodes::params::{self, ParamSpec};
use ros2_client::ParameterValue;

/// The numeric parameters of each axis, `<axis>.<field>`: one list for declaring them and for
/// setting them, so the two cannot drift apart. (`<axis>.shape` is the one string.)
pub(crate) type Get = fn(&AxisConfig) -> f64;
pub(crate) type Set = fn(&mut AxisConfig, f64);
/// Where each lives in the gimbal config (`<axis>.<section>.<field>`), so a config check's
/// refusal can name the parameter.
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Section {
    Controller,
    Actuator,
}
/// Frequencies: `[0, Nyquist]`, and > 0 where the shape uses them.
pub(crate) const HZ: bool = true;
pub(crate) const NUMERIC_GAINS: [(&str, &str, bool, Section, Get, Set); 6] = [
    (
        "kp_nm_s_per_rad",
        "proportional gain, N·m·s/rad",
        false,
        Section::Controller,
        |a| a.controller.kp_nm_s_per_rad,
        |a, x| a.controller.kp_nm_s_per_rad = x,
    ),
    (
        "integrator_hz",
        "PI corner, Hz",
        HZ,
        Section::Controller,
        |a| a.controller.integrator_hz,
        |a, x| a.controller.integrator_hz = x,
    ),
    (
        "boost_hz",
        "low-frequency boost (LPF) corner, Hz",
        HZ,
        Section::Controller,
        |a| a.controller.boost_hz,
        |a, x| a.controller.boost_hz = x,
    ),
    (
        "lead_zero_hz",
        "lead zero, Hz",
        HZ,
        Section::Controller,
        |a| a.controller.lead_zero_hz,
        |a, x| a.controller.lead_zero_hz = x,
    ),
    (
        "lead_pole_hz",
        "lead pole, Hz",
        HZ,
        Section::Controller,
        |a| a.controller.lead_pole_hz,
        |a, x| a.controller.lead_pole_hz = x,
    ),
    (
        "torque_limit_nm",
        "output saturation, N·m",
        false,
        Section::Actuator,
        |a| a.actuator.torque_limit_nm,
        |a, x| a.actuator.torque_limit_nm = x,
    ),
];

pub(crate) fn specs(cfg: &GimbalConfig) -> Vec<ParamSpec> {
    // Where the gimbal points at t = 0 (the pointing loop's default command).
    let commanded = match &cfg.kinematics {
        None => eots_core::kinematics::AzEl::default(),
        Some(k) => eots_core::kinematics::level_los(k.joints()),
    };
    let mut v = vec![
        params::string(
            "config_file",
            "",
            "gimbal config YAML (\"\": the embedded paper config)",
        ),
        params::double(
            "stale_timeout_s",
            0.05,
            "gyro silence after which effort is zeroed, s",
        )
        .range(1e-3, 10.0)
        .live(),
        params::boolean(
            "follow_rate_command",
            false,
            "track gimbal/rate_command instead of zero rate",
        )
        .live(),
        params::double(
            "max_rate_command_rad_s",
            1.0,
            "refuse rate commands beyond this, and slew to a far LOS command no faster, rad/s (a stray publisher cannot slew the gimbal faster)",
        )
        .range(1e-3, 1e3)
        .live(),
        params::double(
            "gyro_range_rad_s",
            34.9,
            "refuse gyro samples beyond this, rad/s (the gyro's full scale: 2000 deg/s)",
        )
        .range(1e-3, 1e3)
        .live(),
        params::double(
            "max_gyro_age_s",
            0.003,
            "real time: act only on gyro samples stamped at most this long ago, s (0: any age; the gyro's clock must be this machine's)",
        )
        .range(0.0, 10.0)
        .live(),
        params::double(
            "start_ramp_s",
            0.1,
            "joining a running loop: ramp the rate error from zero over this long, s",
        )
        .range(0.0, 10.0)
        .live(),
        params::string(
            "stats_path",
            "",
            "JSON file of what the controller saw of its gyro: updates, stale and refused samples, gaps (written when one ends, and at exit)",
        ),
        // Read for every sample: a change applies at once.
        input_guard::max_jump_param().live(),
        params::double(
            "los_azimuth_rad",
            commanded.azimuth_rad,
            "pointing loop: the LOS to hold, azimuth from the world's x toward y, rad (per-axis model: the pan LOS angle; default: where the gimbal points at t = 0)",
        )
        .range(-std::f64::consts::PI, std::f64::consts::PI)
        .live(),
        params::double(
            "los_elevation_rad",
            commanded.elevation_rad,
            "pointing loop: the LOS to hold, elevation above the horizon, rad (per-axis model: minus the tilt LOS angle)",
        )
        .range(-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2)
        .live(),
    ];
    for axis in GimbalAxis::ALL {
        let a = cfg.axis(axis);
        let p = |field: &str| format!("{}.{field}", axis.name());
        v.push(
            params::string(
                p("shape"),
                a.controller.shape.key(),
                "controller shape: p, pi, pi_lpf, pi_lead or pi_lpf_lead",
            )
            .constraints("the loop must stay stable")
            .live(),
        );
        let nyquist_hz = cfg.loop_rate_hz / 2.0;
        for (field, doc, hz, _, get, _) in NUMERIC_GAINS {
            let spec = params::double(p(field), get(a), doc).live();
            v.push(if hz {
                spec.range(0.0, nyquist_hz).constraints(
                    "> 0 where the shape uses it; lead_zero_hz < lead_pole_hz; the loop must stay stable",
                )
            } else {
                spec.constraints("> 0; the loop must stay stable")
            });
        }
    }
    v
}

/// `config` with parameter `name` set to `value`, checked as a config is, plus stability of the
/// discrete loop with delay.
pub(crate) fn apply(
    config: &GimbalConfig,
    name: &str,
    value: &ParameterValue,
) -> Result<GimbalConfig, String> {
    let (cfg, axis) = apply_field(config, name, value)?;
    match axis {
        Some(axis) => check_stable(cfg, axis, name),
        None => Ok(cfg),
    }
}

/// The loop of `axis` in `cfg` must be stable; `name` is the parameter that got it there.
pub(crate) fn check_stable(
    cfg: GimbalConfig,
    axis: GimbalAxis,
    name: &str,
) -> Result<GimbalConfig, String> {
    if !loop_is_stable(&cfg.axis_loop(axis), &cfg.timing()) {
        return Err(format!(
            "parameter '{name}': the {} loop would be unstable (its impulse response does not die out)",
            axis.name()
        ));
    }
    Ok(cfg)
}

/// `config` with one parameter set and the config's field checks passed; the axis it changed.
pub(crate) fn apply_field(
    config: &GimbalConfig,
    name: &str,
    value: &ParameterValue,
) -> Result<(GimbalConfig, Option<GimbalAxis>), String> {
    let mut cfg = config.clone();
    // The scalar limits are checked by their declared ranges; only the gains need the config.
    let Some((axis_name, field)) = name.split_once('.') else {
        return Ok((cfg, None));
    };
    let axis = match axis_name {
        "pan" => GimbalAxis::Pan,
        "tilt" => GimbalAxis::Tilt,
        _ => return Err(format!("unknown parameter '{name}'")),
    };
    let a = cfg.axis_mut(axis);
    if field == "shape" {
        let ParameterValue::String(key) = value else {
            return Err(format!("parameter '{name}' must be a string"));
        };
        a.controller.shape = shape_from_key(key).ok_or_else(|| {
            format!(
                "parameter '{name}': unknown shape {key:?} (p, pi, pi_lpf, pi_lead, pi_lpf_lead)"
            )
        })?;
    } else {
        let (.., set) = NUMERIC_GAINS
            .iter()
            .find(|(f, ..)| *f == field)
            .ok_or_else(|| format!("unknown parameter '{name}'"))?;
        let x = match value {
            ParameterValue::Double(x) => *x,
            // `-p pan.kp_nm_s_per_rad:=2` on the command line
            ParameterValue::Integer(i) => *i as f64,
            _ => return Err(format!("parameter '{name}' must be a double")),
        };
        set(a, x);
    }
    cfg.validate().map_err(config_error_as_parameter)?;
    Ok((cfg, Some(axis)))
}

/// A gimbal config refusal (`pan.controller.lead_pole_hz: must be ...`) in the words of the
/// parameter it concerns (`parameter 'pan.lead_pole_hz' must be ...`).
pub(crate) fn config_error_as_parameter(e: ConfigError) -> String {
    let ConfigError::Invalid { field, reason } = &e else {
        return e.to_string();
    };
    let parameter = field.split_once('.').and_then(|(axis, rest)| {
        NUMERIC_GAINS.iter().find_map(|(name, _, _, section, ..)| {
            let path = match section {
                Section::Controller => format!("controller.{name}"),
                Section::Actuator => format!("actuator.{name}"),
            };
            (path == rest).then(|| format!("{axis}.{name}"))
        })
    });
    match parameter {
        Some(p) => format!("parameter '{p}' {reason}"),
        None => e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use eots_nodes::config;

    fn paper() -> GimbalConfig {
        config::load("").unwrap().config
    }

    #[test]
    fn gains_are_checked_like_the_config_and_for_stability() {
        let cfg = paper();
        let ok = apply(&cfg, "pan.kp_nm_s_per_rad", &ParameterValue::Double(0.2)).unwrap();
        assert_eq!(ok.pan.controller.kp_nm_s_per_rad, 0.2);
        assert_eq!(ok.tilt, cfg.tilt);
        let refused = |name: &str, v: ParameterValue, needle: &str| {
            let e = apply(&cfg, name, &v).unwrap_err();
            assert!(e.contains(needle), "{name}: {e}");
        };
        refused(
            "pan.kp_nm_s_per_rad",
            ParameterValue::Double(-1.0),
            "kp_nm_s_per_rad",
        );
        refused(
            "pan.kp_nm_s_per_rad",
            ParameterValue::Double(1000.0),
            "unstable",
        );
        refused(
            "tilt.shape",
            ParameterValue::String("bogus".into()),
            "unknown shape",
        );
        refused(
            "tilt.lead_pole_hz",
            ParameterValue::Double(5.0),
            "lead_pole_hz",
        );
        refused(
            "pan.kp_nm_s_per_rad",
            ParameterValue::Double(f64::NAN),
            "kp_nm_s_per_rad",
        );
        refused(
            "roll.kp_nm_s_per_rad",
            ParameterValue::Double(0.1),
            "unknown parameter",
        );
        // Refusals name the ROS parameter, not the config path.
        refused(
            "pan.kp_nm_s_per_rad",
            ParameterValue::Double(-1.0),
            "parameter 'pan.kp_nm_s_per_rad' must be a finite number > 0",
        );
        refused(
            "tilt.lead_pole_hz",
            ParameterValue::Double(5.0),
            "parameter 'tilt.lead_pole_hz' must be above",
        );
        // The scalar limits are refused by their declared range (the parameter store checks it).
        let stale = specs(&cfg)
            .into_iter()
            .find(|s| s.name == "stale_timeout_s")
            .unwrap();
        assert!(stale.live);
        assert!(
            stale
                .descriptor()
                .check_range(&ParameterValue::Double(0.0))
                .is_err()
        );
    }
}
