//! A bench identification experiment on the wire and on disk: each period as an
//! `eots_msgs/msg/IdentificationSample` (the identifier publishes them, a bag keeps them,
//! `eots identify EXPERIMENT.mcap` reads them back), and the identifier's report.

use std::collections::BTreeMap;

use eots_core::gimbal_config::GimbalAxis;
use eots_core::identify::AxisFit;
use eots_core::identify::sequencer::{Phase, Sample};
use eots_msgs::eots_msgs::IdentificationSample;
use eots_msgs::std_msgs::Header;
use serde::{Deserialize, Serialize};

/// The message of one period of `axis`.
pub fn to_message(header: Header, axis: GimbalAxis, s: &Sample) -> IdentificationSample {
    let (phase, index, settling, target_rad_s) = match s.phase {
        Phase::Rest => ("rest", 0, false, 0.0),
        Phase::Ramp { index } => ("ramp", index, false, 0.0),
        Phase::Sine { index, settling } => ("sine", index, settling, 0.0),
        Phase::Hold {
            index,
            target_rad_s,
            settling,
        } => ("hold", index, settling, target_rad_s),
        Phase::Brake => ("brake", 0, false, 0.0),
        Phase::Coast => ("coast", 0, false, 0.0),
        Phase::Done => ("done", 0, false, 0.0),
    };
    IdentificationSample {
        header,
        axis: axis.name().to_string(),
        phase: phase.to_string(),
        index: u32::try_from(index).unwrap_or(u32::MAX),
        settling,
        target_rad_s,
        torque_nm: s.torque_nm,
        rate_rad_s: s.rate_rad_s,
        angle_rad: s.angle_rad,
    }
}

/// The axis and period a message stands for; an error naming what is wrong with it.
pub fn from_message(m: &IdentificationSample) -> Result<(GimbalAxis, Sample), String> {
    let axis = match m.axis.as_str() {
        "pan" => GimbalAxis::Pan,
        "tilt" => GimbalAxis::Tilt,
        other => return Err(format!("axis {other:?} is neither pan nor tilt")),
    };
    let index = m.index as usize;
    let phase = match m.phase.as_str() {
        "rest" => Phase::Rest,
        "ramp" => Phase::Ramp { index },
        "sine" => Phase::Sine {
            index,
            settling: m.settling,
        },
        "hold" => Phase::Hold {
            index,
            target_rad_s: m.target_rad_s,
            settling: m.settling,
        },
        "brake" => Phase::Brake,
        "coast" => Phase::Coast,
        "done" => Phase::Done,
        other => return Err(format!("phase {other:?} is not one of the experiment's")),
    };
    let values = [m.torque_nm, m.rate_rad_s, m.angle_rad, m.target_rad_s];
    if !values.iter().all(|v| v.is_finite()) {
        return Err("a non-finite torque, rate, angle or target".into());
    }
    Ok((
        axis,
        Sample {
            phase,
            torque_nm: m.torque_nm,
            rate_rad_s: m.rate_rad_s,
            angle_rad: m.angle_rad,
        },
    ))
}

/// What the identifier writes at its `result_path`: the fit of every axis it finished, and why
/// it stopped early if it did.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct IdentificationReport {
    /// The config the experiments were sized from (nominal values and torque limits).
    pub nominal_config: String,
    pub loop_rate_hz: f64,
    pub axes: BTreeMap<String, AxisFit>,
    pub aborted: Option<AbortRecord>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AbortRecord {
    pub axis: String,
    pub reason: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_phase_goes_through_the_message_and_back() {
        let phases = [
            Phase::Rest,
            Phase::Ramp { index: 3 },
            Phase::Sine {
                index: 1,
                settling: true,
            },
            Phase::Hold {
                index: 2,
                target_rad_s: -0.5,
                settling: false,
            },
            Phase::Brake,
            Phase::Coast,
            Phase::Done,
        ];
        for phase in phases {
            let s = Sample {
                phase,
                torque_nm: 0.003,
                rate_rad_s: -0.2,
                angle_rad: 0.01,
            };
            let m = to_message(Header::default(), GimbalAxis::Tilt, &s);
            assert_eq!(from_message(&m), Ok((GimbalAxis::Tilt, s)));
        }
        let mut m = to_message(
            Header::default(),
            GimbalAxis::Pan,
            &Sample {
                phase: Phase::Rest,
                torque_nm: 0.0,
                rate_rad_s: 0.0,
                angle_rad: 0.0,
            },
        );
        m.phase = "spin".into();
        assert!(from_message(&m).unwrap_err().contains("spin"));
        m.phase = "rest".into();
        m.rate_rad_s = f64::NAN;
        assert!(from_message(&m).is_err());
    }
}
